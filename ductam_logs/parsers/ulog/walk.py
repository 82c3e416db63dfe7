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

from ductam_logs.parsers.ulog.wire import KNOWN_TYPES, SYNC_MAGIC

__all__ = ["CHAIN", "KNOWN_TABLE", "first_bad", "resync", "walk"]

IntArray = npt.NDArray[np.int64]
U8 = npt.NDArray[np.uint8]

#: Plausible messages in a row that count as a place where reading can go on.
CHAIN: Final = 4
#: Bytes screened per block while resynchronising.
_BLOCK: Final = 1 << 16
#: Known message types as a 256-entry truth table.
KNOWN_TABLE: Final = np.array([i in KNOWN_TYPES for i in range(256)], dtype=np.bool_)
_SYNC_HEADER: Final = b"\x08\x00S" + SYNC_MAGIC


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


def first_bad(u8: U8, starts: IntArray, limit: int) -> int:
    """Index of the first start whose header is not a message (unknown type, size 0, or
    running past ``limit``), or ``len(starts)``. Every start must be at most ``len(u8) - 3``."""
    if starts.size == 0:
        return 0
    sizes, types = sizes_types(u8, starts)
    bad = ~KNOWN_TABLE[types] | (sizes == 0) | (starts + 3 + sizes > limit)
    hit = np.flatnonzero(bad)
    return int(hit[0]) if hit.size else int(starts.size)


#: ``plausible(u8, starts) -> mask``: which candidate starts are plausible messages
#: (known type, non-zero size, inside the file, and whatever the caller knows: e.g. a data
#: message's id and size).
Plausible = Callable[[U8, IntArray], npt.NDArray[np.bool_]]


def _chain_ok(u8: U8, start: int, plausible: Plausible) -> bool:
    n = u8.size
    pos = start
    for _ in range(CHAIN):
        if pos == n:
            return True
        if pos + 3 > n:
            return False
        arr = np.array([pos], dtype=np.int64)
        if not plausible(u8, arr)[0]:
            return False
        pos += 3 + (int(u8[pos]) | (int(u8[pos + 1]) << 8))
    return True


def resync(buf: bytes, u8: U8, pos: int, plausible: Plausible) -> int:
    """The first offset after ``pos`` where readable messages start again, or ``len(buf)``."""
    n = len(buf)
    at = pos + 1
    while at + 3 <= n:
        end = min(n - 3, at + _BLOCK)
        cand = np.arange(at, end + 1, dtype=np.int64)
        mask = plausible(u8, cand)
        cand = cand[mask]
        if cand.size:  # the next header must be plausible too (or the end of the file)
            nxt = cand + 3 + (u8[cand].astype(np.int64) | (u8[cand + 1].astype(np.int64) << 8))
            inside = nxt + 3 <= n
            ok = nxt == n
            ok[inside] |= plausible(u8, nxt[inside])
            cand = cand[ok]
        sync = buf.find(_SYNC_HEADER, at, end + 3 + len(_SYNC_HEADER))
        for c in cand.tolist():
            if 0 <= sync < c:
                return sync
            if _chain_ok(u8, c, plausible):
                return int(c)
        if sync >= 0:
            return sync
        at = end + 1
    return n
