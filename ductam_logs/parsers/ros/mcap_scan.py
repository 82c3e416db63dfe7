"""Sequential MCAP reading that keeps what precedes damage.

:func:`scan_mcap` reads an MCAP file front to back with ``mcap``'s :class:`StreamReader` and
collects schemas, channels, messages and the summary statistics. When the file is truncated or
corrupted, the records before the damage are kept; if the damaged record is a chunk, the part
of it that is present is decompressed and its complete records are kept too. Then, when the
file's summary is intact (damage in the middle), the chunks after the damage are read through
the chunk index. What happened is returned as a :class:`McapDamage` (the parsers make issues).

:func:`mcap_profile` reads the header's profile cheaply (for ``sniff``).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from ductam_logs.model.trial import DataQualityIssue, IssueKind

__all__ = [
    "MCAP_MAGIC",
    "McapChannel",
    "McapDamage",
    "McapMessage",
    "McapScan",
    "McapSchema",
    "damage_issues",
    "mcap_profile",
    "scan_mcap",
]

MCAP_MAGIC = b"\x89MCAP0\r\n"

_OP_HEADER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x03, 0x04, 0x05, 0x06


@dataclass(frozen=True)
class McapSchema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class McapChannel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class McapMessage:
    channel_id: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass(frozen=True)
class McapDamage:
    """Where reading stopped and why.

    Attributes:
        truncated: the file ends inside a record (else: unreadable bytes, i.e. corruption).
        offset: byte offset of the first damaged record.
        size: file size in bytes.
        reason: the reader's error, one line.
        salvaged: messages recovered from the damaged chunk's readable part.
        resumed: messages read after the damage through the summary's chunk index.
    """

    truncated: bool
    offset: int
    size: int
    reason: str
    salvaged: int = 0
    resumed: int = 0


@dataclass
class McapScan:
    """Everything read from one MCAP file (mutable while scanning, then read only)."""

    profile: str = ""
    library: str = ""
    schemas: dict[int, McapSchema] = field(default_factory=dict)
    channels: dict[int, McapChannel] = field(default_factory=dict)
    messages: list[McapMessage] = field(default_factory=list)
    #: per-channel message counts of the Statistics record (None when absent).
    announced: dict[int, int] | None = None
    announced_total: int | None = None
    damage: McapDamage | None = None


def mcap_profile(path: Path) -> str | None:
    """The header profile of an MCAP file (``"ros2"``, ``""``, ...), None if not MCAP."""
    try:
        with path.open("rb") as fh:
            head = fh.read(4096)
    except OSError:
        return None
    if not head.startswith(MCAP_MAGIC) or len(head) < 8 + 9 + 4:
        return None
    if head[8] != _OP_HEADER:
        return ""
    (n,) = struct.unpack_from("<I", head, 17)
    return head[21:21 + n].decode("utf-8", "replace")


def scan_mcap(path: Path) -> McapScan:
    """Read ``path`` sequentially; damage ends the scan (see :class:`McapDamage`).

    Raises:
        OSError: the file cannot be opened.
        ValueError: the file does not start with the MCAP magic.
    """
    from mcap import records as r
    from mcap.stream_reader import StreamReader

    scan = McapScan()
    size = path.stat().st_size
    with path.open("rb") as fh:
        if fh.read(8) != MCAP_MAGIC:
            raise ValueError("not an MCAP file (bad magic)")
        fh.seek(0)
        reader = StreamReader(fh, record_size_limit=max(size, 1 << 20))
        good = 8
        try:
            for rec in reader.records:
                if isinstance(rec, r.Message):
                    scan.messages.append(McapMessage(rec.channel_id, rec.log_time,
                                                     rec.publish_time, bytes(rec.data)))
                elif isinstance(rec, r.Channel):
                    scan.channels[rec.id] = McapChannel(rec.id, rec.schema_id, rec.topic,
                                                        rec.message_encoding,
                                                        tuple(rec.metadata.items()))
                elif isinstance(rec, r.Schema):
                    scan.schemas[rec.id] = McapSchema(rec.id, rec.name, rec.encoding,
                                                      bytes(rec.data))
                elif isinstance(rec, r.Header):
                    scan.profile, scan.library = rec.profile, rec.library
                elif isinstance(rec, r.Statistics):
                    scan.announced = dict(rec.channel_message_counts)
                    scan.announced_total = rec.message_count
                good = fh.tell()
        except Exception as err:  # the mcap reader raises many kinds on damaged bytes
            _after_damage(scan, fh, path, good, size, err)
    return scan


def _after_damage(scan: McapScan, fh: BinaryIO, path: Path, start: int, size: int,
                  err: BaseException) -> None:
    from mcap.exceptions import EndOfFile

    truncated = isinstance(err, EndOfFile) or _runs_past_end(fh, start, size)
    fh.seek(start)
    tail = fh.read()
    salvaged = _salvage_chunk(scan, tail) if tail[:1] == bytes([_OP_CHUNK]) else 0
    resumed = 0 if truncated else _resume_from_index(scan, path, start)
    reason = f"{type(err).__name__}: {err}".strip().rstrip(":")
    scan.damage = McapDamage(truncated, start, size, reason[:200], salvaged, resumed)


def _runs_past_end(fh: BinaryIO, start: int, size: int) -> bool:
    fh.seek(start)
    head = fh.read(9)
    if len(head) < 9:
        return True
    (length,) = struct.unpack_from("<Q", head, 1)
    return start + 9 + length > size


def _salvage_chunk(scan: McapScan, tail: bytes) -> int:
    """Decompress the present part of a cut chunk; add its complete records. Messages added."""
    try:
        pos = 9 + 8 + 8 + 8 + 4
        (n,) = struct.unpack_from("<I", tail, pos)
        compression = tail[pos + 4: pos + 4 + n].decode()
        pos += 4 + n + 8
        data = _partial_decompress(compression, tail[pos:])
    except (struct.error, UnicodeDecodeError, ValueError):
        return 0
    before = len(scan.messages)
    _parse_records(scan, data)
    return len(scan.messages) - before


def _partial_decompress(compression: str, data: bytes) -> bytes:
    if compression == "":
        return data
    try:
        if compression == "zstd":
            import zstandard

            return bytes(zstandard.ZstdDecompressor().decompressobj().decompress(data))
        if compression == "lz4":
            import lz4.frame  # type: ignore[import-untyped]

            return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data))
    except Exception:  # partial frames may still fail at their end: nothing salvaged then
        return b""
    return b""


def _parse_records(scan: McapScan, data: bytes) -> None:
    """Complete Schema/Channel/Message records of an (uncompressed) chunk body."""
    pos, end = 0, len(data)
    while pos + 9 <= end:
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        body_start = pos + 9
        if body_start + length > end:
            return
        body = data[body_start: body_start + length]
        try:
            if op == _OP_MESSAGE:
                ch, _seq, log_t, pub_t = struct.unpack_from("<HIQQ", body, 0)
                scan.messages.append(McapMessage(ch, log_t, pub_t, bytes(body[22:])))
            elif op == _OP_CHANNEL:
                cid, sid = struct.unpack_from("<HH", body, 0)
                topic, p = _str(body, 4)
                enc, p = _str(body, p)
                scan.channels.setdefault(cid, McapChannel(cid, sid, topic, enc))
            elif op == _OP_SCHEMA:
                (sid,) = struct.unpack_from("<H", body, 0)
                name, p = _str(body, 2)
                enc, p = _str(body, p)
                (n,) = struct.unpack_from("<I", body, p)
                blob = bytes(body[p + 4:p + 4 + n])
                scan.schemas.setdefault(sid, McapSchema(sid, name, enc, blob))
        except (struct.error, UnicodeDecodeError):
            return
        pos = body_start + length


def _str(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    return buf[pos + 4: pos + 4 + n].decode("utf-8"), pos + 4 + n


def _resume_from_index(scan: McapScan, path: Path, damaged_at: int) -> int:
    """Read chunks after the damage through the summary's chunk index (intact file end)."""
    from mcap.reader import make_reader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    added = 0
    try:
        with path.open("rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            if summary is None:
                return 0
            for cid, ch in summary.channels.items():
                scan.channels.setdefault(cid, McapChannel(cid, ch.schema_id, ch.topic,
                                                          ch.message_encoding,
                                                          tuple(ch.metadata.items())))
            for sid, sc in summary.schemas.items():
                scan.schemas.setdefault(sid, McapSchema(sid, sc.name, sc.encoding,
                                                        bytes(sc.data)))
            if summary.statistics is not None:
                scan.announced = dict(summary.statistics.channel_message_counts)
                scan.announced_total = summary.statistics.message_count
            from mcap.data_stream import ReadDataStream

            for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                if index.chunk_start_offset <= damaged_at:
                    continue
                try:
                    fh.seek(index.chunk_start_offset + 1 + 8)
                    chunk = Chunk.read(ReadDataStream(fh))
                    recs = breakup_chunk(chunk)
                except Exception:  # this chunk is damaged too: skip it, count stays short
                    continue
                for rec in recs:
                    if isinstance(rec, Message):
                        scan.messages.append(McapMessage(rec.channel_id, rec.log_time,
                                                         rec.publish_time, bytes(rec.data)))
                        added += 1
    except Exception:  # no usable summary
        return added
    return added


def damage_issues(path: Path, scan: McapScan, source_id: str,
                  context: str = "") -> Iterator[DataQualityIssue]:
    """TRUNCATED / CORRUPTION issue of a damaged scan (nothing when the file was whole)."""
    d = scan.damage
    if d is None:
        return
    kept = len(scan.messages)
    lost = (scan.announced_total - kept) if scan.announced_total is not None else 0
    extra = []
    if d.salvaged:
        extra.append(f"{d.salvaged} recovered from the damaged chunk")
    if d.resumed:
        extra.append(f"{d.resumed} read after the damage through the chunk index")
    if lost > 0:
        extra.append(f"{lost} of {scan.announced_total} announced are lost")
    yield DataQualityIssue(
        IssueKind.TRUNCATED if d.truncated else IssueKind.CORRUPTION, source_id,
        (f"{path.name} is truncated: the record at byte {d.offset} runs past the end "
         f"({d.size} bytes; {d.reason}" if d.truncated
         else f"{path.name} is corrupted at byte {d.offset} of {d.size} ({d.reason}")
        + (f"; {context}" if context else "") + "); "
        f"kept {kept} readable messages" + (f" ({'; '.join(extra)})" if extra
                                                         else ""),
        count=max(lost, 0))
