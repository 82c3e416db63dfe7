"""Our reader of PX4 ULog files (PX4 docs, "ULog File Format"), from bytes in memory.

:func:`read_ulog_bytes` reads the header and the definitions section message by message (a
few thousand messages: formats, info, parameters), then walks the data section's headers
(:func:`~ductam_logs.parsers.ulog.walk.walk`: no per-message decoding), decodes the few
non-data messages in order (``A``, ``P``, ``L``, ``C``, ``O``, ...) and gathers each wanted
topic's data messages with one numpy gather into a structured array of the topic's flattened
layout (:mod:`~ductam_logs.parsers.ulog.formats`). Appended data (incompat flag bit 0) is read
segment by segment: each segment ends at the next appended-data offset and a message crossing
it is dropped (the logger restarted there).

Damaged bytes: where a header is not a well-formed message (an unknown type whose payload
holds a place to resume, a size its type cannot have, a data message of an id never added or
of the wrong size for its topic, a message that does not decode), reading resumes at the next
sync message, data message of a known id and exact size, or add-logged message of a known
format followed by plausible messages (:func:`~ductam_logs.parsers.ulog.walk.resync`), and the
stretch is recorded in ``skipped``; the non-data message before such a header goes with it
(its size field is the likeliest to be damaged). Definitions that do not decode, add-logged
messages naming no usable format (or an id already given to another topic) and unusable
appended-data offsets are left out and counted in ``bad_messages``. Unknown message types
are skipped silently, as the specification asks.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Final

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import sliding_window_view

from ductam_logs.parsers.ulog import values as v
from ductam_logs.parsers.ulog.formats import (
    MAX_ROW,
    FormatError,
    Layout,
    MessageFormat,
    NestingError,
    layout_of,
    logged_size,
    parse_format,
)
from ductam_logs.parsers.ulog.records import (
    Dropout,
    LoggedMessage,
    ParameterChange,
    Skipped,
    TopicData,
    ULogFile,
    Value,
    frozen_map,
)
from ductam_logs.parsers.ulog.walk import (
    first_bad,
    first_bad_data,
    headers_ok,
    resync,
    walk,
)
from ductam_logs.parsers.ulog.wire import (
    DEFINITION_TYPES,
    HEADER,
    HEADER_BYTES,
    KNOWN_TYPES,
    SECTION_END_TYPES,
    U64,
    ULOG_MAGIC,
)

__all__ = ["NestingError", "ULogError", "read_ulog_bytes"]

IntArray = npt.NDArray[np.int64]
#: Bytes of data-section headers walked per step before they are checked.
_CHUNK: Final = 1 << 20
_D: Final = ord("D")
_A: Final = ord("A")
_S: Final = ord("S")


class ULogError(ValueError):
    """The bytes cannot be read as a ULog at all (header, unknown incompatible flags)."""


@dataclass
class _Topic:
    """A topic instance added by an ``A`` message."""

    add: v.AddLogged
    at: int
    layout: Layout | None  # None: not wanted


@dataclass
class _State:
    """What the reader has gathered so far (private, filled in file order)."""

    buf: bytes
    u8: npt.NDArray[np.uint8]
    wanted: Collection[str] | None
    formats: dict[str, MessageFormat] = field(default_factory=dict)
    info: dict[str, Value] = field(default_factory=dict)
    info_types: dict[str, str] = field(default_factory=dict)
    info_multiple: dict[str, list[list[Value]]] = field(default_factory=dict)
    initial: dict[str, Value] = field(default_factory=dict)
    defaults: dict[int, dict[str, Value]] = field(default_factory=dict)
    changes: list[tuple[int, str, Value]] = field(default_factory=list)  # (offset, name, value)
    dropouts: list[tuple[int, int]] = field(default_factory=list)  # (offset, ms)
    logged: list[tuple[int, int, int, int, str]] = field(default_factory=list)
    topics: dict[int, _Topic] = field(default_factory=dict)
    skipped: list[Skipped] = field(default_factory=list)
    data_starts: list[IntArray] = field(default_factory=list)
    compat: tuple[int, ...] = (0,) * 8
    incompat: tuple[int, ...] = (0,) * 8
    appended: tuple[int, ...] = ()
    sync_count: int = 0
    bad: int = 0
    end_offset: int = -1
    last_type: str = ""
    # data message ids: known (added) and the payload size a wanted one must have (-1: any)
    known_id: npt.NDArray[np.bool_] = field(
        default_factory=lambda: np.zeros(1 << 16, dtype=np.bool_))
    want_size: IntArray = field(default_factory=lambda: np.full(1 << 16, -1, dtype=np.int64))
    # data message ids whose rows are gathered (wanted topics with a usable layout)
    gather_id: npt.NDArray[np.bool_] = field(
        default_factory=lambda: np.zeros(1 << 16, dtype=np.bool_))

    def skip(self, start: int, end: int) -> None:
        if end > start:
            zeros = not self.u8[start:end].any()
            self.skipped.append(Skipped(start, end - start, zeros, end >= len(self.buf)))

    def _plausible(self, u8: npt.NDArray[np.uint8], starts: IntArray,
                   unknown_ids: bool) -> npt.NDArray[np.bool_]:
        sizes = u8[starts].astype(np.int64) | (u8[starts + 1].astype(np.int64) << 8)
        types = u8[starts + 2]
        ok = headers_ok(u8, starts, u8.size)
        data = np.flatnonzero(ok & (types == _D))
        if data.size:
            at = starts[data]
            ids = u8[at + 3].astype(np.int64) | (u8[at + 4].astype(np.int64) << 8)
            known = self.known_id[ids]
            fits = known & (self.want_size[ids] == sizes[data])
            ok[data] = fits | (~known if unknown_ids else False)
        return ok

    def plausible(self, u8: npt.NDArray[np.uint8], starts: IntArray) -> npt.NDArray[np.bool_]:
        """Well-formed messages (:func:`headers_ok`) whose data messages have an added id
        and their topic's size."""
        return self._plausible(u8, starts, unknown_ids=False)

    def follows(self, u8: npt.NDArray[np.uint8], starts: IntArray) -> npt.NDArray[np.bool_]:
        """Messages that may follow a resume point: as :meth:`plausible`, but a data message
        of an id not added yet passes (its ``A`` message may be among those that follow)."""
        return self._plausible(u8, starts, unknown_ids=True)

    def strong(self, u8: npt.NDArray[np.uint8], starts: IntArray) -> npt.NDArray[np.bool_]:
        """Data messages of an added id and their topic's exact size (junk hardly ever has
        both: a resume point by itself)."""
        return self.plausible(u8, starts) & (u8[starts + 2] == _D)

    def anchor(self, u8: npt.NDArray[np.uint8], starts: IntArray) -> npt.NDArray[np.bool_]:
        """Where reading may resume in the data section: a plausible data message (its id
        and size are checked), sync message or add-logged message of a known format; not
        another type, whose size field nothing checks (a junk 'I' header could swallow
        kilobytes of good messages)."""
        types = u8[starts + 2]
        ok = self.plausible(u8, starts) & ((types == _D) | (types == _S) | (types == _A))
        for i in np.flatnonzero(ok & (types == _A)).tolist():  # names a known format
            at = int(starts[i])
            size = int(u8[at]) | (int(u8[at + 1]) << 8)
            ok[i] = v.text(self.buf[at + 6:at + 3 + size]) in self.formats
        return ok


# ----------------------------------------------------------------------------- messages

def _definition(st: _State, msg_type: int, payload: bytes, at: int) -> None:
    """One message of the definitions section (B, F, I, M, P, Q; others are skipped)."""
    if msg_type == ord("F"):
        fmt = parse_format(payload)
        st.formats[fmt.name] = fmt
    elif msg_type == ord("P"):
        kv = v.key_value(payload)
        st.initial[kv.key] = kv.value
    elif msg_type == ord("B"):
        flags = v.flag_bits(payload)
        if flags.incompat[0] & ~1 or any(flags.incompat[1:]):
            raise ULogError("unknown incompatible flag set: the log cannot be read")
        st.compat, st.incompat, st.appended = flags.compat, flags.incompat, flags.appended_offsets
    else:
        _common(st, msg_type, payload)


def _common(st: _State, msg_type: int, payload: bytes) -> None:
    """I, M and Q messages (either section)."""
    if msg_type == ord("I"):
        kv = v.key_value(payload)
        st.info[kv.key] = kv.value
        st.info_types[kv.key] = kv.type
    elif msg_type == ord("M"):
        continued, kv = v.info_multiple(payload)
        lists = st.info_multiple.get(kv.key)
        if lists is None:
            st.info_multiple[kv.key] = [[kv.value]]
            st.info_types.setdefault(f"M:{kv.key}", kv.type)
        elif continued:
            lists[-1].append(kv.value)
        else:
            lists.append([kv.value])
    elif msg_type == ord("Q"):
        bits, kv = v.parameter_default(payload)
        for bit in range(8):
            if bits & (1 << bit):
                st.defaults.setdefault(bit, {})[kv.key] = kv.value


def _add(st: _State, payload: bytes, at: int) -> bool:
    """An ``A`` message; True when it added a topic instance."""
    add = v.add_logged(payload)
    old = st.topics.get(add.msg_id)
    if old is not None:
        if (old.add.name, old.add.multi_id) != (add.name, add.multi_id):
            st.bad += 1  # an id given to a second topic: the first one keeps it
        return False
    wanted = st.wanted is None or add.name in st.wanted
    try:  # only a wanted topic is flattened; any other is only sized (and checked)
        layout = layout_of(st.formats, add.name) if wanted else None
        size = (logged_size(st.formats, add.name) if layout is None else layout.itemsize)
    except FormatError:
        st.bad += 1
        return False
    st.known_id[add.msg_id] = True
    st.want_size[add.msg_id] = 2 + size if size <= MAX_ROW else 1 << 17  # never matches
    st.topics[add.msg_id] = _Topic(add, at, layout)
    st.gather_id[add.msg_id] = layout is not None and layout.itemsize > 0
    return True


def _data_message(st: _State, msg_type: int, payload: bytes, at: int) -> bool:
    """One non-``D`` message of the data section; True when it added a topic instance."""
    if msg_type == ord("A"):
        return _add(st, payload, at)
    if msg_type == ord("P"):
        kv = v.key_value(payload)
        st.changes.append((at, kv.key, kv.value))
    elif msg_type in (ord("L"), ord("C")):
        level, tag, t_us, text = v.logged(payload, msg_type == ord("C"))
        st.logged.append((at, level, tag, t_us, text))
    elif msg_type == ord("O"):
        st.dropouts.append((at, v.dropout(payload)))
    elif msg_type == ord("S"):
        v.sync(payload)
        st.sync_count += 1
    elif msg_type in (ord("I"), ord("M"), ord("Q")):
        _common(st, msg_type, payload)
    # R (remove logged topic), F and B in the data section: nothing to keep
    return False


# ----------------------------------------------------------------------------- sections

def _definitions(st: _State) -> int:
    """Read the definitions section; the offset of the first data-section message."""
    buf, n = st.buf, len(st.buf)
    pos = HEADER_BYTES
    while pos + 3 <= n:
        size, msg_type = HEADER.unpack_from(buf, pos)
        end = pos + 3 + size
        if msg_type in SECTION_END_TYPES and size > 0 and end <= n:
            return pos
        if msg_type in KNOWN_TYPES and size > 0:
            if end > n:
                st.end_offset, st.last_type = pos, chr(msg_type)
                return n
            if msg_type in DEFINITION_TYPES:
                try:
                    _definition(st, msg_type, buf[pos + 3:end], pos)
                except (v.MalformedMessageError, FormatError):
                    st.bad += 1
            pos = end
            continue
        nxt = resync(buf, st.u8, pos, st.follows)
        if not (msg_type not in KNOWN_TYPES and size > 0 and nxt == end):
            st.skip(pos, nxt)  # else a message of a type this reader does not know: skipped
        pos = nxt
    if pos < n:
        st.end_offset, st.last_type = pos, "?"
    return n


def _segment(st: _State, pos: int, seg_end: int) -> None:
    """Walk the data section from ``pos`` to ``seg_end`` (the file's end or the next
    appended-data offset)."""
    buf, u8 = st.buf, st.u8
    n = len(buf)
    while pos < seg_end:
        starts_list, after = walk(buf, pos, min(pos + _CHUNK, seg_end - 1))
        if not starts_list:  # 1 or 2 bytes left: a header cut short
            if seg_end == n:
                st.end_offset, st.last_type = pos, "?"
            return
        starts = np.array(starts_list, dtype=np.int64)
        end = first_bad(u8, starts, seg_end)
        bad_at = _accept(st, starts, end, end < starts.size and _cut(st, int(starts[end]),
                                                                      seg_end))
        if bad_at == starts.size:
            pos = after
            continue
        q = int(starts[bad_at])
        if q + 3 > seg_end:
            if seg_end == n:
                st.end_offset, st.last_type = q, "?"
            return
        size, msg_type = HEADER.unpack_from(buf, q)
        end = q + 3 + size
        if _cut(st, q, seg_end):
            if seg_end == n:
                st.end_offset, st.last_type = q, chr(msg_type)
            return  # before appended data: the logger stopped inside this message
        nxt = min(resync(buf, u8, q, st.follows, st.anchor, st.strong), seg_end)
        if not (msg_type not in KNOWN_TYPES and size > 0 and nxt == end):
            st.skip(q, nxt)  # else a message of a type this reader does not know: skipped
        pos = nxt


def _cut(st: _State, pos: int, limit: int) -> bool:
    """Whether the message at ``pos`` is well-formed but runs past ``limit`` (the end of the
    file or of an appended-data segment) and no readable message starts after it: the file
    was cut there (or the logger stopped). Otherwise its header is junk."""
    size = int(st.u8[pos]) | (int(st.u8[pos + 1]) << 8)
    if pos + 3 + size <= limit:
        return False
    if not headers_ok(st.u8, np.array([pos], dtype=np.int64), pos + 3 + size)[0]:
        return False
    return resync(st.buf, st.u8, pos, st.follows, st.anchor, st.strong, limit) >= limit


def _keep_data(st: _State, starts: IntArray) -> None:
    """Keep the offsets of the data messages among ``starts`` whose rows are gathered."""
    u8 = st.u8
    data = starts[u8[starts + 2] == _D]
    ids = u8[data + 3].astype(np.int64) | (u8[data + 4].astype(np.int64) << 8)
    st.data_starts.append(data[st.gather_id[ids]])


def _accept(st: _State, starts: IntArray, end: int, cut: bool) -> int:
    """Take the messages ``starts[:end]`` (well-formed headers) in order; the index where
    taking stopped (``end`` unless earlier).

    Taking stops at a data message of an id not added before it or of the wrong size for its
    topic, and at a non-data message that does not decode (the reader resynchronises there).
    A non-data message (other than ``A`` or ``S``) just before a place where taking stops is
    not taken either: its size field is the likeliest to be damaged (it led to the bad
    header). An
    ``A`` message may make a later data message valid: the check is redone after one.
    ``cut``: the header at ``end`` is a message cut off by the end (nothing is held back for
    it)."""
    buf, u8 = st.buf, st.u8
    done = 0
    while True:
        stop = done + first_bad_data(u8, starts[done:end], st.known_id, st.want_size)
        hold = (stop < starts.size and stop > done and not (cut and stop == end)
                and int(u8[starts[stop - 1] + 2]) not in (_D, _A, _S))
        take = stop - 1 if hold else stop
        chunk = starts[done:take]
        types = u8[chunk + 2]
        added = False
        for i in np.flatnonzero(types != _D).tolist():
            at = int(chunk[i])
            size = int(u8[at]) | (int(u8[at + 1]) << 8)
            try:
                added |= _data_message(st, int(types[i]), buf[at + 3:at + 3 + size], at)
            except (v.MalformedMessageError, FormatError):
                _keep_data(st, chunk[:i])
                return done + i
        _keep_data(st, chunk)
        done = take
        if not added or done == end:
            return done


def _segments(st: _State, data_start: int) -> list[tuple[int, int]]:
    n = len(st.buf)
    bounds = [data_start]
    if st.incompat[0] & 1:
        for offset in st.appended:
            if offset >= n:
                break  # beyond the end: the file was cut before it (reported as truncated)
            if offset >= bounds[-1]:
                bounds.append(offset)
            else:
                st.bad += 1  # an offset before the data or going backwards: not used
    bounds.append(n)
    return [(a, b) for a, b in pairwise(bounds) if b > a]


# ----------------------------------------------------------------------------- gathering

_Times = list[tuple[IntArray, npt.NDArray[np.uint64]]]


def _gather(st: _State) -> tuple[list[TopicData], _Times]:
    """Every wanted topic's rows (data messages checked by :func:`_accept`); (topics, the
    offsets and timestamps of each timed topic's rows)."""
    u8 = st.u8
    starts = (np.concatenate(st.data_starts) if st.data_starts
              else np.zeros(0, dtype=np.int64))
    ids = u8[starts + 3].astype(np.int64) | (u8[starts + 4].astype(np.int64) << 8)
    order = np.argsort(ids, kind="stable")
    ids_sorted = ids[order]
    topics: list[TopicData] = []
    times: _Times = []
    for msg_id, topic in st.topics.items():
        layout = topic.layout
        if layout is None or layout.itemsize == 0:
            continue
        lo, hi = np.searchsorted(ids_sorted, [msg_id, msg_id + 1])
        if hi == lo:
            continue
        at = starts[order[lo:hi]]  # file order (stable sort)
        raw = sliding_window_view(u8, layout.itemsize)[at + 5]
        if layout.timestamp_offset >= 0:
            off = layout.timestamp_offset
            times.append((at, np.ascontiguousarray(raw[:, off:off + 8]).view("<u8").reshape(-1)))
        rows = raw.view(layout.dtype).reshape(-1)
        data = {name: rows[name] for name in layout.dtype.names or ()}
        topics.append(TopicData(topic.add.name, topic.add.multi_id, msg_id, layout.fields,
                                frozen_map(data)))
    topics.sort(key=lambda t: (t.name, t.multi_id))
    return topics, times


def _dated(start: int, times: _Times, offsets: list[int]) -> list[int]:
    """The largest data timestamp before each offset (at least ``start``)."""
    if not offsets:
        return []
    if not times:
        return [start] * len(offsets)
    at = np.concatenate([a for a, _ in times])
    by_pos = np.argsort(at, kind="stable")
    at = at[by_pos]
    ts = np.concatenate([t for _, t in times])[by_pos]
    running = np.maximum.accumulate(np.maximum(ts, np.uint64(start)))
    idx = np.searchsorted(at, np.array(offsets, dtype=np.int64)) - 1
    return [int(running[i]) if i >= 0 else start for i in idx.tolist()]


def read_ulog_bytes(buf: bytes, topics: Collection[str] | None = None) -> ULogFile:
    """Read a whole ULog file held in ``buf``, gathering only ``topics`` (None: all).

    Raises:
        ULogError: no ULog header, or an incompatible flag this reader does not know.
        NestingError: a logged topic's format contains itself.
    """
    if len(buf) < HEADER_BYTES or not buf.startswith(ULOG_MAGIC):
        raise ULogError("not a ULog header")
    wanted = None if topics is None else frozenset(topics)
    st = _State(buf, np.frombuffer(buf, dtype=np.uint8), wanted)
    start = int(U64.unpack_from(buf, 8)[0])
    data_start = _definitions(st)
    if st.end_offset < 0:
        for seg_start, seg_end in _segments(st, data_start):
            _segment(st, seg_start, seg_end)
            if st.end_offset >= 0:
                break
    gathered, times = _gather(st)
    last = max([start] + [int(t.max()) for _, t in times])
    change_t = _dated(start, times, [c[0] for c in st.changes])
    drop_t = _dated(start, times, [d[0] for d in st.dropouts])
    logged = tuple(LoggedMessage(t_us, level, text, tag)
                   for _, level, tag, t_us, text in st.logged)
    return ULogFile(
        version=buf[7], start_timestamp=start, last_timestamp=last,
        compat_flags=st.compat, incompat_flags=st.incompat, appended_offsets=st.appended,
        formats=frozen_map(st.formats), topics=tuple(gathered), info=frozen_map(st.info),
        info_types=frozen_map(st.info_types),
        info_multiple=frozen_map({k: tuple(tuple(x) for x in lists)
                               for k, lists in st.info_multiple.items()}),
        initial_parameters=frozen_map(st.initial),
        default_parameters=frozen_map({k: frozen_map(d) for k, d in st.defaults.items()}),
        changed_parameters=tuple(ParameterChange(t, name, value) for t, (_, name, value)
                                 in zip(change_t, st.changes, strict=True)),
        dropouts=tuple(Dropout(t, ms) for t, (_, ms) in zip(drop_t, st.dropouts, strict=True)),
        logged=logged, sync_count=st.sync_count, skipped=tuple(st.skipped),
        bad_messages=st.bad,
        end_offset=st.end_offset if st.end_offset >= 0 else len(buf),
        last_type=st.last_type, file_size=len(buf))


