"""Flight segments, parameters, impossible times and duct-idle facts of PX4 ULogs.

Checked against pyulog on the shared real logs, on copies of them with flipped timestamp bytes
(made here in tmp_path), and on ULogs the project's simulator writer makes.
"""

from __future__ import annotations

import struct
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import pyulog
from sim_writer_fixtures import CLOCKS, synthetic_result

from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.segments import NAV_STATE_NAMES, AbortKind, SegmentKind
from ductam_logs.model.trial import IssueKind, Stream
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.loader import load
from ductam_logs.parsers.ulog.parser import ULogParser
from ductam_logs.sim.writers.ulog import ulog_bytes
from ductam_logs.sim.writers.ulog_px4 import flight_ulog


def _parse(path: Path):
    return ULogParser().parse(path, ParseOptions())


def _changes(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    idx = np.concatenate([[0], np.flatnonzero(np.diff(v) != 0) + 1])
    return t[idx], v[idx]


# ------------------------------------------------------------------ segments vs pyulog
@pytest.mark.parametrize("name", ["ulog/pyulog_sample_px4_events.ulg", "ulog/yuneec_position.ulg",
                                  "aerial/ats_tactip1_px4.ulg", "ulog/pyulog_sample.ulg"])
def test_arming_and_flight_mode_intervals_match_pyulog(shared_data: Path, name: str) -> None:
    path = shared_data / name
    data = _parse(path)
    ref = pyulog.ULog(str(path), ["vehicle_status"], disable_str_exceptions=True)
    status = ref.get_dataset("vehicle_status").data
    t = (status["timestamp"].astype(np.float64) - ref.start_timestamp) * 1e-6
    armed = (status["arming_state"] == 2).astype(int)
    t_arm, v_arm = _changes(t, armed)
    got = data.segments.of(SegmentKind.ARMING)
    np.testing.assert_allclose([i.t_start_s for i in got], t_arm, atol=1e-9)
    assert [i.value for i in got] == ["armed" if a else "disarmed" for a in v_arm]
    assert got[-1].t_end_s == pytest.approx(t[-1])
    t_nav, v_nav = _changes(t, status["nav_state"].astype(int))
    modes = data.segments.of(SegmentKind.FLIGHT_MODE)
    np.testing.assert_allclose([i.t_start_s for i in modes], t_nav, atol=1e-9)
    assert [i.value for i in modes] == [NAV_STATE_NAMES[int(v)] for v in v_nav]
    assert all(i.source == path.name and i.topic.startswith("vehicle_status.") for i in got)


def test_offboard_segment_of_the_tactile_flight(shared_data: Path) -> None:
    seg = _parse(shared_data / "aerial/ats_tactip1_px4.ulg").segments
    offboard = [i for i in seg.of(SegmentKind.FLIGHT_MODE) if i.value == "OFFBOARD"]
    assert len(offboard) == 1 and offboard[0].duration_s > 50
    assert seg.value_at(SegmentKind.ARMING, 30.0) == "armed"
    in_air = [i for i in seg.of(SegmentKind.LANDED) if i.value == "in_air"]
    assert len(in_air) == 1 and in_air[0].t_start_s > 1.0
    assert seg.aborts == ()


def test_log_without_status_says_so(tmp_path: Path) -> None:
    result = synthetic_result()
    log = flight_ulog(result)
    log = replace(log, topics=tuple(t for t in log.topics
                                    if t.format_name not in ("vehicle_status", "actuator_armed")))
    path = tmp_path / "bare.ulg"
    path.write_bytes(ulog_bytes(log))
    seg = _parse(path).segments
    assert not seg.known(SegmentKind.ARMING)
    assert seg.missing and "no vehicle_status" in seg.missing[0]
    assert seg.known(SegmentKind.DUCTAM_MODE)  # ductam_mode is still read


# ------------------------------------------------------------------ sim writes what PX4 writes
def _with_abort(at_s: float):
    result = synthetic_result()
    fcu = list(result.recording.fcu)
    k = next(i for i, s in enumerate(fcu) if s.kind is StreamKind.EVENTS)
    ev = fcu[k].data
    extra = make_frame(StreamKind.EVENTS, [at_s], {"kind": ["log"], "level": ["error"],
                                                   "text": ["abort: tilt beyond 55 deg"]})
    fcu[k] = Stream(StreamKind.EVENTS, fcu[k].body, pd.concat([ev, extra], ignore_index=True),
                    fcu[k].source)
    return replace(result, recording=replace(result.recording, fcu=tuple(fcu)))


def test_sim_ulog_carries_arming_offboard_and_the_kill(tmp_path: Path) -> None:
    path = tmp_path / "flight.ulg"
    path.write_bytes(ulog_bytes(flight_ulog(_with_abort(3.5))))
    ref = pyulog.ULog(str(path))
    armed = ref.get_dataset("actuator_armed").data
    t_boot = (armed["timestamp"].astype(np.float64) - CLOCKS.ulog_boot_us_at_t0) * 1e-6
    np.testing.assert_array_equal(armed["manual_lockdown"] != 0, t_boot >= 3.5 - 1e-9)
    data = _parse(path)
    seg = data.segments
    t0 = data.info.clock.offset_s + CLOCKS.ulog_boot_us_at_t0 * 1e-6
    kills = [a for a in seg.aborts if a.topic == "actuator_armed.manual_lockdown"]
    assert len(kills) == 1 and kills[0].kind is AbortKind.KILL
    assert kills[0].t_s == pytest.approx(3.5 + t0, abs=1e-6)
    logged = [a for a in seg.aborts if a.topic == "logged_messages"]
    assert len(logged) == 1 and "tilt beyond" in logged[0].reason
    assert [i.value for i in seg.of(SegmentKind.ARMING)] == ["armed"]
    assert [i.value for i in seg.of(SegmentKind.FLIGHT_MODE)] == ["OFFBOARD"]
    assert seg.first_abort() is not None and seg.first_abort().t_s == pytest.approx(kills[0].t_s)


def test_sim_ulog_without_abort_has_no_kill(tmp_path: Path) -> None:
    path = tmp_path / "flight.ulg"
    path.write_bytes(ulog_bytes(flight_ulog(synthetic_result())))
    seg = _parse(path).segments
    assert seg.aborts == ()
    assert seg.armed() and seg.armed()[0].t_end_s > 4.9


# ------------------------------------------------------------------ parameters vs pyulog
@pytest.mark.parametrize("name", ["ulog/pyulog_sample.ulg", "ulog/pyulog_sample_px4_events.ulg",
                                  "aerial/ats_tactip1_px4.ulg"])
def test_parameters_match_pyulog(shared_data: Path, name: str) -> None:
    path = shared_data / name
    params = _parse(path).parameters
    ref = pyulog.ULog(str(path), [], disable_str_exceptions=True)
    assert params is not None and params.count == len(ref.initial_parameters) > 100
    for p in params.parameters:
        assert p.value == ref.initial_parameters[p.name]
    airframe, system = ref.get_default_parameters(1), ref.get_default_parameters(0)
    for p in params.parameters:
        expected = airframe.get(p.name, system.get(p.name))
        assert p.default == expected, p.name
    assert len(params.non_default()) == sum(
        1 for k, v in ref.initial_parameters.items()
        if (k in airframe or k in system) and v != airframe.get(k, system.get(k)))
    assert [(c.name, c.value) for c in params.changes] == [
        (n, v) for _, n, v in ref.changed_parameters]
    # pyulog dates a change by the last data message it loaded before it: with every topic
    # loaded that is the true time; the parser loads its topics only (250 Hz sensor_combined
    # among them), so its dates may lag by one sample of those
    full = pyulog.ULog(str(path), None, disable_str_exceptions=True)
    t_ref = [(t - full.start_timestamp) * 1e-6 for t, _, _ in full.changed_parameters]
    np.testing.assert_allclose([c.t_s for c in params.changes], t_ref, atol=0.01)


def test_changed_in_flight_leaves_out_rewrites_of_the_same_value(shared_data: Path) -> None:
    path = shared_data / "ulog/pyulog_sample.ulg"
    params = _parse(path).parameters
    assert params is not None
    ref = pyulog.ULog(str(path), [], disable_str_exceptions=True)
    current = dict(ref.initial_parameters)
    expected = []
    for _, name, value in ref.changed_parameters:
        if current.get(name) != value:
            expected.append((name, value))
        current[name] = value
    assert [(c.name, c.value) for c in params.changed_in_flight()] == expected
    assert 0 < len(expected) < len(ref.changed_parameters)


# ------------------------------------------------------------------ impossible times
def _messages(buf: bytes):
    """(offset, type, size) of every ULog message after the 16-byte header."""
    pos = 16
    while pos + 3 <= len(buf):
        size, typ = struct.unpack_from("<HB", buf, pos)
        yield pos, chr(typ), size
        pos += 3 + size


def _flip_timestamps(src: Path, dst: Path, topic: str, which: list[int], byte: int) -> bytes:
    """Copy ``src`` to ``dst`` with byte ``byte`` of the timestamp of the ``which``-th data
    messages of ``topic`` (multi_id 0) inverted."""
    buf = bytearray(src.read_bytes())
    msg_id = None
    seen = 0
    for pos, typ, _size in _messages(bytes(buf)):
        if typ == "A":
            multi, mid = struct.unpack_from("<BH", buf, pos + 3)
            name = bytes(buf[pos + 6:pos + 3 + _size]).decode()
            if name == topic and multi == 0:
                msg_id = mid
        elif typ == "D" and msg_id is not None and struct.unpack_from("<H", buf, pos + 3)[0] \
                == msg_id:
            if seen in which:
                buf[pos + 5 + byte] ^= 0xFF
            seen += 1
    dst.write_bytes(bytes(buf))
    return bytes(buf)


@pytest.mark.parametrize("byte", [7, 5, 4])
def test_flipped_timestamp_bytes_are_left_out_and_counted(shared_data: Path, tmp_path: Path,
                                                          byte: int) -> None:
    src = shared_data / "ulog/pyulog_sample.ulg"
    bad = tmp_path / "flipped.ulg"
    _flip_timestamps(src, bad, "vehicle_attitude", [10, 3000, 6000], byte)
    ref = pyulog.ULog(str(bad), ["vehicle_attitude"])
    raw = ref.get_dataset("vehicle_attitude").data["timestamp"].astype(np.float64)
    span = (raw - ref.start_timestamp) * 1e-6
    assert span.max() > 1e3 or span.min() < -1e3  # the flip makes pyulog's times absurd
    clean = _parse(src)
    data = _parse(bad)
    att = next(s for s in data.streams if s.kind is StreamKind.ATTITUDE)
    att0 = next(s for s in clean.streams if s.kind is StreamKind.ATTITUDE)
    assert att.samples == att0.samples - 3
    assert float(att.data["t"].iloc[-1]) == pytest.approx(float(att0.data["t"].iloc[-1]))
    assert float(att.data["t"].iloc[0]) == pytest.approx(float(att0.data["t"].iloc[0]))
    clock = [i for i in data.issues if i.kind is IssueKind.CLOCK]
    assert len(clock) == 2 and all(i.count == 3 for i in clock)  # attitude and its body rates
    assert "impossible times" in clock[0].message
    # nothing else is dropped
    for s0 in clean.streams:
        if s0.topic != "vehicle_attitude":
            s = next(x for x in data.streams if x.kind is s0.kind and x.topic == s0.topic)
            assert s.samples == s0.samples
    lo, hi = load(bad).time_span()
    assert lo > -1 and hi < 70
    # pyulog dates later parameter changes and dropouts by its running maximum timestamp:
    # after the flipped sample those dates are absurd, and the tool says "unknown" instead
    absurd = [(t - ref.start_timestamp) * 1e-6 > 1e3 for t, _, _ in ref.changed_parameters]
    assert data.parameters is not None
    assert [np.isnan(c.t_s) for c in data.parameters.changes] == absurd
    late = [i for i in data.issues if i.kind is IssueKind.DROPOUT and i.t_start_s is None]
    if byte >= 5:
        assert absurd and all(absurd)
        assert late and "unknown time" in late[0].message


def test_a_clean_log_loses_no_sample(shared_data: Path) -> None:
    paths = [*sorted((shared_data / "ulog").glob("*.ulg")),
             shared_data / "aerial/ats_tactip1_px4.ulg"]
    for path in paths:
        data = _parse(path)
        assert not [i for i in data.issues if i.kind is IssueKind.CLOCK], path.name
        ref = pyulog.ULog(str(path), ["vehicle_attitude"], disable_str_exceptions=True)
        n = len(ref.get_dataset("vehicle_attitude").data["timestamp"])
        att = next(s for s in data.streams if s.kind is StreamKind.ATTITUDE)
        assert att.samples == n


# ------------------------------------------------------------------ ducts idle by design
def test_quad_escs_at_zero_are_a_fact_not_a_warning(shared_data: Path) -> None:
    data = _parse(shared_data / "ulog/pyulog_sample_px4_events.ulg")
    zero = [i for i in data.issues if i.kind is IssueKind.NO_DATA and "reads 0" in i.message]
    assert zero == []
    assert "ESC 5 (rpm5), ESC 6 (rpm6)" in data.info.details["ducts_idle"]
    rpm = next(s for s in data.streams if s.kind is StreamKind.RPM).data
    assert (rpm["rpm5"] == 0).all() and (rpm["rpm6"] == 0).all()  # the data stays


def test_commanded_duct_reading_zero_is_a_warning(tmp_path: Path) -> None:
    result = synthetic_result()
    fcu = []
    for s in result.recording.fcu:
        if s.kind is StreamKind.RPM:
            d = s.data.copy()
            d["rpm5"] = 0.0
            s = Stream(s.kind, s.body, d, s.source)
        fcu.append(s)
    result = replace(result, recording=replace(result.recording, fcu=tuple(fcu)))
    path = tmp_path / "flight.ulg"
    path.write_bytes(ulog_bytes(flight_ulog(result)))
    data = _parse(path)
    zero = [i for i in data.issues if i.kind is IssueKind.NO_DATA and "reads 0" in i.message]
    assert len(zero) == 1 and "ESC 5 (rpm5)" in zero[0].message
    assert "commanded up to" in zero[0].message
    assert "ducts_idle" not in data.info.details


def test_a_latched_first_message_before_the_start_is_kept() -> None:
    from ductam_logs.parsers.ulog.timecheck import impossible_times, time_window

    start = 50_000_000.0
    regular = start + np.arange(0, 60e6, 1e4)
    window = time_window(int(start), [regular])
    latched = np.array([2e6, start + 1e6, start + 2e6])  # first one: 48 s before the start
    assert not impossible_times(latched, window).any()
    late = np.array([start + 1e6, 2e6, start + 2e6])     # the same time later is impossible
    np.testing.assert_array_equal(impossible_times(late, window), [False, True, False])
    spike = start + 1e6 + np.arange(100) * 1e4
    spike[40] = start + 30e6  # inside the window, but 29 s away from both neighbours
    expected = np.zeros(100, dtype=bool)
    expected[40] = True
    np.testing.assert_array_equal(impossible_times(spike, window), expected)
    step = start + 1e6 + np.arange(100) * 1e4
    step[40:] += 20e6  # a jump that stays (a clock step) is not a spike
    assert not impossible_times(step, window).any()
