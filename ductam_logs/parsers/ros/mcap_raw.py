"""The raw messages of chosen topics of an intact MCAP file, read chunk by chunk.

For the bulk CDR decoder (:mod:`ductam_logs.parsers.ros.cdr_bulk`) only the bytes and the log
time of each message are needed; this walks the file's records once (the whole file in memory,
each chunk decompressed once) and returns them per topic in log-time order (stable: messages of
equal log time keep their file order). Anything unexpected (a record running past the end, an
unknown compression, no DataEnd / footer) raises :class:`McapRawError`; the caller then reads
the file with rosbags as before. Damaged files are :mod:`.mcap_scan`'s business.
"""

from __future__ import annotations

import struct
from collections.abc import Collection, Mapping
from pathlib import Path

import numpy as np

__all__ = ["McapRawError", "TopicMessages", "read_topics"]

_MAGIC = b"\x89MCAP0\r\n"
_OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END, _OP_FOOTER = 0x04, 0x05, 0x06, 0x0F, 0x02


class McapRawError(ValueError):
    """The file is not an MCAP this fast path reads (the caller falls back)."""


#: Per topic: (log times ns, message bytes), in log-time order.
TopicMessages = Mapping[str, tuple[list[int], list[bytes]]]


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return bytes(zstandard.ZstdDecompressor().decompress(data, max_output_size=size))
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        return bytes(lz4.frame.decompress(data))
    raise McapRawError(f"compression {compression!r} not handled")


_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HxxxxQ")


def _records(data: bytes, channels: dict[int, str], wanted: Collection[str],
             out: dict[str, tuple[list[int], list[bytes]]], top: bool) -> None:
    """Walk the records of ``data`` (the file after its magic, or a chunk's records)."""
    pos, end = 0, len(data)
    unpack = struct.unpack_from
    record, message = _RECORD.unpack_from, _MESSAGE.unpack_from
    # per channel id: the (times, raws) lists of a wanted topic, None for another topic
    sinks: dict[int, tuple[list[int], list[bytes]] | None] = {
        cid: out.get(topic) for cid, topic in channels.items()}
    while pos < end:
        if pos + 9 > end:
            raise McapRawError(f"record header runs past the end at {pos}")
        op, length = record(data, pos)
        body = pos + 9
        nxt = body + length
        if nxt > end:
            raise McapRawError(f"record of {length} bytes runs past the end at {pos}")
        if op == _OP_MESSAGE:
            cid, log_t = message(data, body)
            try:
                entry = sinks[cid]
            except KeyError:
                raise McapRawError(f"message of unknown channel {cid}") from None
            if entry is not None:
                entry[0].append(log_t)
                entry[1].append(data[body + 22:nxt])
        elif op == _OP_CHANNEL:
            cid, _sid, n = unpack("<HHI", data, body)
            topic = data[body + 8:body + 8 + n].decode("utf-8")
            channels.setdefault(cid, topic)
            if topic in wanted:
                out.setdefault(topic, ([], []))
            sinks.setdefault(cid, out.get(channels[cid]))
        elif op == _OP_CHUNK and top:
            _s, _e, size, _crc, n = unpack("<QQQII", data, body)
            compression = data[body + 32:body + 32 + n].decode("utf-8")
            (blen,) = unpack("<Q", data, body + 32 + n)
            start = body + 40 + n
            chunk = _decompress(compression, data[start:start + blen], size)
            if len(chunk) != size:
                raise McapRawError(f"chunk at {pos}: {len(chunk)} bytes, announced {size}")
            _records(chunk, channels, wanted, out, top=False)
            sinks.update((cid, out.get(topic)) for cid, topic in channels.items()
                         if cid not in sinks)
        elif op in (_OP_DATA_END, _OP_FOOTER) and top:
            return
        pos = nxt
    if top:
        raise McapRawError("no DataEnd or Footer record")


def read_topics(path: Path, wanted: Collection[str]) -> TopicMessages:
    """Log times and bytes of every message on ``wanted`` topics, per topic in log order.

    Raises:
        McapRawError: not an intact MCAP this reader handles.
        OSError: the file cannot be read.
    """
    data = Path(path).read_bytes()
    if not data.startswith(_MAGIC):
        raise McapRawError("no MCAP magic")
    out: dict[str, tuple[list[int], list[bytes]]] = {}
    _records(data[8:], {}, frozenset(wanted), out, top=True)
    for topic, (times, raws) in out.items():
        t = np.asarray(times, dtype=np.uint64)
        if t.size > 1 and np.any(t[1:] < t[:-1]):
            order = np.argsort(t, kind="stable").tolist()
            out[topic] = ([times[i] for i in order], [raws[i] for i in order])
    return out
