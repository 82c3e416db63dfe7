"""The trial model: fixed columns, validation, look-ups, clock offsets, parquet round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ductam_logs.errors import ModelError
from ductam_logs.model import (
    COLUMNS,
    Clock,
    DataQualityIssue,
    IssueKind,
    Mode,
    SourceInfo,
    Stream,
    StreamKind,
    Task,
    Trial,
    TrialMeta,
    VehicleParams,
    make_frame,
    read_parquet,
    write_parquet,
)


def _trial() -> Trial:
    t = np.linspace(0.0, 1.0, 11)
    pos = make_frame(StreamKind.POSITION, t, {"x": t, "y": 2 * t, "z": np.ones_like(t)})
    att = make_frame(StreamKind.ATTITUDE, t[::2], {"qw": np.ones(6), "qx": np.zeros(6),
                                                    "qy": np.zeros(6), "qz": np.zeros(6)})
    ev = make_frame(StreamKind.EVENTS, [0.5], {"kind": ["log"], "level": ["info"],
                                               "text": ["<script>alert(1)</script>"]})
    cart = make_frame(StreamKind.POSITION, t, {"x": 3 + t})
    src = (SourceInfo("fcu", "/x/flight.ulg", "ulog", clock=Clock("px4_boot_us", -12.0)),
           SourceInfo("mocap", "/x/mocap.csv", "vicon-csv", clock=Clock("vicon_frame", 0.0)))
    streams = (
        Stream(StreamKind.POSITION, "vehicle", pos, "fcu", "vehicle_local_position",
               Clock("px4_boot_us", -12.0)),
        Stream(StreamKind.ATTITUDE, "vehicle", att, "fcu", "vehicle_attitude"),
        Stream(StreamKind.EVENTS, "", ev, "fcu", "logged_messages"),
        Stream(StreamKind.POSITION, "cart", cart, "mocap", "Objects"),
    )
    meta = TrialMeta("t1", Task.CART, Mode.DUCT, VehicleParams(mass_kg=1.0), objects=("cart",))
    issue = DataQualityIssue(IssueKind.GAP, "/x/mocap.csv", "3 frames missing", "position", 3)
    return Trial(meta, src, streams, (issue,))


def test_make_frame_has_fixed_columns_and_nan_fill() -> None:
    f = make_frame(StreamKind.POSITION, [0.0, 1.0], {"x": [1, 2]})
    assert tuple(f.columns) == tuple(c.name for c in COLUMNS[StreamKind.POSITION])
    assert f["t"].dtype == np.float64
    assert f["y"].isna().all()
    with pytest.raises(ModelError, match="unknown columns"):
        make_frame(StreamKind.POSITION, [0.0], {"roll": [1.0]})
    with pytest.raises(ModelError, match="rows"):
        make_frame(StreamKind.POSITION, [0.0, 1.0], {"x": [1.0]})


def test_stream_rejects_bad_frames() -> None:
    bad = make_frame(StreamKind.POSITION, [1.0, 0.0])
    with pytest.raises(ModelError, match="decreases"):
        Stream(StreamKind.POSITION, "vehicle", bad, "s")
    with pytest.raises(ModelError, match="columns"):
        Stream(StreamKind.POSITION, "vehicle", pd.DataFrame({"t": [0.0]}), "s")


def test_lookups_prefer_vehicle() -> None:
    tr = _trial()
    assert tr.stream("position").body == "vehicle"  # type: ignore[union-attr]
    assert tr.stream("position", "cart").source == "mocap"  # type: ignore[union-attr]
    assert tr.bodies("position") == ("vehicle", "cart")
    assert tr.stream("rpm") is None
    with pytest.raises(ModelError, match="no rpm stream"):
        tr.require("rpm")


def test_source_offset_shifts_only_that_source() -> None:
    tr = _trial().with_source_offset("mocap", 0.25)
    np.testing.assert_allclose(tr.frame("position", "cart")["t"].iloc[0], 0.25)  # type: ignore[index]
    assert tr.frame("position")["t"].iloc[0] == 0.0  # type: ignore[index]
    assert tr.source("mocap").clock.offset_s == 0.25
    assert tr.time_span() == (0.0, 1.25)


def test_parquet_round_trip(tmp_path: Path) -> None:
    tr = _trial()
    write_parquet(tr, tmp_path / "t")
    back = read_parquet(tmp_path / "t")
    assert back.meta == tr.meta
    assert back.sources == tr.sources
    assert back.issues == tr.issues
    assert len(back.streams) == len(tr.streams)
    for a, b in zip(tr.streams, back.streams, strict=True):
        assert (a.kind, a.body, a.source, a.topic, a.clock) == (b.kind, b.body, b.source,
                                                                 b.topic, b.clock)
        pd.testing.assert_frame_equal(a.data, b.data)
    # plain pandas reads the stream files too
    files = sorted((tmp_path / "t").glob("*.parquet"))
    assert len(files) == 4
    assert list(pd.read_parquet(files[0]).columns)[:4] == ["t", "x", "y", "z"]


def test_parquet_rejects_other_schema_version(tmp_path: Path) -> None:
    tr = _trial()
    write_parquet(tr, tmp_path)
    text = (tmp_path / "trial.json").read_text()
    doc = text.replace('"schema_version": 1', '"schema_version": 9')
    (tmp_path / "trial.json").write_text(doc)
    with pytest.raises(ModelError, match="schema_version"):
        read_parquet(tmp_path)


def test_trial_pickles_for_process_pools() -> None:
    import pickle

    tr = _trial()
    back = pickle.loads(pickle.dumps(tr))
    assert back.meta == tr.meta and back.sources == tr.sources
    pd.testing.assert_frame_equal(back.streams[0].data, tr.streams[0].data)
