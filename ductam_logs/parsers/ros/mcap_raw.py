"""The raw messages of chosen topics of an intact MCAP file, read chunk by chunk.

For the bulk CDR decoder (:mod:`ductam_logs.parsers.ros.cdr_bulk`) only the bytes and the log
time of each message are needed; this walks the file's records once (the whole file in memory,
each chunk decompressed once) and returns them per topic in log-time order (stable: messages of
equal log time keep their file order). A topic's messages are packed back to back in one
buffer with their offsets (:class:`PackedMessages`: 8 + 8 bytes a message besides its bytes,
where a ``bytes`` object each cost about 60 more), so messages of one length are one
(messages, length) byte array without a copy. Anything unexpected (a record running past the end, an
unknown compression, no DataEnd / footer) raises :class:`McapRawError`; the caller then reads
the file with rosbags as before. Damaged files are :mod:`.mcap_scan`'s business.
"""

from __future__ import annotations

import array
import struct
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import overload

import numpy as np
import numpy.typing as npt

__all__ = ["McapRawError", "PackedMessages", "TopicMessages", "read_topics"]

_MAGIC = b"\x89MCAP0\r\n"
_OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END, _OP_FOOTER = 0x04, 0x05, 0x06, 0x0F, 0x02


class McapRawError(ValueError):
    """The file is not an MCAP this fast path reads (the caller falls back)."""


class PackedMessages(Sequence[bytes]):
    """Messages stored back to back: ``self[i]`` is the bytes of message ``i``.

    Attributes:
        buffer: every message's bytes, in order.
        offsets: where each message starts in ``buffer`` (int64).
        lengths: each message's length in bytes (int64).
    """

    def __init__(self, buffer: bytes | bytearray, offsets: npt.NDArray[np.int64],
                 lengths: npt.NDArray[np.int64]) -> None:
        self.buffer = buffer
        self.offsets = offsets
        self.lengths = lengths

    def __len__(self) -> int:
        return int(self.offsets.size)

    @overload
    def __getitem__(self, i: int) -> bytes: ...

    @overload
    def __getitem__(self, i: slice) -> list[bytes]: ...

    def __getitem__(self, i: int | slice) -> bytes | list[bytes]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        start = int(self.offsets[i])
        return bytes(self.buffer[start:start + int(self.lengths[i])])

    def block(self, index: npt.NDArray[np.intp], size: int) -> npt.NDArray[np.uint8]:
        """Messages ``index`` (each ``size`` bytes long) as a (len(index), size) uint8 array:
        a view of the buffer when they are all of it, back to back, else a copy."""
        buf = np.frombuffer(self.buffer, dtype=np.uint8)
        n = index.size
        if n == len(self) and n * size == buf.size and (n == 0 or (
                int(self.offsets[0]) == 0 and bool(np.all(self.lengths == size)))):
            return buf.reshape(n, size)
        starts = self.offsets[index]
        return buf[starts[:, None] + np.arange(size, dtype=np.int64)[None, :]]

    def take(self, order: Sequence[int] | npt.NDArray[np.intp]) -> PackedMessages:
        """The messages in the order ``order`` (a new buffer)."""
        idx = np.asarray(order, dtype=np.intp)
        buf = bytearray()
        for i in idx.tolist():
            start = int(self.offsets[i])
            buf += memoryview(self.buffer)[start:start + int(self.lengths[i])]
        lengths = self.lengths[idx]
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        return PackedMessages(buf, offsets, lengths)


class _Packing:
    """A topic's messages as they are read: log times, offsets and lengths in C arrays."""

    def __init__(self) -> None:
        self.times = array.array("Q")
        self.buffer = bytearray()
        self.offsets = array.array("q")
        self.lengths = array.array("q")

    def add(self, log_t: int, data: memoryview) -> None:
        self.times.append(log_t)
        self.offsets.append(len(self.buffer))
        self.lengths.append(len(data))
        self.buffer += data

    def packed(self) -> tuple[npt.NDArray[np.uint64], PackedMessages]:
        return (np.frombuffer(self.times, dtype=np.uint64).copy(),
                PackedMessages(self.buffer, np.frombuffer(self.offsets, dtype=np.int64).copy(),
                               np.frombuffer(self.lengths, dtype=np.int64).copy()))


#: Per topic: (log times ns, message bytes), in log-time order.
TopicMessages = Mapping[str, tuple[npt.NDArray[np.uint64], PackedMessages]]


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
             out: dict[str, _Packing], top: bool) -> None:
    """Walk the records of ``data`` (the file after its magic, or a chunk's records)."""
    pos, end = 0, len(data)
    view = memoryview(data)
    unpack = struct.unpack_from
    record, message = _RECORD.unpack_from, _MESSAGE.unpack_from
    # per channel id: the packing of a wanted topic, None for another topic
    sinks: dict[int, _Packing | None] = {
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
                entry.add(log_t, view[body + 22:nxt])
        elif op == _OP_CHANNEL:
            cid, _sid, n = unpack("<HHI", data, body)
            topic = data[body + 8:body + 8 + n].decode("utf-8")
            channels.setdefault(cid, topic)
            if topic in wanted:
                out.setdefault(topic, _Packing())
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
    reading: dict[str, _Packing] = {}
    _records(data[8:], {}, frozenset(wanted), reading, top=True)
    del data
    out: dict[str, tuple[npt.NDArray[np.uint64], PackedMessages]] = {}
    for topic in list(reading):
        t, raws = reading.pop(topic).packed()
        if t.size > 1 and np.any(t[1:] < t[:-1]):
            order = np.argsort(t, kind="stable")
            t, raws = t[order], raws.take(order)
        out[topic] = (t, raws)
    return out
