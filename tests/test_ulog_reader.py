"""Our ULog reader (parsers/ulog/reader.py) gives pyulog's results, field for field.

Compared with ``pyulog.ULog`` on the same bytes: every topic's arrays (dtype and bytes), field
lists, msg ids and instances, changed parameters with their dates, dropouts, logged and tagged
messages, info and info-multiple, initial and default parameters, start and last timestamp,
appended flag, sync count, formats and the corruption flag - on every shared log (three topic
filters, ours among them; one has appended data, one ends in half a megabyte of zeros), on
logs written in code by the simulator's writer (nested types, arrays, char arrays, padding,
two instances, logged messages and a dropout between the data), and on copies cut off at
many places. On copies with bytes overwritten, where the two readers may differ, what our
reader must do is pinned instead: every message the damage did not touch is read (pyulog
loses more: it jumps to the next sync message or stops on a malformed message), and where
only data payloads were hit the two agree exactly. The deliberate differences are pinned
one by one at the end.
"""

from __future__ import annotations

import contextlib
import io
import random
import struct
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from pyulog import ULog

from ductam_logs.parsers.ulog.parser import ULOG_TOPICS
from ductam_logs.parsers.ulog.reader import read_ulog_bytes
from ductam_logs.parsers.ulog.records import Skipped, ULogFile
from ductam_logs.sim.writers import ulog as writer

_FILTERS: tuple[list[str] | None, ...] = (list(ULOG_TOPICS), None,
                                          ["sensor_combined", "vehicle_status"])


def _pyulog(buf: bytes, topics: list[str] | None) -> ULog:
    with contextlib.redirect_stdout(io.StringIO()):
        return ULog(io.BytesIO(buf), message_name_filter_list=topics,
                    disable_str_exceptions=True)


def _ref(u: ULog) -> dict[str, Any]:
    return {
        "data": [(d.name, d.multi_id, d.msg_id, [f.field_name for f in d.field_data],
                  {k: (a.dtype.str, a.tobytes()) for k, a in d.data.items()})
                 for d in u.data_list],
        "changed": [tuple(c) for c in u.changed_parameters],
        "dropouts": [(d.timestamp, d.duration) for d in u.dropouts],
        "logged": [(m.timestamp, m.log_level, m.message) for m in u.logged_messages],
        "tagged": {k: [(m.timestamp, m.log_level, m.message, m.tag) for m in ms]
                   for k, ms in u.logged_messages_tagged.items()},
        "info": dict(u.msg_info_dict),
        "info_multiple": {k: [list(x) for x in lists]
                          for k, lists in u.msg_info_multiple_dict.items()},
        "initial": dict(u.initial_parameters),
        "defaults": {k: dict(d) for k, d in u._default_parameters.items()},
        "start": u.start_timestamp, "last": u.last_timestamp,
        "appended": bool(u.has_data_appended), "sync": u._sync_seq_cnt,
        "formats": {k: list(f.fields) for k, f in u.message_formats.items()},
        "release": u.get_version_info_str(),
    }


def _ours(f: ULogFile) -> dict[str, Any]:
    return {
        "data": [(d.name, d.multi_id, d.msg_id, [name for name, _ in d.fields],
                  {k: (a.dtype.str, a.tobytes()) for k, a in d.data.items()})
                 for d in f.topics],
        "changed": [(c.timestamp, c.name, c.value) for c in f.changed_parameters],
        "dropouts": [(d.timestamp, d.duration) for d in f.dropouts],
        "logged": [(m.timestamp, m.log_level, m.message) for m in f.logged_untagged],
        "tagged": {k: [(m.timestamp, m.log_level, m.message, m.tag) for m in ms]
                   for k, ms in f.logged_tagged.items()},
        "info": dict(f.info),
        "info_multiple": {k: [list(x) for x in lists] for k, lists in f.info_multiple.items()},
        "initial": dict(f.initial_parameters),
        "defaults": {k: dict(d) for k, d in f.default_parameters.items()},
        "start": f.start_timestamp, "last": f.last_timestamp,
        "appended": f.has_data_appended, "sync": f.sync_count,
        "formats": {k: list(x.fields) for k, x in f.formats.items()},
        "release": f.version_release(),
    }


def _assert_same(buf: bytes, topics: list[str] | None, what: str,
                 corruption: bool = True) -> ULogFile:
    ref = _pyulog(buf, topics)
    ours = read_ulog_bytes(buf, topics)
    a, b = _ref(ref), _ours(ours)
    differ = [k for k in a if a[k] != b[k]]
    assert not differ, (what, differ)
    if corruption:
        assert ours.corrupt == bool(ref.file_corruption), what
    return ours


# ----------------------------------------------------------------------------- intact logs

def test_equals_pyulog_on_every_shared_log(shared_data: Path) -> None:
    paths = sorted(shared_data.glob("**/*.ulg"))
    assert len(paths) == 5
    for path in paths:
        buf = path.read_bytes()
        for topics in _FILTERS:
            ours = _assert_same(buf, topics, f"{path.name} {topics}")
            assert ours.end_offset == len(buf) and ours.last_type == ""
            assert ours.bad_messages == 0


def test_shared_logs_with_appended_data_and_a_zero_tail(shared_data: Path) -> None:
    appended = read_ulog_bytes(
        (shared_data / "ulog" / "pyulog_sample_appended_multiple.ulg").read_bytes(), None)
    assert appended.has_data_appended and len(appended.appended_offsets) == 3
    assert not appended.corrupt
    buf = (shared_data / "aerial" / "ats_tactip1_px4.ulg").read_bytes()
    pos, size, _ = _messages(buf)[-1]
    end = pos + 3 + size  # the last message; zeros from there to the end (3390310, 507815)
    assert not any(buf[end:]) and len(buf) - end > 500_000
    ats = read_ulog_bytes(buf, list(ULOG_TOPICS))
    assert ats.skipped == (Skipped(end, len(buf) - end, zeros=True, to_end=True),)
    # what a user reads about it: where, how many bytes, what they were
    from ductam_logs.model.trial import IssueKind
    from ductam_logs.parsers.loader import load

    said = [i.message for i in load(shared_data / "aerial" / "ats_tactip1_px4.ulg").issues
            if i.kind is IssueKind.CORRUPTION]
    assert said == [f"the ULog reader skipped bytes holding no valid message: {len(buf) - end} "
                    f"bytes from byte {end} to the end of the file (all zeros); the readable "
                    "messages are kept"]


def _nested_dtype() -> np.dtype[np.void]:
    report = np.dtype([("esc_rpm", "<i4"), ("esc_voltage", "<f4"), ("_padding0", "u1", (4,))])
    return np.dtype([("timestamp", "<u8"), ("esc_count", "u1"), ("esc", report, (3,)),
                     ("name", "S6"), ("armed", "?"), ("_padding0", "u1", (3,))])


def _written_log(tmp_path: Path, name: str = "w.ulg") -> bytes:
    """Read and filtered topics interleaved with logged messages, a dropout and parameters;
    a nested array type with inner padding, a char array, trailing padding, two instances."""
    rng = np.random.default_rng(3)
    n = 400
    att = np.zeros(n, dtype=[("timestamp", "<u8"), ("q", "<f4", (4,))])
    att["timestamp"] = 1_000_000 + np.arange(n, dtype=np.uint64) * 4_000
    att["q"] = rng.normal(size=(n, 4))
    pos = np.zeros(n // 4, dtype=[("timestamp", "<u8"), ("x", "<f4"), ("y", "<f4")])
    pos["timestamp"] = 1_000_000 + np.arange(n // 4, dtype=np.uint64) * 16_000
    other = np.zeros(n, dtype=[("timestamp", "<u8"), ("v", "<f4", (7,))])
    other["timestamp"] = att["timestamp"] + 1
    esc = np.zeros(n // 8, dtype=_nested_dtype())
    esc["timestamp"] = 1_000_500 + np.arange(n // 8, dtype=np.uint64) * 32_000
    esc["esc_count"] = 3
    esc["esc"]["esc_rpm"] = rng.integers(0, 9000, size=(n // 8, 3))
    esc["name"] = b"quad"
    esc["armed"] = True
    outputs = np.zeros(n // 8, dtype=[("timestamp", "<u8"), ("output", "<f4", (8,))])
    outputs["timestamp"] = esc["timestamp"] + 3
    outputs["output"] = rng.uniform(1000, 2000, size=(n // 8, 8))
    path = writer.write_ulog_topics(
        tmp_path / name, [("vehicle_attitude", att), ("vehicle_local_position", pos),
                          ("not_read", other), ("esc_status", esc),
                          ("actuator_outputs", outputs), ("actuator_outputs", outputs[::2])],
        messages=[writer.ULogMessage(1_500_000, "hello", writer.LogLevel.WARNING),
                  writer.ULogMessage(2_000_000, "kill switch", writer.LogLevel.ERROR)],
        dropouts=[writer.ULogDropout(1_200_000, 40)],
        parameters={"MPC_A": 1, "MPC_B": 2.5}, info={"sys_name": "PX4", "ver_hw": "SITL"},
        nested_names={"esc": "esc_report"}, start_us=1_000_000)
    return path.read_bytes()


def test_equals_pyulog_on_written_logs(tmp_path: Path) -> None:
    buf = _written_log(tmp_path)
    for topics in (*_FILTERS, ["vehicle_attitude"], []):
        _assert_same(buf, topics, f"written {topics}")
    ours = read_ulog_bytes(buf, None)
    esc = next(t for t in ours.topics if t.name == "esc_status")
    names = [name for name, _ in esc.fields]
    assert "esc[2].esc_rpm" in names and "esc[0]._padding0[3]" in names  # inner padding kept
    assert names[-1] == "armed" and "name[5]" in names  # trailing padding dropped
    assert [t.multi_id for t in ours.topics if t.name == "actuator_outputs"] == [0, 1]
    assert [d.duration for d in ours.dropouts] == [40]
    assert [m.message for m in ours.logged] == ["hello", "kill switch"]


def _data_start(buf: bytes) -> int:
    pos = 16
    while buf[pos + 2] not in b"ALC":
        pos += 3 + struct.unpack_from("<H", buf, pos)[0]
    return pos


def test_equals_pyulog_on_cut_off_ends(shared_data: Path, tmp_path: Path) -> None:
    buf = _written_log(tmp_path)
    for cut in range(len(buf) - 64, len(buf) + 1, 7):  # every kind of cut-off end
        ours = _assert_same(buf[:cut], list(ULOG_TOPICS), f"written cut at {cut}")
        assert ours.end_offset <= cut and (ours.end_offset == cut) == (ours.last_type == "")
    rng = random.Random(11)
    for path in sorted(shared_data.glob("**/*.ulg")):
        real = path.read_bytes()
        start = _data_start(real)
        for _ in range(4):
            cut = rng.randrange(start, len(real))
            ours = _assert_same(real[:cut], list(ULOG_TOPICS), f"{path.name} cut at {cut}",
                                corruption=path.name != "ats_tactip1_px4.ulg")
            assert ours.end_offset <= cut


# ----------------------------------------------------------------------------- damaged logs

def _messages(buf: bytes) -> list[tuple[int, int, int]]:
    """(offset, payload size, type) of every message of an intact log."""
    out = []
    pos = 16
    while pos + 3 <= len(buf):
        size, msg_type = struct.unpack_from("<HB", buf, pos)
        if msg_type == 0 or size == 0 or pos + 3 + size > len(buf):
            break
        out.append((pos, size, msg_type))
        pos += 3 + size
    return out


def _rows(f: ULogFile) -> dict[tuple[str, int], list[bytes]]:
    """Each topic instance's rows as packed bytes."""
    out = {}
    for t in f.topics:
        cols = [np.ascontiguousarray(a).view(np.uint8).reshape(len(t), -1)
                for a in t.data.values()]
        out[(t.name, t.multi_id)] = [r.tobytes() for r in np.hstack(cols)]
    return out


def _is_subsequence(part: Sequence[bytes], whole: Sequence[bytes]) -> bool:
    it = iter(whole)
    return all(any(x == y for y in it) for x in part)


def _untouched_rows(buf: bytes, hit: npt.NDArray[np.bool_]
                    ) -> dict[tuple[str, int], list[bytes]]:
    """The rows of the intact log's data messages that no damaged byte (``hit``) falls in,
    of the topics whose ``A`` message is intact too (without it nothing says what they are)."""
    log = read_ulog_bytes(buf, list(ULOG_TOPICS))
    by_id = {t.msg_id: (t.name, t.multi_id) for t in log.topics}
    rows = _rows(log)
    sizes = {t.msg_id: len(rows[(t.name, t.multi_id)][0]) for t in log.topics}
    damaged = np.concatenate([[0], np.cumsum(hit)])
    out: dict[tuple[str, int], list[bytes]] = {k: [] for k in by_id.values()}
    for pos, size, msg_type in _messages(buf):
        intact = damaged[pos + 3 + size] == damaged[pos]
        msg_id = struct.unpack_from("<H", buf, pos + 3)[0] if size >= 2 else -1
        if msg_type == ord("A") and not intact:
            by_id.pop(struct.unpack_from("<H", buf, pos + 4)[0], None)
        if msg_type == ord("D") and msg_id in by_id and intact:
            out[by_id[msg_id]].append(buf[pos + 5:pos + 5 + sizes[msg_id]])
    return {k: rows for k, rows in out.items() if k in by_id.values()}


def _overwrite(buf: bytes, rng: random.Random, places: int
               ) -> tuple[bytes, npt.NDArray[np.bool_]]:
    """``buf`` with bytes overwritten at ``places`` places of its data section (1, 4 or 40
    bytes each), and the mask of the bytes written."""
    m = bytearray(buf)
    hit = np.zeros(len(buf), dtype=np.bool_)
    start = _data_start(buf)
    for _ in range(places):
        at = rng.randrange(start, len(m))
        for k in range(rng.choice((1, 1, 4, 40))):
            if at + k < len(m):
                m[at + k] = rng.randrange(256)
                hit[at + k] = True
    return bytes(m), hit


def _check_damaged(buf: bytes, damaged: bytes, hit: npt.NDArray[np.bool_],
                   what: str) -> tuple[int, int]:
    """Every untouched row is read, at least as many as pyulog reads; (ours, pyulog's)."""
    ours = _rows(read_ulog_bytes(damaged, list(ULOG_TOPICS)))
    ref = _pyulog(damaged, list(ULOG_TOPICS))
    theirs = {(d.name, d.multi_id): d for d in ref.data_list}
    got = [0, 0]
    for key, rows in _untouched_rows(buf, hit).items():
        mine = ours.get(key, [])
        assert _is_subsequence(rows, mine), (what, key, len(rows), len(mine))
        wanted = set(rows)
        got[0] += sum(r in wanted for r in mine)
        if key in theirs:
            got[1] += sum(r in wanted for r in _rows_of_pyulog(theirs[key]))
    assert got[0] >= got[1], what
    return got[0], got[1]


def _rows_of_pyulog(d: Any) -> list[bytes]:
    cols = [np.ascontiguousarray(a).view(np.uint8).reshape(len(a), -1)
            for a in d.data.values()]
    return [r.tobytes() for r in np.hstack(cols)]


def _headers_hit(buf: bytes, hit: npt.NDArray[np.bool_]) -> bool:
    """Whether a damaged byte falls in a message header or a data message's id."""
    starts = np.array([pos for pos, _, _ in _messages(buf)], dtype=np.int64)
    near = (starts[:, None] + np.arange(5)).ravel()
    return bool(hit[near[near < hit.size]].any())


def test_damaged_copies_keep_every_untouched_message(shared_data: Path, tmp_path: Path) -> None:
    rng = random.Random(13)
    logs = [("written", _written_log(tmp_path))] + [
        (p.name, p.read_bytes()) for p in sorted((shared_data / "ulog").glob("*.ulg"))
        if p.stat().st_size < 3_000_000]
    ours_total = theirs_total = 0
    exact = 0
    for name, buf in logs:
        for i in range(8):
            damaged, hit = _overwrite(buf, rng, rng.randint(2, 6))
            if rng.random() < 0.3:  # and the end cut off as well
                cut = rng.randrange(len(damaged) // 2, len(damaged))
                damaged = damaged[:cut]
                hit[cut:] = True
            ours, theirs = _check_damaged(buf, damaged, hit, f"{name} damaged {i}")
            ours_total += ours
            theirs_total += theirs
            if not _headers_hit(buf, hit) and len(damaged) == len(buf):
                # only payload bytes hit: the two readers agree exactly
                _assert_same(damaged, list(ULOG_TOPICS), f"{name} payload-damaged {i}",
                             corruption=False)
                exact += 1
    assert ours_total > theirs_total  # somewhere pyulog lost messages our reader kept
    assert exact >= 1


# ----------------------------------------------------------------------------- differences

def _msg(msg_type: str, body: bytes) -> bytes:
    return struct.pack("<HB", len(body), ord(msg_type)) + body


_SYNC = _msg("S", b"\x2f\x73\x13\x20\x25\x0c\xbb\x12")


def test_junk_is_skipped_to_the_next_message_not_to_the_next_sync(tmp_path: Path) -> None:
    """pyulog resynchronises over junk by searching the next sync message (when the log has
    any), losing every message before it; our reader resumes at the first place where
    plausible messages follow one another, so it keeps those messages."""
    buf = _written_log(tmp_path)
    msgs = [m for m in _messages(buf) if m[0] >= _data_start(buf)]
    cut = msgs[len(msgs) // 3][0]
    later = msgs[2 * len(msgs) // 3][0]
    damaged = (buf[:cut] + _SYNC + b"\0\0\0" + b"\xff" * 37 + buf[cut:later] + _SYNC
               + buf[later:])
    ours = read_ulog_bytes(damaged, list(ULOG_TOPICS))
    ref = _pyulog(damaged, list(ULOG_TOPICS))
    intact = read_ulog_bytes(buf, list(ULOG_TOPICS))
    assert [len(t) for t in ours.topics] == [len(t) for t in intact.topics]
    assert ours.skipped == (Skipped(cut + len(_SYNC), 40),)
    assert sum(len(d.data["timestamp"]) for d in ref.data_list) < sum(
        len(t) for t in ours.topics)  # pyulog jumped to the second sync message


def test_a_malformed_message_is_skipped_and_reading_goes_on(tmp_path: Path) -> None:
    """A logged string too short for its header makes pyulog stop reading the data section
    (its unpacking fails); the message is malformed, not the bytes after it: our reader
    skips it (resynchronising at the next message) and reads on."""
    buf = _written_log(tmp_path)
    msgs = [m for m in _messages(buf) if m[0] >= _data_start(buf)]
    at = msgs[len(msgs) // 2][0]
    damaged = buf[:at] + _msg("L", b"6\x01\x02") + buf[at:]
    ours = read_ulog_bytes(damaged, list(ULOG_TOPICS))
    intact = read_ulog_bytes(buf, list(ULOG_TOPICS))
    assert ours.skipped == (Skipped(at, 6),) and ours.corrupt
    assert _ours(ours)["data"] == _ours(intact)["data"]
    ref = _pyulog(damaged, list(ULOG_TOPICS))
    assert sum(len(d.data["timestamp"]) for d in ref.data_list) < sum(
        len(t) for t in ours.topics)


def test_a_message_that_does_not_decode_is_left_out(tmp_path: Path) -> None:
    """An info message whose value does not fit its declared type is counted, and the
    reader resynchronises after it (pyulog stops reading the data section there)."""
    buf = _written_log(tmp_path)
    msgs = [m for m in _messages(buf) if m[0] >= _data_start(buf)]
    at = msgs[len(msgs) // 2][0]
    key = b"int32_t bad_value"
    damaged = buf[:at] + _msg("I", bytes([len(key)]) + key + b"\x01\x02") + buf[at:]
    ours = read_ulog_bytes(damaged, list(ULOG_TOPICS))
    assert ours.corrupt and "bad_value" not in ours.info
    assert _ours(ours)["data"] == _ours(read_ulog_bytes(buf, list(ULOG_TOPICS)))["data"]


def test_a_message_of_an_unknown_type_is_skipped_silently(tmp_path: Path) -> None:
    """The specification asks readers to skip message types they do not know (pyulog does
    too): no corruption, everything else read alike."""
    buf = _written_log(tmp_path)
    msgs = [m for m in _messages(buf) if m[0] >= _data_start(buf)]
    at = msgs[len(msgs) // 2][0]
    damaged = buf[:at] + _msg("X", b"a future message type" * 3) + buf[at:]
    ours = _assert_same(damaged, list(ULOG_TOPICS), "unknown type")
    assert not ours.corrupt


def test_an_add_logged_message_given_again_keeps_the_rows_before_it(tmp_path: Path) -> None:
    """A topic added twice with the same id, name and instance (a log's data section
    appended to itself, as bench/bounds.py builds its large ULog): pyulog starts the topic
    over at the second ``A`` message and drops the rows before it; our reader keeps them."""
    buf = _written_log(tmp_path)
    msgs = _messages(buf)
    adds = [buf[p:p + 3 + size] for p, size, t in msgs if t == ord("A")]
    at = msgs[len(msgs) // 2][0]
    damaged = buf[:at] + b"".join(adds) + buf[at:]
    ours = read_ulog_bytes(damaged, list(ULOG_TOPICS))
    assert _ours(ours)["data"] == _ours(read_ulog_bytes(buf, list(ULOG_TOPICS)))["data"]
    assert not ours.corrupt
    ref = _pyulog(damaged, list(ULOG_TOPICS))
    assert sum(len(d.data["timestamp"]) for d in ref.data_list) < sum(
        len(t) for t in ours.topics)


def test_implausible_sizes_and_nesting_cost_nothing(tmp_path: Path) -> None:
    """A format whose row cannot fit in a message (65535 x 65535 nested bytes) is never
    flattened; its data messages are left out; a header claiming 65535 bytes of junk is
    resynchronised over; time and memory stay small."""
    buf = _written_log(tmp_path)
    start = _data_start(buf)
    hostile = (_msg("F", b"blob:uint8_t[65535] b") + _msg("F", b"huge:blob[65535] x")
               + _msg("F", b"deep:uint64_t timestamp;huge inner"))
    add = _msg("A", b"\x00\x63\x00deep")
    damaged = buf[:start] + hostile + add + _msg("D", b"\x63\x00" + bytes(50)) + buf[start:]
    damaged += b"\xff\xffZ" + bytes(100)
    t0 = time.process_time()
    ours = read_ulog_bytes(damaged, None)
    assert time.process_time() - t0 < 5.0
    assert "deep" not in {t.name for t in ours.topics}
    assert ours.skipped and ours.skipped[-1].to_end
    intact = read_ulog_bytes(buf, None)
    assert _ours(ours)["data"] == _ours(intact)["data"]


def test_junk_payloads_are_not_taken_for_messages() -> None:
    """What lets a damaged header that still looks like an info, parameter, logged or sync
    message be recognised as junk (the reader then resynchronises instead of reading
    kilobytes of data as one text message)."""
    from ductam_logs.parsers.ulog import values

    key = b"float MPC_XY_P"
    assert values.key_value(bytes([len(key)]) + key + struct.pack("<f", 0.5)).value == 0.5
    with pytest.raises(values.MalformedMessageError):
        values.key_value(b"\x05\x01\x02 \xff\x03" + bytes(4))  # a key that is not text
    head = b"6" + struct.pack("<Q", 1_000_000)
    assert values.logged(head + b"hello", tagged=False)[2] == 1_000_000
    with pytest.raises(values.MalformedMessageError):
        values.logged(b"6" + struct.pack("<Q", 1 << 60) + b"hello", tagged=False)
    with pytest.raises(values.MalformedMessageError):
        values.sync(bytes(8))
