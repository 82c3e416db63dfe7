"""ROS bags: ROS 1 ``.bag``, ROS 2 bag directories (sqlite3 or mcap storage), bare ROS 2
``.mcap`` / ``.db3``, read with ``rosbags.highlevel.AnyReader``.

Message types and their streams, frames, time and body naming: see
:mod:`ductam_logs.parsers.ros.messages` and :mod:`ductam_logs.parsers.ros.streams`.
px4_msgs and mavros_msgs come from the packaged definitions
(:func:`ductam_logs.parsers.ros.typesys.typestore`) when the bag stores none.

Nothing is lost silently:

* types nobody reads are counted and listed (one OTHER issue);
* the counts a bag announces (metadata.yaml, the MCAP statistics, the ROS 1 index) are compared
  with the messages read; when a ROS 2 bag *directory* yields fewer (rosbags matches storage
  channels to metadata.yaml by QoS and skips the ones that differ), its storage files are read
  directly and the issue says how many were recovered;
* messages that fail to decode are counted (SAMPLES_LOST);
* a truncated or corrupted MCAP (bare or inside a bag directory) or ROS 1 bag keeps what precedes
  the damage (TRUNCATED / CORRUPTION, with counts). Empty or junk input is a ParseError.
"""

from __future__ import annotations

import json
import re
import struct
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol, cast

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.trial import DataQualityIssue, IssueKind, SourceData, SourceInfo
from ductam_logs.parsers.base import ParseOptions, file_digest, source_id_for
from ductam_logs.parsers.ros.bag_state import Conn, ReadState, wanted_topics
from ductam_logs.parsers.ros.bodies import bodies_details
from ductam_logs.parsers.ros.cdr_bulk import BulkRows
from ductam_logs.parsers.ros.mcap_scan import (
    MCAP_MAGIC,
    McapScan,
    damage_issues,
    mcap_profile,
    scan_mcap,
)
from ductam_logs.parsers.ros.messages import MessageSpec, spec_for
from ductam_logs.parsers.ros.streams import TopicCollector, context_for

__all__ = ["RosbagParser"]

ROS1_MAGIC = b"#ROSBAG V2.0"
SQLITE_MAGIC = b"SQLite format 3\x00"


def _head(path: Path, n: int = 16) -> bytes:
    try:
        with path.open("rb") as fh:
            return fh.read(n)
    except OSError:
        return b""


class RosbagParser:
    """ROS 1 bag, ROS 2 bag directory (sqlite3/mcap) or ROS 2 MCAP, via rosbags."""

    name = "rosbag"
    description = "ROS 1 bag, ROS 2 bag directory (sqlite3/mcap) or ROS 2 MCAP"
    suffixes: tuple[str, ...] = (".bag", ".mcap", ".db3", "/")

    def sniff(self, path: Path) -> bool:
        """ROS 1 magic, a directory with metadata.yaml, a .db3 SQLite file, or ros2 MCAP."""
        try:
            if path.is_dir():
                return (path / "metadata.yaml").is_file()
            head = _head(path)
        except OSError:
            return False
        if head.startswith(ROS1_MAGIC):
            return True
        if head.startswith(SQLITE_MAGIC):
            return path.suffix.lower() == ".db3"
        if head.startswith(MCAP_MAGIC):
            return mcap_profile(path) == "ros2"
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        """Read the bag into streams; see the module docs for what is read and reported."""
        if not path.exists():
            raise ParseError(path, "no such file or directory")
        if path.is_file() and path.stat().st_size == 0:
            raise ParseError(path, "file is empty")
        source_id = source_id_for(path, options)
        collector = TopicCollector(source_id, options, context_for(options))
        state = ReadState()
        conns = _read_any(path, options, collector, state, source_id)
        collected = collector.finish()
        issues = [*state.issues, *collected.issues]
        issues.extend(_unread_issues(conns, source_id, options))
        if not collected.streams:
            issues.append(DataQualityIssue(
                IssueKind.NO_DATA, source_id,
                "nothing to normalize: no message of a type this parser reads "
                f"({len(conns)} topics, {sum(c.announced for c in conns)} messages)"))
        size, digest = file_digest(path)
        info = SourceInfo(
            id=source_id, path=str(path), format=self.name, role=options.role,
            size_bytes=size, sha256=digest, clock=collected.clock,
            details=MappingProxyType({**_details(state, conns),
                                      "world_frames": world_frames(conns, options),
                                      **bodies_details(
                collected.bodies, collected.streams, collected.facts)}))
        return SourceData(info, collected.streams, tuple(issues), segments=collected.segments)


# ---------------------------------------------------------------------------- reading
def _read_any(path: Path, options: ParseOptions, collector: TopicCollector,
              state: ReadState, source_id: str) -> list[Conn]:
    """Read with AnyReader; fall back to the raw scanners on damaged files."""
    from rosbags.highlevel import AnyReaderError

    is_dir = path.is_dir()
    head = b"" if is_dir else _head(path)
    if not is_dir and not head.startswith((ROS1_MAGIC, SQLITE_MAGIC, MCAP_MAGIC)):
        raise ParseError(path, "not a ROS bag (no ROS 1, SQLite or MCAP magic)")
    state.ros_version = 1 if head.startswith(ROS1_MAGIC) else 2
    try:
        return _read_with_rosbags([path], options, collector, state, source_id, is_dir)
    except ParseError:
        raise
    except Exception as err:  # AnyReaderError, or rosbags failing mid-read on damaged bytes
        reason = (str(err) or type(err).__name__) if isinstance(err, AnyReaderError) \
            else f"{type(err).__name__}: {err}"
        collector.reset()
        state.read.clear()
        state.issues.clear()
        try:
            return _read_fallback(path, head, options, collector, state, source_id, reason)
        except ParseError as perr:
            raise ParseError(path, f"cannot read bag: {reason} ({perr.reason})") from err


def _read_fallback(path: Path, head: bytes, options: ParseOptions, collector: TopicCollector,
                   state: ReadState, source_id: str, reason: str) -> list[Conn]:
    """Our record readers, for files rosbags refused or stopped in."""
    if head.startswith(MCAP_MAGIC):
        return _read_mcap_scan([path], options, collector, state, source_id, reason)
    if head.startswith(ROS1_MAGIC):
        from ductam_logs.parsers.ros.ros1_scan import read_ros1_scan

        return read_ros1_scan(path, options, collector, state, source_id, reason)
    if head.startswith(SQLITE_MAGIC):
        return _read_sqlite_scan([path], options, collector, state, source_id, reason)
    if path.is_dir():
        total = _metadata_total(path)
        if files := sorted(path.glob("*.mcap")):
            return _read_mcap_scan(files, options, collector, state, source_id, reason,
                                   announced=total)
        if files := sorted(path.glob("*.db3")):
            return _read_sqlite_scan(files, options, collector, state, source_id, reason,
                                     announced=total)
    raise ParseError(path, "no storage file to read directly")


def _read_with_rosbags(paths: Sequence[Path], options: ParseOptions, collector: TopicCollector,
                       state: ReadState, source_id: str, is_dir: bool) -> list[Conn]:
    from rosbags.highlevel import AnyReader

    from ductam_logs.parsers.ros.typesys import LazyTypestore

    own = LazyTypestore(state.ros_version)     # built only if the bag's definitions lack a type
    with AnyReader(list(paths), default_typestore=cast(Any, own)) as reader:
        state.storage = _storage_name(reader, paths[0])
        if reader.message_count:
            state.start_ns, state.end_ns = reader.start_time, reader.end_time
        conns = _merge_conns(Conn(c.topic, c.msgtype, int(c.msgcount))
                             for c in reader.connections)
        wanted = wanted_topics(conns, options, collector)
        selected = [c for c in reader.connections if c.topic in wanted]
        if selected:
            bare_mcap = paths[0] if not is_dir and len(paths) == 1 and \
                paths[0].suffix.lower() == ".mcap" else None
            _decode_all(reader, own, selected, collector, state, bare_mcap)
    if is_dir:
        lost = {c.topic: c.announced - state.read[c.topic] for c in conns
                if c.topic in wanted and state.read[c.topic] < c.announced}
        if lost:
            _recover_directory(paths[0], options, collector, state, source_id, lost)
    else:
        _compare_counts(conns, wanted, state, source_id, "the file's index")
    return conns


class _Sink(Protocol):
    def add(self, topic: str, msgtype: str, spec: MessageSpec, msg: Any, log_ns: int) -> None:
        ...

    def fail(self, topic: str, msgtype: str, spec: MessageSpec, err: BaseException) -> None:
        ...

    def add_rows(self, topic: str, msgtype: str, spec: MessageSpec, rows: BulkRows,
                 log_ns: Any) -> None:
        ...


def _decode_all(reader: Any, own: Any, selected: Sequence[Any], collector: _Sink,
                state: ReadState, bare_mcap: Path | None = None) -> None:
    """Deserialize and collect every message of ``selected`` connections.

    ROS 2: the messages are gathered per topic first; each topic's messages of a fixed layout
    are decoded at once (:func:`~ductam_logs.parsers.ros.cdr_bulk.decode_topic`), the others
    one by one. ``bare_mcap``: the messages of this intact MCAP file are read with
    :func:`~ductam_logs.parsers.ros.mcap_raw.read_topics` (rosbags when that fails)."""
    ros1 = state.ros_version == 1
    own_deser = own.deserialize_ros1 if ros1 else own.deserialize_cdr
    use_own: dict[int, bool] = {}

    def one(conn: Any, log_ns: int, raw: Any) -> None:
        spec = spec_for(conn.msgtype)
        assert spec is not None
        key = id(conn)
        try:
            if use_own.get(key):
                msg = own_deser(raw, conn.msgtype)
            else:
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception:
                    if conn.msgtype not in own.fielddefs:
                        raise
                    msg = own_deser(raw, conn.msgtype)
                    use_own[key] = True
        except Exception as err:  # rosbags raises several kinds on bad bytes / unknown types
            collector.fail(conn.topic, conn.msgtype, spec, err)
            return
        collector.add(conn.topic, conn.msgtype, spec, msg, int(log_ns))

    if ros1:
        for conn, log_ns, raw in reader.messages(connections=selected):
            state.read[conn.topic] += 1
            one(conn, log_ns, raw)
        return
    by_topic = _raw_mcap(bare_mcap, selected) if bare_mcap is not None else None
    if by_topic is None:
        lists: dict[str, tuple[list[Any], list[int], list[Any]]] = {}
        for conn, log_ns, raw in reader.messages(connections=selected):
            entry = lists.setdefault(conn.topic, ([], [], []))
            entry[0].append(conn)
            entry[1].append(int(log_ns))
            entry[2].append(raw)
        by_topic = dict(lists)
        del lists
    for topic in list(by_topic):   # each topic's raw messages freed once decoded
        _decode_topic(by_topic.pop(topic), reader, own, collector, state, one)


#: One topic's messages in order: (connection, log time ns, raw bytes) of each, as columns.
_TopicMsgs = tuple[Sequence[Any], Any, Sequence[Any]]


def _raw_mcap(path: Path, selected: Sequence[Any]) -> dict[str, _TopicMsgs] | None:
    """The selected topics' messages read from the MCAP directly, topics in the order of
    their first message; None (read with rosbags) when a topic has several connections, the
    file is not read cleanly, or a count differs from the connection's."""
    from ductam_logs.parsers.ros.mcap_raw import McapRawError, read_topics

    conns: dict[str, Any] = {}
    for c in selected:
        if c.topic in conns:
            return None
        conns[c.topic] = c
    try:
        found = read_topics(path, set(conns))
    except (McapRawError, OSError, ValueError, struct.error):
        return None
    if any(len(found.get(t, ((), ()))[1]) != int(c.msgcount) for t, c in conns.items()):
        return None
    order = sorted((t for t in found if len(found[t][0])), key=lambda t: int(found[t][0][0]))
    return {t: ([conns[t]] * len(found[t][0]), found[t][0], found[t][1]) for t in order}


def _decode_topic(msgs: _TopicMsgs, reader: Any, own: Any, collector: _Sink,
                  state: ReadState, one: Any) -> None:
    """One topic's messages in order: fixed layouts in bulk, the rest through ``one``."""
    import numpy as np

    from ductam_logs.parsers.ros.cdr_bulk import decode_topic

    conns, times, raws = msgs
    conn = conns[0]
    n = len(raws)
    store = reader.typestore if conn.msgtype in reader.typestore.fielddefs else own
    bulk = None
    distinct = dict(zip(map(id, conns), conns, strict=True)).values()  # one per object
    if all(c.msgtype == conn.msgtype for c in distinct):
        bulk = decode_topic(raws, conn.msgtype, store.fielddefs)
    if bulk is None:
        for i in range(n):
            state.read[conn.topic] += 1
            one(conns[i], times[i], raws[i])
        return
    spec = spec_for(conn.msgtype)
    assert spec is not None
    logs = np.asarray(times, dtype=np.int64)
    done = np.zeros(n, dtype=bool)
    done[bulk.index] = True
    if done.all():
        state.read[conn.topic] += n
        collector.add_rows(conn.topic, conn.msgtype, spec, bulk, logs[bulk.index])
        return
    start = 0          # runs of bulk rows between the messages decoded one by one
    for i in [*np.flatnonzero(~done).tolist(), n]:
        run = bulk.take(start, i)
        if run is not None:
            state.read[conn.topic] += len(run.values)
            collector.add_rows(conn.topic, conn.msgtype, spec, run, logs[run.index])
        if i < n:
            state.read[conn.topic] += 1
            one(conns[i], times[i], raws[i])
        start = i + 1


def _merge_conns(conns: Iterable[Conn]) -> list[Conn]:
    """One entry per topic (several connections of a topic are summed)."""
    by_topic: dict[str, Conn] = {}
    for c in conns:
        have = by_topic.get(c.topic)
        by_topic[c.topic] = c if have is None else Conn(c.topic, have.msgtype,
                                                          have.announced + c.announced)
    return list(by_topic.values())


def _compare_counts(conns: Sequence[Conn], wanted: set[str], state: ReadState,
                    source_id: str, where: str) -> None:
    short = [(c.topic, c.announced, state.read[c.topic]) for c in conns
             if c.topic in wanted and state.read[c.topic] < c.announced]
    if short:
        lost = sum(a - r for _, a, r in short)
        detail = ", ".join(f"{t}: {r} of {a}" for t, a, r in short)
        state.issues.append(DataQualityIssue(
            IssueKind.SAMPLES_LOST, source_id,
            f"{lost} messages announced by {where} were not read ({detail})", count=lost))


def _recover_directory(path: Path, options: ParseOptions, collector: TopicCollector,
                       state: ReadState, source_id: str, lost: dict[str, int]) -> None:
    """Re-read the storage files of a bag directory for the topics that came up short.

    rosbags matches each storage channel to a metadata.yaml topic by name, type and QoS; a
    channel whose QoS differs is skipped. Reading the storage file itself has no such match.
    """
    from rosbags.highlevel import AnyReader

    from ductam_logs.parsers.ros.typesys import typestore

    files = sorted([*path.glob("*.mcap"), *path.glob("*.db3")])
    missing = sum(lost.values())
    first_pass = {t: state.read[t] for t in lost}
    announced = {t: first_pass[t] + n for t, n in lost.items()}
    detail = ", ".join(f"{t}: {first_pass[t]} of {announced[t]}" for t in sorted(lost))
    head = (f"rosbags yielded {missing} fewer messages than metadata.yaml announces ({detail}), "
            "as when the QoS profiles in metadata.yaml differ from the storage file's channels")
    if not files:
        state.issues.append(DataQualityIssue(
            IssueKind.SAMPLES_LOST, source_id, head + "; no storage file to read directly",
            count=missing))
        return
    own = typestore(2)
    sink = _Rebase(collector, state)
    for f in files:
        try:
            with AnyReader([f], default_typestore=own) as reader:
                selected = [c for c in reader.connections if c.topic in lost]
                if selected:
                    _decode_all(reader, own, selected, sink, state)
        except Exception as err:  # keep what was read; say what stays lost
            state.issues.append(DataQualityIssue(
                IssueKind.SAMPLES_LOST, source_id,
                f"{head}; reading {f.name} directly failed ({err})", count=missing))
            return
    got = sum(state.read[t] for t in lost)
    still = sum(announced.values()) - got
    msg = (f"{head}; read {', '.join(f.name for f in files)} directly: "
           f"{got} of {sum(announced.values())} messages of these topics")
    if still > 0:
        state.issues.append(DataQualityIssue(IssueKind.SAMPLES_LOST, source_id,
                                             msg + f", {still} still lost", count=still))
    else:
        state.issues.append(DataQualityIssue(IssueKind.OTHER, source_id,
                                             msg + ", none lost",
                                             count=got - sum(first_pass.values())))


class _Rebase:
    """Sink used while re-reading short topics: the first pass's rows of a topic are dropped
    (and its count reset) when the direct read delivers its first message of that topic."""

    def __init__(self, collector: TopicCollector, state: ReadState) -> None:
        self._c = collector
        self._state = state
        self._reset: set[str] = set()

    def _start(self, topic: str, n: int = 1) -> None:
        if topic not in self._reset:
            self._c.drop_topic(topic)
            self._state.read[topic] = n
            self._reset.add(topic)

    def add(self, topic: str, msgtype: str, spec: MessageSpec, msg: Any, log_ns: int) -> None:
        self._start(topic)
        self._c.add(topic, msgtype, spec, msg, log_ns)

    def fail(self, topic: str, msgtype: str, spec: MessageSpec, err: BaseException) -> None:
        self._start(topic)
        self._c.fail(topic, msgtype, spec, err)

    def add_rows(self, topic: str, msgtype: str, spec: MessageSpec, rows: BulkRows,
                 log_ns: Any) -> None:
        self._start(topic, len(rows.values))
        self._c.add_rows(topic, msgtype, spec, rows, log_ns)


def _storage_name(reader: Any, path: Path) -> str:
    if not reader.is2:
        return "ros1 bag"
    if path.is_dir():
        ids = re.findall(r"storage_identifier:\s*(\S+)", _read_text(path / "metadata.yaml"))
        return f"ros2 bag directory ({ids[0] if ids else 'unknown'} storage)"
    return "ros2 mcap" if path.suffix.lower() == ".mcap" else "ros2 sqlite3"


def _read_text(path: Path) -> str:
    try:
        return path.read_text("utf-8", "replace")
    except OSError:
        return ""


def _metadata_total(path: Path) -> int | None:
    """Total message_count of a bag directory's metadata.yaml (top level), or None."""
    found = re.search(r"^  message_count:\s*(\d+)", _read_text(path / "metadata.yaml"), re.M)
    return int(found.group(1)) if found else None


# ---------------------------------------------------------------------------- damaged MCAP
def _read_mcap_scan(files: Sequence[Path], options: ParseOptions, collector: TopicCollector,
                    state: ReadState, source_id: str, reason: str,
                    announced: int | None = None) -> list[Conn]:
    """Read ROS 2 MCAP files record by record (rosbags refused them: damaged)."""
    from ductam_logs.parsers.ros.typesys import typestore

    conns: list[Conn] = []
    total_read = 0
    for f in files:
        try:
            scan = scan_mcap(f)
        except (OSError, ValueError) as err:
            raise ParseError(f, f"cannot read MCAP: {err}") from err
        store = typestore(2)
        _register_schemas(store, scan)
        state.storage = state.storage or "ros2 mcap (read record by record)"
        counts = Counter(m.channel_id for m in scan.messages)
        file_conns = _merge_conns(
            Conn(ch.topic, scan.schemas[ch.schema_id].name if ch.schema_id in scan.schemas
                  else "", (scan.announced or {}).get(cid, counts[cid]))
            for cid, ch in scan.channels.items())
        conns.extend(file_conns)
        wanted = wanted_topics(file_conns, options, collector)
        for m in sorted(scan.messages, key=lambda m: m.log_time):
            ch = scan.channels.get(m.channel_id)
            if ch is None or ch.topic not in wanted:
                continue
            typename = scan.schemas[ch.schema_id].name
            spec = spec_for(typename)
            assert spec is not None
            state.read[ch.topic] += 1
            try:
                msg = store.deserialize_cdr(m.data, typename)
            except Exception as err:  # bad bytes in a message
                collector.fail(ch.topic, typename, spec, err)
                continue
            collector.add(ch.topic, typename, spec, msg, m.log_time)
        total_read += len(scan.messages)
        if scan.messages:
            times = [m.log_time for m in scan.messages]
            state.start_ns = min(times) if state.start_ns is None else min(state.start_ns,
                                                                           min(times))
            state.end_ns = max(times) if state.end_ns is None else max(state.end_ns, max(times))
        state.issues.extend(damage_issues(f, scan, source_id, f"rosbags: {reason}"))
        if scan.damage is None:
            state.issues.append(DataQualityIssue(
                IssueKind.OTHER, source_id,
                f"rosbags could not open {f.name} ({reason}); read it record by record: "
                f"{len(scan.messages)} messages"))
        if not scan.messages and not scan.channels and scan.damage is not None:
            raise ParseError(f, f"no readable MCAP records ({scan.damage.reason})")
    if announced is not None and total_read < announced:
        state.issues.append(DataQualityIssue(
            IssueKind.SAMPLES_LOST, source_id,
            f"metadata.yaml announces {announced} messages, {total_read} could be read",
            count=announced - total_read))
    return _merge_conns(conns)


def _read_sqlite_scan(files: Sequence[Path], options: ParseOptions,
                      collector: TopicCollector, state: ReadState, source_id: str, reason: str,
                      announced: int | None = None) -> list[Conn]:
    """Read ROS 2 ``.db3`` files block by block (rosbags refused or stopped: damaged)."""
    import sqlite3

    from rosbags.typesys import get_types_from_msg

    from ductam_logs.parsers.ros.sqlite_scan import scan_sqlite
    from ductam_logs.parsers.ros.typesys import typestore

    conns: list[Conn] = []
    total = 0
    for f in files:
        try:
            scan = scan_sqlite(f)
        except sqlite3.DatabaseError as err:
            raise ParseError(f, f"unreadable SQLite storage: {err}") from err
        store = typestore(2)
        for typ, text in scan.definitions.items():
            try:
                store.register(get_types_from_msg(text, typ))
            except Exception:  # conflicts with the store's definitions: keep the store's
                continue
        state.storage = "ros2 sqlite3 (read block by block)"
        counts = Counter(t for t, _, _ in scan.messages)
        file_conns = _merge_conns(Conn(name, typ, counts[tid])
                                  for tid, (name, typ) in scan.topics.items())
        conns.extend(file_conns)
        wanted = wanted_topics(file_conns, options, collector)
        for tid, t_ns, raw in sorted(scan.messages, key=lambda m: m[1]):
            name, typ = scan.topics.get(tid, ("", ""))
            spec = spec_for(typ)
            if name not in wanted or spec is None:
                continue
            state.read[name] += 1
            try:
                msg = store.deserialize_cdr(raw, typ)
            except Exception as err:  # bad bytes in a message
                collector.fail(name, typ, spec, err)
                continue
            collector.add(name, typ, spec, msg, t_ns)
        total += len(scan.messages)
        if scan.messages:
            times = [m[1] for m in scan.messages]
            state.start_ns = min(times) if state.start_ns is None else min(state.start_ns,
                                                                           min(times))
            state.end_ns = max(times) if state.end_ns is None else max(state.end_ns, max(times))
        if scan.failed_blocks:
            state.issues.append(DataQualityIssue(
                IssueKind.CORRUPTION, source_id,
                f"{f.name} is damaged ({scan.first_error}; rosbags: {reason}): "
                f"{scan.failed_blocks} blocks of up to 256 messages unreadable; kept "
                f"{len(scan.messages)} readable messages", count=0))
        else:
            state.issues.append(DataQualityIssue(
                IssueKind.OTHER, source_id,
                f"rosbags could not open {f.name} ({reason}); read it directly: "
                f"{len(scan.messages)} messages"))
    if announced is not None and total < announced:
        state.issues.append(DataQualityIssue(
            IssueKind.SAMPLES_LOST, source_id,
            f"metadata.yaml announces {announced} messages, {total} could be read",
            count=announced - total))
    return _merge_conns(conns)


def _register_schemas(store: Any, scan: McapScan) -> None:
    from ductam_logs.parsers.ros.typesys import register_msg_texts

    register_msg_texts(store, ((sc.name, sc.data.decode("utf-8", "replace"))
                               for sc in scan.schemas.values() if sc.encoding == "ros2msg"))


# ---------------------------------------------------------------------------- reporting
def _unread_issues(conns: Sequence[Conn], source_id: str,
                   options: ParseOptions) -> Iterator[DataQualityIssue]:
    unread = [c for c in conns if spec_for(c.msgtype) is None]
    if unread:
        n = sum(c.announced for c in unread)
        listing = "; ".join(f"{c.topic} ({c.msgtype or 'no schema'}) x{c.announced}"
                            for c in unread)
        yield DataQualityIssue(
            IssueKind.OTHER, source_id,
            f"{n} messages on {len(unread)} topics of types nobody reads: {listing}", count=n)
    if options.topics:
        topics = {c.topic for c in conns}
        absent = [t for t in options.topics if t not in topics and t.startswith("/")]
        if absent:
            yield DataQualityIssue(IssueKind.MISSING, source_id,
                                   f"topics asked for but not in the bag: {', '.join(absent)}")


def world_frames(conns: Sequence[Conn], options: ParseOptions) -> str:
    """JSON ``{topic: convention}``: the axis conversion each topic's data went through into the
    trial's z-up world: px4_msgs are NED by definition and converted by the source's ``frame``
    (default ``ned_flip``); every other type is ROS ENU (REP 103; mavros converts PX4's NED by
    the ``ned_to_enu`` swap), used as is (``enu``)."""
    px4 = (options.frame or FrameConvention.NED_FLIP).value
    return json.dumps({c.topic: px4 if c.msgtype.startswith("px4_msgs/") else
                       FrameConvention.ENU.value for c in conns}, sort_keys=True)


def _details(state: ReadState, conns: Sequence[Conn]) -> dict[str, str]:
    details = {
        "storage": state.storage,
        "ros_version": str(state.ros_version),
        "topics": "; ".join(f"{c.topic} {c.msgtype} {c.announced}" for c in conns),
        "messages_announced": str(sum(c.announced for c in conns)),
        "messages_read": str(sum(state.read.values())),
    }
    if state.start_ns is not None and state.end_ns is not None:
        details["duration_s"] = f"{(state.end_ns - state.start_ns) / 1e9:.3f}"
        details["start_time_ns"] = str(state.start_ns)
    return details
