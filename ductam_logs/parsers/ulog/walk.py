"""Walking ULog message headers over bytes in memory, and resynchronising after junk.

:func:`walk` follows ``uint16 size, uint8 type`` headers with as little Python per message as
possible (two byte reads and an add): it does not look at the types, so its positions are
checked afterwards, all at once, with numpy (:func:`first_bad`). :func:`resync` finds where
readable messages start again after bytes that are not messages: at the first offset where a
sync message starts, or where :data:`CHAIN` plausible messages follow one another (or reach
the end of the file); candidates are screened in blocks with numpy, so junk costs a few
nanoseconds per byte (3 MB of zeros: milliseconds).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

import numpy as np
import numpy.typing as npt

from ductam_logs.parsers.ulog.wire import KNOWN_TYPES, MAX_PAYLOAD, SYNC_MAGIC

__all__ = ["CHAIN", "KNOWN_TABLE", "chain_ok", "first_bad", "first_bad_data", "headers_ok",
           "resync",
           "walk"]

IntArray = npt.NDArray[np.int64]
U8 = npt.NDArray[np.uint8]

#: Plausible messages in a row that count as a place where reading can go on.
CHAIN: Final = 4
#: Bytes screened per block while resynchronising.
_BLOCK: Final = 1 << 16
#: Known message types as a 256-entry truth table.
KNOWN_TABLE: Final = np.array([i in KNOWN_TYPES for i in range(256)], dtype=np.bool_)
_SYNC_HEADER: Final = b"\x08\x00S" + SYNC_MAGIC
_D: Final = ord("D")


def walk(buf: bytes, pos: int, stop: int) -> tuple[list[int], int]:
    """Message starts from ``pos`` while they start before ``stop`` and their header is in
    ``buf``: (starts, the offset after the last one). Types and sizes are not checked here."""
    out: list[int] = []
    append = out.append
    last = min(stop, len(buf) - 3)
    while pos <= last:
        append(pos)
        pos += buf[pos] + (buf[pos + 1] << 8) + 3
    return out, pos


def sizes_types(u8: U8, starts: IntArray) -> tuple[IntArray, U8]:
    """Payload sizes and type bytes of the messages at ``starts``."""
    sizes = u8[starts].astype(np.int64) | (u8[starts + 1].astype(np.int64) << 8)
    return sizes, u8[starts + 2]


#: Payload sizes a message type must have, as (smallest, largest).
_SIZE_RULES: Final = {
    "B": (40, MAX_PAYLOAD), "A": (4, 3 + 255), "R": (2, 2), "S": (8, 8), "O": (2, 2),
    "L": (9, MAX_PAYLOAD), "C": (11, MAX_PAYLOAD),
}
_MIN_SIZE: Final = np.ones(256, dtype=np.int64)
_MAX_SIZE: Final = np.full(256, MAX_PAYLOAD, dtype=np.int64)
for _letter, (_lo, _hi) in _SIZE_RULES.items():
    _MIN_SIZE[ord(_letter)], _MAX_SIZE[ord(_letter)] = _lo, _hi
#: Types whose payload starts with a key length (after one flag byte for M and Q).
_KEYED: Final = {ord("P"): 0, ord("I"): 0, ord("M"): 1, ord("Q"): 1}
#: Levels of logged strings: ASCII '0'..'7' (as PX4 writes them) or 0..7.
_LEVEL_OK: Final = np.zeros(256, dtype=np.bool_)
_LEVEL_OK[list(range(8)) + list(range(ord("0"), ord("8")))] = True


def headers_ok(u8: U8, starts: IntArray, limit: int) -> npt.NDArray[np.bool_]:
    """Which ``starts`` (each at most ``len(u8) - 3``) hold a well-formed message: a known
    type, a size its type allows, inside ``limit``; a key/value message's key length inside
    it, a logged string's level 0..7. Data messages' ids are checked by the caller."""
    sizes, types = sizes_types(u8, starts)
    ok = (KNOWN_TABLE[types] & (sizes >= _MIN_SIZE[types]) & (sizes <= _MAX_SIZE[types])
          & (starts + 3 + sizes <= limit))
    readable = starts + 4 + 1 <= u8.size  # the payload bytes checked below are in the file
    for letter, skip in _KEYED.items():
        at = np.flatnonzero(ok & (types == letter) & readable)
        if at.size:
            key_len = u8[starts[at] + 3 + skip].astype(np.int64)
            ok[at] = (key_len > 0) & (1 + skip + key_len <= sizes[at])
    for letter in (ord("L"), ord("C")):
        at = np.flatnonzero(ok & (types == letter) & readable)
        if at.size:
            ok[at] = _LEVEL_OK[u8[starts[at] + 3]]
    return ok


def first_bad(u8: U8, starts: IntArray, limit: int) -> int:
    """Index of the first start whose header is not a well-formed message
    (:func:`headers_ok`), or ``len(starts)``."""
    if starts.size == 0:
        return 0
    hit = np.flatnonzero(~headers_ok(u8, starts, limit))
    return int(hit[0]) if hit.size else int(starts.size)


def first_bad_data(u8: U8, starts: IntArray, known_id: npt.NDArray[np.bool_],
                   want_size: IntArray) -> int:
    """Index of the first data (``D``) message among ``starts`` whose id is not known or
    whose payload size is not ``want_size[id]``, or ``len(starts)``."""
    if starts.size == 0:
        return 0
    sizes, types = sizes_types(u8, starts)
    data = np.flatnonzero(types == _D)
    if data.size == 0:
        return int(starts.size)
    at = starts[data]
    ids = u8[at + 3].astype(np.int64) | (u8[at + 4].astype(np.int64) << 8)
    hit = np.flatnonzero(~known_id[ids] | (want_size[ids] != sizes[data]))
    return int(data[hit[0]]) if hit.size else int(starts.size)


#: ``plausible(u8, starts) -> mask``: which candidate starts are plausible messages
#: (known type, non-zero size, inside the file, and whatever the caller knows: e.g. a data
#: message's id and size).
Plausible = Callable[[U8, IntArray], npt.NDArray[np.bool_]]


def _cut_tail(u8: U8, starts: IntArray, n: int) -> npt.NDArray[np.bool_]:
    """Which ``starts`` hold a well-formed header whose message runs past ``n`` (the end)."""
    sizes = u8[starts].astype(np.int64) | (u8[starts + 1].astype(np.int64) << 8)
    return headers_ok(u8, starts, 1 << 62) & (starts + 3 + sizes > n)


def chain_ok(u8: U8, start: int, plausible: Plausible, limit: int | None = None) -> bool:
    """Whether :data:`CHAIN` plausible messages start at ``start`` (or fewer up to the end
    ``limit``, default ``len(u8)``, possibly the last one cut off there)."""
    n = u8.size if limit is None else limit
    pos = start
    for _ in range(CHAIN):
        if pos == n:
            return True
        if pos + 3 > n:
            return False
        arr = np.array([pos], dtype=np.int64)
        if _cut_tail(u8, arr, n)[0]:
            return True
        if not plausible(u8, arr)[0]:
            return False
        pos += 3 + (int(u8[pos]) | (int(u8[pos + 1]) << 8))
    return True


def resync(buf: bytes, u8: U8, pos: int, follows: Plausible,
           anchor: Plausible | None = None, strong: Plausible | None = None,
           limit: int | None = None) -> int:
    """The first offset after ``pos`` where readable messages start again, or ``limit``
    (default: ``len(buf)``; the search stops there).

    A resume point is a sync message, or a start that ``anchor`` accepts (default:
    ``follows``) whose next message ``follows`` accepts (or which ends at the end of the
    file), and which is either ``strong`` (e.g. a data message of a known id and its
    topic's exact size: junk hardly ever looks like one) or followed by :data:`CHAIN`
    messages in all that ``follows`` accepts."""
    n = len(buf) if limit is None else limit
    first = follows if anchor is None else anchor
    at = pos + 1
    while at + 3 <= n:
        end = min(n - 3, at + _BLOCK)
        cand = np.arange(at, end + 1, dtype=np.int64)
        cand = cand[first(u8, cand)]
        if cand.size:  # the next header must be plausible too (or the end of the file)
            nxt = cand + 3 + (u8[cand].astype(np.int64) | (u8[cand + 1].astype(np.int64) << 8))
            inside = nxt + 3 <= n
            ok = nxt == n
            ok[inside] |= follows(u8, nxt[inside]) | _cut_tail(u8, nxt[inside], n)
            cand = cand[ok]
        sure = (strong(u8, cand) if strong is not None and cand.size
                else np.zeros(cand.size, dtype=np.bool_))
        sync = buf.find(_SYNC_HEADER, at, end + 3 + len(_SYNC_HEADER))
        for c, is_sure in zip(cand.tolist(), sure.tolist(), strict=True):
            if 0 <= sync < c:
                return sync
            if is_sure or chain_ok(u8, c, follows, n):
                return int(c)
        if sync >= 0:
            return sync
        at = end + 1
    return n
