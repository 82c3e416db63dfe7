"""The fast paths of the ULog ingest (issue 13) give what the plain paths give.

* :class:`ParameterSet` holds the start values as columns and builds :class:`Parameter`
  objects on first use: equal to the set built from the objects, frozen, hashable, picklable
  (the objects are not pickled), and the same through storage;
* the parser's parameters equal the ones built the plain way from pyulog's dictionaries;
* :meth:`Stream.of_columns` is the constructor's stream of ``make_frame``'s frame and raises
  the same errors;
* :func:`impossible_times` with its in-window shortcut flags exactly what the general rule
  flags;
* a topic's ``timestamp`` array is converted once and read-only.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pyulog import ULog

from ductam_logs.errors import ModelError
from ductam_logs.model.parameters import Parameter, ParameterChange, ParameterSet
from ductam_logs.model.schema import StreamKind, column_names, make_frame
from ductam_logs.model.storage import read_parquet, write_parquet
from ductam_logs.model.trial import Clock, Stream, Trial, TrialMeta
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.ulog.parser import ULOG_TOPICS, ULogParser
from ductam_logs.parsers.ulog.timecheck import TimeWindow, impossible_times
from ductam_logs.parsers.ulog.topics import TopicTable

_PARAMS = (Parameter("A", 1, 1, "system"), Parameter("B", 2.5, 1.0, "airframe"),
           Parameter("C", float("nan")), Parameter("D", -3, None, ""))
_CHANGES = (ParameterChange("A", 1.5, 2), ParameterChange("B", float("nan"), 3.5))


def _columns_set() -> ParameterSet:
    return ParameterSet.from_columns("log", [p.name for p in _PARAMS], [p.value for p in _PARAMS],
                                     [p.default for p in _PARAMS],
                                     [p.default_from for p in _PARAMS], _CHANGES)


def test_parameter_set_from_columns_equals_objects() -> None:
    lazy, plain = _columns_set(), ParameterSet("log", _PARAMS, _CHANGES)
    assert lazy == plain and hash(lazy) == hash(plain) and repr(lazy) == repr(plain)
    assert lazy.parameters == _PARAMS
    assert all(type(p) is Parameter for p in lazy.parameters)
    assert lazy.parameters is lazy.parameters  # built once
    assert lazy.count == 4 and lazy.has_defaults
    assert lazy.get("B") == _PARAMS[1] and lazy.get("Z") is None
    assert [p.name for p in lazy.non_default()] == ["B"]
    assert lazy.changed_in_flight() == plain.changed_in_flight() == _CHANGES
    assert lazy != ParameterSet("log", _PARAMS[:3], _CHANGES)
    assert lazy != ParameterSet("other", _PARAMS, _CHANGES)
    assert ParameterSet("x") == ParameterSet("x", (), ()) and not ParameterSet("x").has_defaults


def test_parameter_set_is_frozen_and_pickles_without_objects() -> None:
    lazy = _columns_set()
    with pytest.raises(dataclasses.FrozenInstanceError):
        lazy.source = "other"  # type: ignore[misc]
    _ = lazy.parameters
    state = lazy.__getstate__()
    assert "parameters" not in state
    back = pickle.loads(pickle.dumps(lazy))  # NaN != NaN once copied: compared as text
    assert repr(back) == repr(lazy) and back.__getstate__().keys() == state.keys()
    finite = ParameterSet("log", _PARAMS[:2] + _PARAMS[3:], _CHANGES[:1])
    assert pickle.loads(pickle.dumps(finite)) == finite
    shifted = lazy.shifted(2.0)
    assert shifted.parameters == _PARAMS
    assert shifted.changes[0].t_s == 3.5 and math.isnan(shifted.changes[1].t_s)


def test_parameter_set_columns_must_match() -> None:
    with pytest.raises(ValueError, match="differ in length"):
        ParameterSet.from_columns("log", ["A", "B"], [1], [None, None], ["", ""])


def test_parameter_set_storage_round_trip(tmp_path: Path) -> None:
    t = np.array([0.0, 1.0])
    stream = Stream(StreamKind.POSITION, "vehicle", make_frame(StreamKind.POSITION, t), "log")
    params = (ParameterSet("log", (Parameter("A", 1, 2, "system"), Parameter("B", 0.5)),
                           (ParameterChange("A", 1.0, 3),)),)
    trial = Trial(TrialMeta("t"), (), (stream,), parameters=params)
    write_parquet(trial, tmp_path / "out")
    doc = (tmp_path / "out" / "trial.json").read_text()
    assert '"default_from": "system"' in doc
    assert read_parquet(tmp_path / "out").parameters == params


def _plain_parameters(ulog: ULog) -> list[Parameter]:
    """The parameters built one object at a time (the code before issue 13)."""
    airframe = ulog.get_default_parameters(1) or {}
    system = ulog.get_default_parameters(0) or {}
    out = []
    for name, value in sorted(ulog.initial_parameters.items()):
        if name in airframe:
            default, origin = airframe[name], "airframe"
        elif name in system:
            default, origin = system[name], "system"
        else:
            default, origin = None, ""
        out.append(Parameter(str(name), value, default, origin))
    return out


def test_parser_parameters_equal_plain_build(shared_data: Path) -> None:
    for path in sorted(shared_data.glob("**/*.ulg")):
        data = ULogParser().parse(path, ParseOptions())
        assert data.parameters is not None
        ulog = ULog(str(path), message_name_filter_list=list(ULOG_TOPICS),
                    disable_str_exceptions=True)
        plain = _plain_parameters(ulog)
        assert data.parameters.count == len(plain) > 0, path.name
        for ours, ref in zip(data.parameters.parameters, plain, strict=True):
            assert ours == ref, (path.name, ours, ref)
            assert type(ours.value) is type(ref.value), (path.name, ours)


@pytest.mark.parametrize("kind", list(StreamKind))
def test_stream_of_columns_equals_constructor(kind: StreamKind) -> None:
    names = column_names(kind)[1:]
    t = np.array([0.0, 0.5, 0.5, 2.0])
    text = np.array(["a", "b", "", "d"], dtype=object)
    cols = {n: (text if kind in (StreamKind.EVENTS, StreamKind.MARKERS) and n in (
        "kind", "level", "text", "marker") else np.arange(4, dtype=np.float32) * (i + 1))
        for i, n in enumerate(names) if i % 2 == 1}
    clock = Clock("px4_boot_us", -3.0)
    fast = Stream.of_columns(kind, "vehicle", t, cols, "log", "topic", clock, 100.0)
    ref = Stream(kind, "vehicle", make_frame(kind, t, cols), "log", "topic", clock, 100.0)
    pd.testing.assert_frame_equal(fast.data, ref.data)
    for f in dataclasses.fields(Stream):
        if f.name != "data":
            assert getattr(fast, f.name) == getattr(ref, f.name), f.name
    assert dataclasses.replace(fast, body="other").body == "other"
    assert pickle.loads(pickle.dumps(fast)).data.equals(fast.data)


@pytest.mark.parametrize("kind", [StreamKind.POSITION, StreamKind.RPM])
def test_stream_of_columns_raises_like_constructor(kind: StreamKind) -> None:
    t = np.array([0.0, 2.0, 1.0])
    with pytest.raises(ModelError) as fast:
        Stream.of_columns(kind, "vehicle", t, {}, "log", "topic")
    with pytest.raises(ModelError) as ref:
        Stream(kind, "vehicle", make_frame(kind, t), "log", "topic")
    assert str(fast.value) == str(ref.value)
    with pytest.raises(ModelError, match="unknown columns"):
        Stream.of_columns(kind, "vehicle", t[:2], {"nope": t[:2]}, "log")
    with pytest.raises(ModelError, match="rows"):
        Stream.of_columns(kind, "vehicle", t[:2], {column_names(kind)[1]: t}, "log")


def _impossible_general(t_us: np.ndarray, window: TimeWindow) -> np.ndarray:
    """The rule without the in-window shortcut (the code before issue 13)."""
    t = np.asarray(t_us, dtype=np.float64)
    bad = ~np.isfinite(t) | (t < window.lo_us) | (t > window.hi_us)
    if t.size and 0.0 <= t[0] < window.lo_us:
        bad[0] = False
    keep = np.flatnonzero(~bad)
    if keep.size >= 3:
        tk = t[keep]
        steps = np.abs(np.diff(tk))
        if not steps.max() > 1e6:
            return bad
        positive = steps[steps > 0]
        limit = max(1e6, 100.0 * float(np.median(positive)) if positive.size else 1e6)
        spikes = np.flatnonzero((steps[:-1] > limit) & (steps[1:] > limit)
                                & (np.abs(tk[2:] - tk[:-2]) <= limit)) + 1
        bad[keep[spikes]] = True
    return bad


def test_impossible_times_shortcut_equals_general_rule() -> None:
    rng = np.random.default_rng(13)
    windows = [TimeWindow(), TimeWindow(0.0, 1e8), TimeWindow(5e6, 6e7)]
    for trial in range(400):
        n = int(rng.integers(0, 40))
        t = np.sort(rng.uniform(0.0, 6e7, n)) if trial % 2 else rng.uniform(0.0, 7e7, n)
        if n and trial % 3 == 0:
            t[rng.integers(0, n)] += rng.choice([3e9, -3e9, 5e7])  # a spike / far sample
        if n and trial % 5 == 0:
            t[rng.integers(0, n)] = rng.choice([np.nan, np.inf, -np.inf])
        if n and trial % 7 == 0:
            t[0] = 1e6  # a latched first message before the window
        for window in windows:
            np.testing.assert_array_equal(impossible_times(t, window),
                                          _impossible_general(t, window))


def test_topic_timestamps_are_converted_once_and_read_only() -> None:
    table = TopicTable("x", 0, {"timestamp": np.array([1, 2, 3], dtype=np.uint64),
                                "t2": np.array([4, 5, 6], dtype=np.uint64)}, {})
    t = table.timestamps_us()
    assert t is table.timestamps_us() and t.dtype == np.float64
    assert not t.flags.writeable
    np.testing.assert_array_equal(t, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(table.timestamps_us("t2"), [4.0, 5.0, 6.0])
    with pytest.raises(ValueError):
        t[0] = 0.0
