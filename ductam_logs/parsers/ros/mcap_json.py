"""Non-ROS MCAP: files whose header profile is not ``ros2``, with JSON-encoded channels.

Read with the ``mcap`` package's record reader (:mod:`ductam_logs.parsers.ros.mcap_scan`), so a
truncated or corrupted file keeps what precedes the damage. Channels with
``message_encoding == "json"`` are decoded with :func:`json.loads`; their schema name says what
they are:

* Foxglove schemas (world ENU / body FLU, used as is):
  ``foxglove.PoseInFrame`` -> position + attitude of the topic's body;
  ``foxglove.PosesInFrame`` -> one body per pose (``<name>``, or ``<name>_<i>`` when several);
  ``foxglove.FrameTransform`` / ``foxglove.FrameTransforms`` -> one body per ``child_frame_id``
  (like ROS TF). Time: the message's ``timestamp`` (``sec`` / ``nsec``).
* ROS type names (``geometry_msgs/msg/PoseStamped``, ``mavros_msgs/msg/ESCStatus``, ...) as JSON
  (e.g. from a bridge), or as ``cdr`` with ``ros2msg`` schemas in a file whose profile is not
  ``ros2``: read with the same conversions as bags (:mod:`ductam_logs.parsers.ros.messages`).

Other encodings (protobuf, flatbuffer, cdr) and unknown schemas are counted and listed (OTHER).
Time and body naming follow :mod:`ductam_logs.parsers.ros.streams` (``timestamp`` plays the
header stamp's role; a zero or missing one falls back to the log time).
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import DataQualityIssue, IssueKind, SourceData, SourceInfo
from ductam_logs.parsers.base import ParseOptions, file_digest, source_id_for
from ductam_logs.parsers.ros.bodies import bodies_details
from ductam_logs.parsers.ros.mcap_scan import MCAP_MAGIC, damage_issues, mcap_profile, scan_mcap
from ductam_logs.parsers.ros.messages import (
    BuildResult,
    ConvertContext,
    MessageSpec,
    RowValues,
    base_type,
    build_pose,
    spec_for,
)
from ductam_logs.parsers.ros.streams import TopicCollector, context_for

__all__ = ["FOXGLOVE_SPECS", "JsonObject", "McapJsonParser"]


class JsonObject:
    """Attribute access to a decoded JSON object (``msg.pose.position.x``), lists kept lists."""

    __slots__ = ("_d",)

    def __init__(self, d: dict[str, Any]) -> None:
        self._d = d

    def __getattr__(self, name: str) -> Any:
        try:
            return wrap(self._d[name])
        except KeyError:
            raise AttributeError(f"JSON message has no field {name!r}") from None

    def __repr__(self) -> str:
        return f"JsonObject({self._d!r})"


def wrap(value: Any) -> Any:
    """Dicts to :class:`JsonObject`, lists element-wise, ``None`` (JSON null) to NaN."""
    if isinstance(value, dict):
        return JsonObject(value)
    if isinstance(value, list):
        return [wrap(v) for v in value]
    if value is None:
        return float("nan")
    return value


def _ts(msg: dict[str, Any]) -> int:
    """Foxglove ``timestamp`` (``sec``, ``nsec``) in ns; -1 when absent."""
    stamp = msg.get("timestamp")
    if not isinstance(stamp, dict):
        return -1
    return int(stamp.get("sec", 0)) * 1_000_000_000 + int(stamp.get("nsec", 0))


def _num(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _fx_pose(p: dict[str, Any]) -> tuple[float, ...]:
    pos, q = p["position"], p["orientation"]
    return (_num(pos["x"]), _num(pos["y"]), _num(pos["z"]),
            _num(q["w"]), _num(q["x"]), _num(q["y"]), _num(q["z"]))


def _rows_pose_in_frame(msg: dict[str, Any]) -> Iterator[tuple[str, int, tuple[Any, ...]]]:
    yield "", _ts(msg), _fx_pose(msg["pose"])


def _rows_poses_in_frame(msg: dict[str, Any]) -> Iterator[tuple[str, int, tuple[Any, ...]]]:
    poses = msg["poses"]
    for i, p in enumerate(poses):
        yield (str(i) if len(poses) > 1 else ""), _ts(msg), _fx_pose(p)


def _frame_transform(tf: dict[str, Any]) -> tuple[str, int, tuple[Any, ...]]:
    t, q = tf["translation"], tf["rotation"]
    return (str(tf["child_frame_id"]), _ts(tf),
            (_num(t["x"]), _num(t["y"]), _num(t["z"]),
             _num(q["w"]), _num(q["x"]), _num(q["y"]), _num(q["z"])))


def _rows_frame_transform(msg: dict[str, Any]) -> Iterator[tuple[str, int, tuple[Any, ...]]]:
    yield _frame_transform(msg)


def _rows_frame_transforms(msg: dict[str, Any]) -> Iterator[tuple[str, int, tuple[Any, ...]]]:
    for tf in msg["transforms"]:
        yield _frame_transform(tf)


def _build_pose(values: RowValues, ctx: ConvertContext, topic: str) -> BuildResult:
    return build_pose(values, ctx, topic)


#: Foxglove schema name -> spec (role "pose": body from the topic, "tf": from child_frame_id;
#: PosesInFrame with several poses: ``<topic body>_<i>``). Their rows take the decoded dict.
FOXGLOVE_SPECS: dict[str, MessageSpec] = {
    "foxglove.PoseInFrame": MessageSpec("foxglove.PoseInFrame", "pose", _rows_pose_in_frame,
                                        _build_pose),
    "foxglove.PosesInFrame": MessageSpec("foxglove.PosesInFrame", "pose", _rows_poses_in_frame,
                                         _build_pose),
    "foxglove.FrameTransform": MessageSpec("foxglove.FrameTransform", "tf",
                                           _rows_frame_transform, _build_pose),
    "foxglove.FrameTransforms": MessageSpec("foxglove.FrameTransforms", "tf",
                                            _rows_frame_transforms, _build_pose),
}


def json_spec(schema_name: str) -> MessageSpec | None:
    """The spec of a JSON channel's schema: Foxglove or a ROS type name."""
    return FOXGLOVE_SPECS.get(schema_name) or spec_for(schema_name)


class McapJsonParser:
    """Non-ROS MCAP (JSON channels, Foxglove schemas)."""

    name = "mcap"
    description = "non-ROS MCAP (JSON / Foxglove schemas)"
    suffixes: tuple[str, ...] = (".mcap",)

    def sniff(self, path: Path) -> bool:
        """MCAP magic and a header profile other than ``ros2`` (those go to the bag parser)."""
        try:
            if not path.is_file():
                return False
            with path.open("rb") as fh:
                if fh.read(8) != MCAP_MAGIC:
                    return False
        except OSError:
            return False
        return mcap_profile(path) != "ros2"

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        """Read the JSON channels into streams; everything else is counted and listed."""
        if not path.is_file():
            raise ParseError(path, "no such file")
        if path.stat().st_size == 0:
            raise ParseError(path, "file is empty")
        try:
            scan = scan_mcap(path)
        except (OSError, ValueError) as err:
            raise ParseError(path, f"cannot read MCAP: {err}") from err
        if scan.damage is not None and not scan.channels and not scan.messages:
            raise ParseError(path, f"no readable MCAP records ({scan.damage.reason})")
        source_id = source_id_for(path, options)
        collector = TopicCollector(source_id, options, context_for(options))
        topic_of = {cid: ch.topic for cid, ch in scan.channels.items()}
        schema_of = {cid: (scan.schemas[ch.schema_id].name if ch.schema_id in scan.schemas
                           else "") for cid, ch in scan.channels.items()}
        frames = [t for t in options.topics
                  if t not in set(topic_of.values()) and not t.startswith("/")]
        if frames:
            collector.restrict_tf_frames(frames)
        specs: dict[int, MessageSpec] = {}
        for cid, ch in scan.channels.items():
            spec = json_spec(schema_of[cid])
            if spec is None or ch.message_encoding not in ("json", "cdr"):
                continue
            if (not options.topics or ch.topic in options.topics
                    or (frames and spec.role == "tf")):
                specs[cid] = spec
        cdr: Any = _cdr_store(scan) if any(scan.channels[c].message_encoding == "cdr"
                                      for c in specs) else None
        counts: Counter[int] = Counter()
        for m in sorted(scan.messages, key=lambda m: m.log_time):
            counts[m.channel_id] += 1
            spec = specs.get(m.channel_id)
            if spec is None:
                continue
            topic, schema = topic_of[m.channel_id], schema_of[m.channel_id]
            try:
                if scan.channels[m.channel_id].message_encoding == "cdr":
                    msg = cdr.deserialize_cdr(m.data, base_type(schema))
                else:
                    obj = json.loads(m.data)
                    msg = obj if schema in FOXGLOVE_SPECS else wrap(obj)
            except Exception as err:  # bad JSON / CDR bytes

                collector.fail(topic, schema, spec, err)
                continue
            collector.add(topic, schema, spec, msg, m.log_time)
        collected = collector.finish()
        issues = [*damage_issues(path, scan, source_id), *collected.issues]
        issues.extend(_count_issues(scan, counts, specs, topic_of, schema_of, source_id))
        if not collected.streams:
            issues.append(DataQualityIssue(
                IssueKind.NO_DATA, source_id,
                f"nothing to normalize: no JSON channel of a known schema ({len(scan.channels)} "
                f"channels, {len(scan.messages)} messages)"))
        size, digest = file_digest(path)
        times = [m.log_time for m in scan.messages]
        details = {
            "storage": f"mcap (profile {scan.profile!r}, library {scan.library!r})",
            "topics": "; ".join(f"{topic_of[c]} {schema_of[c] or 'no schema'} "
                                f"[{scan.channels[c].message_encoding}] {counts[c]}"
                                for c in scan.channels),
            "messages_read": str(len(scan.messages)),
        }
        details.update(bodies_details(collected.bodies, collected.streams, collected.facts))
        if times:
            details["duration_s"] = f"{(max(times) - min(times)) / 1e9:.3f}"
            details["start_time_ns"] = str(min(times))
        info = SourceInfo(id=source_id, path=str(path), format=self.name, role=options.role,
                          size_bytes=size, sha256=digest, clock=collected.clock,
                          details=MappingProxyType(details))
        return SourceData(info, collected.streams, tuple(issues), segments=collected.segments)


def _cdr_store(scan: Any) -> Any:
    """A ROS 2 typestore with the file's ``ros2msg`` schemas (for cdr channels)."""
    from ductam_logs.parsers.ros.typesys import register_msg_texts, typestore

    store = typestore(2)
    register_msg_texts(store, ((sc.name, sc.data.decode("utf-8", "replace"))
                               for sc in scan.schemas.values() if sc.encoding == "ros2msg"))
    return store


def _count_issues(scan: Any, counts: Counter[int], specs: dict[int, MessageSpec],
                  topic_of: dict[int, str], schema_of: dict[int, str],
                  source_id: str) -> Iterator[DataQualityIssue]:
    unread = [(cid, n) for cid, n in counts.items() if cid not in specs]
    if unread:
        n = sum(c for _, c in unread)
        listing = "; ".join(
            f"{topic_of.get(cid, f'channel {cid}')} ({schema_of.get(cid) or 'no schema'}, "
            f"{scan.channels[cid].message_encoding if cid in scan.channels else '?'}) x{c}"
            for cid, c in unread)
        yield DataQualityIssue(
            IssueKind.OTHER, source_id,
            f"{n} messages on {len(unread)} topics of types nobody reads: {listing}", count=n)
    if scan.announced is not None and scan.damage is None:
        short = {cid: a - counts[cid] for cid, a in scan.announced.items() if counts[cid] < a}
        if short:
            lost = sum(short.values())
            yield DataQualityIssue(
                IssueKind.SAMPLES_LOST, source_id,
                f"{lost} messages announced by the summary statistics were not read ("
                + ", ".join(f"{topic_of.get(c, c)}: {n}" for c, n in short.items()) + ")",
                count=lost)
