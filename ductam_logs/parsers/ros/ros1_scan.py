"""Read a damaged ROS 1 bag record by record (rosbags needs the index at the file's end).

ROS 1 bag v2.0 (ROS wiki "Bags/Format/2.0"): after the magic line, records of
``uint32 header_len, header (uint32 len + "name=value" fields), uint32 data_len, data``; the
``op`` field says what a record is: 0x03 bag header, 0x05 chunk (``compression`` none / bz2 /
lz4, ``size`` uncompressed), 0x07 connection (``conn``, ``topic``; data = connection header with
``type``, ``md5sum``, ``message_definition``), 0x02 message data (``conn``, ``time`` = uint32
sec + uint32 nsec), 0x04 index, 0x06 chunk info. Chunks hold connection and message records.

:func:`read_ros1_scan` keeps every complete message before the damage (the readable part of a
cut chunk included) and reports TRUNCATED / CORRUPTION with counts.
"""

from __future__ import annotations

import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import DataQualityIssue, IssueKind
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.ros.bag_state import Conn, ReadState, wanted_topics
from ductam_logs.parsers.ros.messages import base_type, spec_for

if TYPE_CHECKING:
    from ductam_logs.parsers.ros.streams import TopicCollector

__all__ = ["Ros1Scan", "read_ros1_scan", "scan_ros1"]

_MAGIC = b"#ROSBAG V2.0\n"
_OP_MSG, _OP_BAG_HEADER, _OP_CHUNK, _OP_CONN = 0x02, 0x03, 0x05, 0x07


@dataclass(frozen=True)
class Ros1Connection:
    conn: int
    topic: str
    msgtype: str
    definition: str


@dataclass
class Ros1Scan:
    """What a sequential read found (mutable while scanning)."""

    connections: dict[int, Ros1Connection] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # conn, time ns, raw
    index_pos: int = 0
    damaged_at: int | None = None
    truncated: bool = False
    reason: str = ""


def _fields(header: bytes) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    pos = 0
    while pos + 4 <= len(header):
        (n,) = struct.unpack_from("<I", header, pos)
        item = header[pos + 4: pos + 4 + n]
        if len(item) < n:
            raise ValueError("header field runs past its record")
        name, sep, value = item.partition(b"=")
        if not sep:
            raise ValueError("header field without '='")
        out[name.decode("ascii", "replace")] = value
        pos += 4 + n
    return out


def _records(buf: bytes, pos: int) -> Any:
    """Yield ``(start, fields, data)`` of complete records; stop at the first incomplete one."""
    end = len(buf)
    while pos + 4 <= end:
        (hlen,) = struct.unpack_from("<I", buf, pos)
        if pos + 4 + hlen + 4 > end:
            return
        header = buf[pos + 4: pos + 4 + hlen]
        (dlen,) = struct.unpack_from("<I", buf, pos + 4 + hlen)
        dstart = pos + 8 + hlen
        if dstart + dlen > end:
            return
        yield pos, _fields(header), buf[dstart: dstart + dlen]
        pos = dstart + dlen


def _add_record(scan: Ros1Scan, fields: dict[str, bytes], data: bytes) -> None:
    op = fields.get("op", b"\x00")[:1]
    if op == bytes([_OP_MSG]):
        (conn,) = struct.unpack("<I", fields["conn"][:4])
        sec, nsec = struct.unpack("<II", fields["time"][:8])
        scan.messages.append((conn, sec * 1_000_000_000 + nsec, bytes(data)))
    elif op == bytes([_OP_CONN]):
        (conn,) = struct.unpack("<I", fields["conn"][:4])
        if conn not in scan.connections:
            info = _fields(data)
            scan.connections[conn] = Ros1Connection(
                conn, fields.get("topic", b"").decode("utf-8", "replace"),
                info.get("type", b"").decode("utf-8", "replace"),
                info.get("message_definition", b"").decode("utf-8", "replace"))


def _decompress_partial(compression: str, data: bytes, complete: bool) -> bytes:
    if compression == "none":
        return data
    if compression == "bz2":
        import bz2

        return bz2.BZ2Decompressor().decompress(data) if not complete else bz2.decompress(data)
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        if complete:
            return bytes(lz4.frame.decompress(data))
        return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data))
    raise ValueError(f"unknown chunk compression {compression!r}")


def scan_ros1(path: Path) -> Ros1Scan:
    """Read ``path`` front to back; damage stops the scan (``damaged_at``, ``reason``)."""
    buf = path.read_bytes()
    if not buf.startswith(_MAGIC):
        raise ValueError("not a ROS 1 bag v2.0 (bad magic)")
    scan = Ros1Scan()
    pos = len(_MAGIC)
    end = len(buf)
    while pos < end:
        try:
            (hlen,) = struct.unpack_from("<I", buf, pos)
            header = buf[pos + 4: pos + 4 + hlen]
            if len(header) < hlen or pos + 8 + hlen > end:
                raise EOFError("record header cut")
            fields = _fields(header)
            (dlen,) = struct.unpack_from("<I", buf, pos + 4 + hlen)
            dstart = pos + 8 + hlen
            data = buf[dstart: dstart + dlen]
            complete = len(data) == dlen
            op = fields.get("op", b"\x00")[:1]
            if op == bytes([_OP_CHUNK]):
                compression = fields.get("compression", b"none").decode()
                try:
                    inner = _decompress_partial(compression, data, complete)
                except Exception:  # cut compressed stream: try what decompresses
                    inner = _decompress_partial(compression, data, False) if complete else b""
                for _start, f, d in _records(inner, 0):
                    _add_record(scan, f, d)
            elif op == bytes([_OP_BAG_HEADER]):
                (scan.index_pos,) = struct.unpack("<Q", fields["index_pos"][:8])
            elif complete:
                _add_record(scan, fields, data)
            if not complete:
                raise EOFError("record data cut")
            pos = dstart + dlen
        except EOFError as err:
            scan.damaged_at, scan.truncated = pos, True
            scan.reason = f"file ends mid-record ({err})"
            break
        except (struct.error, ValueError, KeyError, UnicodeDecodeError, OSError) as err:
            scan.damaged_at, scan.reason = pos, f"unreadable record: {type(err).__name__}: {err}"
            break
    if scan.index_pos > end and scan.damaged_at is None:
        scan.damaged_at, scan.truncated = end, True
        scan.reason = f"index at byte {scan.index_pos} is past the end"
    return scan


def read_ros1_scan(path: Path, options: ParseOptions, collector: TopicCollector,
                   state: ReadState, source_id: str, reason: str) -> list[Conn]:
    """Collect the messages of a damaged ROS 1 bag (rosbags refused it with ``reason``)."""
    from rosbags.typesys import get_types_from_msg

    from ductam_logs.parsers.ros.typesys import typestore

    try:
        scan = scan_ros1(path)
    except (OSError, ValueError) as err:
        raise ParseError(path, f"cannot read ROS 1 bag: {err}") from err
    if not scan.connections and not scan.messages:
        raise ParseError(path, f"no readable ROS 1 records ({scan.reason or reason})")
    store = typestore(1)
    for c in scan.connections.values():
        if c.definition:
            try:
                store.register(get_types_from_msg(c.definition, base_type(c.msgtype)))
            except Exception:  # conflicting definitions: keep the store's
                continue
    state.storage = "ros1 bag (read record by record)"
    counts = Counter(conn for conn, _, _ in scan.messages)
    by_topic: dict[str, Conn] = {}
    for cid, c in scan.connections.items():
        have = by_topic.get(c.topic)
        n = counts[cid] + (have.announced if have else 0)
        by_topic[c.topic] = Conn(c.topic, base_type(c.msgtype), n)
    conns = list(by_topic.values())
    wanted = wanted_topics(conns, options, collector)
    for cid, t_ns, raw in sorted(scan.messages, key=lambda m: m[1]):
        mc = scan.connections.get(cid)
        if mc is None or mc.topic not in wanted:
            continue
        typename = base_type(mc.msgtype)
        spec = spec_for(typename)
        assert spec is not None
        state.read[mc.topic] += 1
        try:
            msg = store.deserialize_ros1(raw, typename)
        except Exception as err:  # bad bytes
            collector.fail(mc.topic, typename, spec, err)
            continue
        collector.add(mc.topic, typename, spec, msg, t_ns)
    if scan.messages:
        state.start_ns = min(m[1] for m in scan.messages)
        state.end_ns = max(m[1] for m in scan.messages)
    size = path.stat().st_size
    if scan.damaged_at is None:
        state.issues.append(DataQualityIssue(
            IssueKind.OTHER, source_id,
            f"rosbags could not open {path.name} ({reason}); read it record by record: "
            f"{len(scan.messages)} messages", count=0))
        return conns
    kind = IssueKind.TRUNCATED if scan.truncated else IssueKind.CORRUPTION
    state.issues.append(DataQualityIssue(
        kind, source_id,
        f"{path.name} is {'truncated' if scan.truncated else 'damaged'} at byte "
        f"{scan.damaged_at} of {size} ({scan.reason}; rosbags: {reason}); kept the "
        f"{len(scan.messages)} messages before the damage (the index is lost, so the number "
        "of messages after it is unknown)", count=0))
    return conns
