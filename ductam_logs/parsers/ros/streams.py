"""Collect decoded ROS-like messages per topic and turn them into trial streams.

Used by the bag parser and the JSON MCAP parser. A :class:`TopicCollector` receives decoded
messages one at a time (``add``), keeps their rows in plain lists, and :meth:`finish` builds
every stream once (vectorized), names its body, puts it on the trial clock and reports problems.

Time (``ParseOptions.use_header_stamp``, default True): a row's time is its ``header.stamp``;
when the option is off, when the message has no header, or when the stamp is zero, the log time
(the time the recorder received it) is used, and a CLOCK issue says for how many messages.
Nanoseconds become seconds; each stream's clock is ``ros_header_stamp_ns`` or
``ros_log_time_ns`` (the one most of its rows use), and the default offset is minus the first
time of the source, so the source starts at t = 0 (``ParseOptions.clock_offset_s`` overrides).
Rows whose time goes backwards are sorted (stable) and reported (NON_MONOTONIC).

Body names (``ParseOptions.bodies`` maps source names to trial bodies and always wins):

1. onboard data (mavros_msgs, px4_msgs, Imu, TwistStamped) belongs to the vehicle
   (``bodies[topic]`` may rename it);
2. a pose topic (PoseStamped, PoseWithCovarianceStamped, Odometry) or a force topic
   (WrenchStamped) is looked up in ``bodies`` by topic, (Odometry: then by child frame,) then by
   its derived name, the last topic segment that is not generic
   (:func:`~ductam_logs.parsers.ros.messages.topic_body_name`:
   ``/vrpn_client_node/<Subject>/pose`` -> ``<Subject>``, ``/rig/wrench`` -> ``rig``);
3. a TF child frame (``/tf``, ``/tf_static``, TransformStamped) is looked up by frame name;
   every child frame becomes a body, unless ``bodies`` names some child frames (then only
   those are kept);
4. unmapped pose bodies named ``DuctAM`` (any case; the project's vehicle) become the vehicle;
   otherwise, for a bare file (no ``bodies``, no ``topics`` given) with exactly one pose body
   (pose topics and TF child frames together), that body is the vehicle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ductam_logs.model.frames import FrameConvention, conversion_for
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import FlightSegments
from ductam_logs.model.trial import VEHICLE, Clock, DataQualityIssue, IssueKind, Stream
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.ros.bodies import (
    BodyChoice,
    BodyClass,
    fc_namespace,
    is_mocap_topic,
    is_pose_setpoint,
    other_body_name,
    stream_rank,
    tf_body_name,
)
from ductam_logs.parsers.ros.cdr_bulk import BulkRows
from ductam_logs.parsers.ros.messages import (
    ConvertContext,
    MessageSpec,
    base_type,
    build_pose_reference,
    topic_body_name,
)
from ductam_logs.parsers.ros.ros_segments import SEGMENT_TYPES, StatusRows, segments_from_status

__all__ = ["HEADER_CLOCK", "LOG_CLOCK", "CollectedStreams", "TopicCollector", "context_for"]

HEADER_CLOCK = "ros_header_stamp_ns"
LOG_CLOCK = "ros_log_time_ns"
#: Mocap subject names that are this project's vehicle when ``bodies`` does not say otherwise.
VEHICLE_SUBJECTS = frozenset({"ductam"})
#: A header stamp further than this from its log time (after the source's median shift) is
#: stale (a latched message re-sent at subscription): the log time is used instead, s.
STALE_S = 10.0


def context_for(options: ParseOptions) -> ConvertContext:
    """Conversion context: px4_msgs convention = ``options.frame`` or NED_FLIP."""
    return ConvertContext(px4=conversion_for(options.frame or FrameConvention.NED_FLIP),
                          vehicle=options.vehicle)


#: A group's rows: per-message tuples, or a bulk-decoded (rows, values) float64 block.
_Values = list[tuple[Any, ...]] | npt.NDArray[np.float64]


@dataclass
class _Part:
    header_ns: list[int] | npt.NDArray[np.int64]
    log_ns: list[int] | npt.NDArray[np.int64]
    values: _Values
    single: bool = False        # a run of per-message rows (lists that grow)


@dataclass
class _Group:
    """The rows of one topic group in message order: runs of per-message rows (lists) and
    bulk-decoded blocks (arrays, :mod:`.cdr_bulk`), joined once by :meth:`values`."""

    parts: list[_Part] = field(default_factory=list)

    def add(self, header_ns: int, log_ns: int, values: tuple[Any, ...]) -> None:
        last = self.parts[-1] if self.parts else None
        if last is None or not last.single:
            last = _Part([], [], [], single=True)
            self.parts.append(last)
        assert isinstance(last.header_ns, list) and isinstance(last.log_ns, list)
        assert isinstance(last.values, list)
        last.header_ns.append(header_ns)
        last.log_ns.append(log_ns)
        last.values.append(values)

    def add_block(self, header_ns: npt.NDArray[np.int64], log_ns: npt.NDArray[np.int64],
                  values: _Values) -> None:
        self.parts.append(_Part(header_ns, log_ns, values))

    def __len__(self) -> int:
        return sum(len(p.values) for p in self.parts)

    def header_ns(self) -> npt.NDArray[np.int64]:
        return np.concatenate([np.asarray(p.header_ns, dtype=np.int64) for p in self.parts]
                              or [np.zeros(0, np.int64)])

    def log_ns(self) -> npt.NDArray[np.int64]:
        return np.concatenate([np.asarray(p.log_ns, dtype=np.int64) for p in self.parts]
                              or [np.zeros(0, np.int64)])

    def values(self) -> _Values:
        """All rows: one float64 array when every part is a block of one width, else a list
        of tuples (blocks as their float rows)."""
        blocks = [p.values for p in self.parts]
        if blocks and all(isinstance(b, np.ndarray) for b in blocks) \
                and len({b.shape[1] for b in blocks if isinstance(b, np.ndarray)}) == 1:
            return blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
        return [v for b in blocks
                for v in ([tuple(r) for r in b.tolist()] if isinstance(b, np.ndarray) else b)]

    def rows(self) -> list[tuple[Any, ...]]:
        """All rows as tuples (blocks as their float rows)."""
        values = self.values()
        return [tuple(r) for r in values.tolist()] if isinstance(values, np.ndarray) else values

    def clear(self) -> None:
        """Forget the rows (built already)."""
        self.parts.clear()


@dataclass
class _Topic:
    topic: str
    msgtype: str
    spec: MessageSpec
    groups: dict[str, _Group] = field(default_factory=dict)
    messages: int = 0
    failures: int = 0
    first_error: str = ""


@dataclass(frozen=True, eq=False)
class CollectedStreams:
    """Streams of one source on the trial clock, their issues, and per-topic counts."""

    streams: tuple[Stream, ...]
    issues: tuple[DataQualityIssue, ...]
    clock: Clock
    messages_read: Mapping[str, int]
    bodies: tuple[BodyChoice, ...] = ()
    segments: FlightSegments = field(default_factory=FlightSegments)
    facts: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class _Pending:
    kind: StreamKind
    role: str
    name: str          # source-side name (derived body, child frame)
    frame: str         # TF / odometry child frame ("" otherwise)
    topic: str
    header: npt.NDArray[np.int64]  # header stamps, ns; -1 = no header, 0 = zero stamp
    log: npt.NDArray[np.int64]     # log (receive) times, ns
    data: Any                      # pd.DataFrame of the kind, t placeholder


class TopicCollector:
    """Accumulates rows per topic and group; one instance per parse (not shared).

    Args:
        source_id: the source's id (issues name it).
        options: the parse options (time choice, bodies, clock offset).
        ctx: conversion context (px4 frame, vehicle channels).
    """

    def __init__(self, source_id: str, options: ParseOptions, ctx: ConvertContext) -> None:
        self._source = source_id
        self._options = options
        self._ctx = ctx
        self._topics: dict[str, _Topic] = {}
        self._tf_frames: frozenset[str] | None = None

    def restrict_tf_frames(self, frames: Sequence[str]) -> None:
        """Keep only these TF child frames (when the options name some)."""
        self._tf_frames = frozenset(frames)

    def add(self, topic: str, msgtype: str, spec: MessageSpec, msg: Any, log_ns: int) -> None:
        """Add one decoded message (its conversion errors are counted, never raised)."""
        entry = self._topics.get(topic)
        if entry is None:
            entry = self._topics[topic] = _Topic(topic, msgtype, spec)
        entry.messages += 1
        try:
            rows = list(spec.rows(msg))
        except (AttributeError, TypeError, ValueError, IndexError, KeyError) as err:
            self._failed(entry, err)
            return
        for group, header_ns, values in rows:
            if self._tf_frames is not None and spec.role == "tf" and group not in self._tf_frames:
                continue
            g = entry.groups.get(group)
            if g is None:
                g = entry.groups[group] = _Group()
            g.add(header_ns, log_ns, values)

    def add_rows(self, topic: str, msgtype: str, spec: MessageSpec, rows: BulkRows,
                 log_ns: npt.NDArray[np.int64]) -> None:
        """Add the rows of many messages decoded at once (:mod:`.cdr_bulk`), in their order;
        ``log_ns``: the log time of each."""
        entry = self._topics.get(topic)
        if entry is None:
            entry = self._topics[topic] = _Topic(topic, msgtype, spec)
        entry.messages += len(rows.values)
        keep_tf = self._tf_frames is not None and spec.role == "tf"
        header = np.asarray(rows.header_ns, dtype=np.int64)
        logs = np.asarray(log_ns, dtype=np.int64)
        names = set(rows.groups)
        if not keep_tf and len(names) == 1:
            entry.groups.setdefault(rows.groups[0], _Group()).add_block(header, logs, rows.values)
            return
        labels = np.asarray(rows.groups, dtype=object)
        for group in dict.fromkeys(rows.groups):     # groups in the order of their first row
            if keep_tf and group not in (self._tf_frames or ()):
                continue
            idx = np.flatnonzero(labels == group)
            values: _Values = (rows.values[idx] if isinstance(rows.values, np.ndarray)
                               else [rows.values[i] for i in idx.tolist()])
            entry.groups.setdefault(group, _Group()).add_block(header[idx], logs[idx], values)

    def reset(self) -> None:
        """Forget everything collected (the source is about to be read another way)."""
        self._topics.clear()

    def drop_topic(self, topic: str) -> None:
        """Forget everything collected for ``topic`` (it is about to be read again)."""
        self._topics.pop(topic, None)

    def fail(self, topic: str, msgtype: str, spec: MessageSpec, err: BaseException) -> None:
        """Count a message of ``topic`` that could not be decoded."""
        entry = self._topics.get(topic)
        if entry is None:
            entry = self._topics[topic] = _Topic(topic, msgtype, spec)
        entry.messages += 1
        self._failed(entry, err)

    @staticmethod
    def _failed(entry: _Topic, err: BaseException) -> None:
        entry.failures += 1
        if not entry.first_error:
            entry.first_error = f"{type(err).__name__}: {err}"[:200]

    # ------------------------------------------------------------------ finish
    def finish(self) -> CollectedStreams:
        """Build all streams, name bodies, apply the clock; issues for everything left out."""
        issues: list[DataQualityIssue] = []
        pending: list[_Pending] = []
        named_frames = self._named_tf_frames()
        for entry in self._topics.values():
            if entry.failures:
                issues.append(DataQualityIssue(
                    IssueKind.SAMPLES_LOST, self._source,
                    f"{entry.failures} of {entry.messages} messages of {entry.topic} "
                    f"({entry.msgtype}) could not be decoded; first error: {entry.first_error}",
                    stream=entry.topic, count=entry.failures))
            for group, g in entry.groups.items():
                if named_frames and entry.spec.role == "tf" and group not in named_frames:
                    continue
                pending.extend(self._build(entry, group, g, issues))
                if group or base_type(entry.spec.typename) not in SEGMENT_TYPES:
                    g.clear()    # built: its rows are not needed again (peak memory)
        choices = self._body_names(pending)
        pending.sort(key=lambda p: stream_rank(p.role, p.topic))  # stable
        use_header, shift = self._log_to_header_shift(pending)
        notes, fallback = (_clock_notes(pending) if self._options.use_header_stamp
                           else ([], 0))
        if notes:
            how = ("shifted onto the header clock by the median (stamp - log time) of the "
                   f"source, {shift / 1e9:+.6f} s" if use_header
                   else "no message of the source has a header stamp")
            issues.append(DataQualityIssue(
                IssueKind.CLOCK, self._source,
                f"log time used where header.stamp is missing or zero ({how}): "
                + "; ".join(notes), count=fallback))
        times = [np.where(p.header > 0, p.header, p.log + shift) if use_header else p.log
                 for p in pending]
        if use_header:
            issues.extend(self._stale_stamps(pending, times, shift))
        src_clock = HEADER_CLOCK if use_header else LOG_CLOCK
        first = min((int(ns.min()) for ns in times if ns.size), default=0)
        offset = self._options.clock_offset_s
        base_s = (first / 1e9 + offset) if offset is not None else 0.0
        clock = Clock(src_clock, offset if offset is not None else -first / 1e9)
        streams: list[Stream] = []
        for p, ns in zip(pending, times, strict=True):
            t = (ns - first).astype(np.float64) / 1e9 + base_s
            data = p.data
            if t.size > 1 and np.any(np.diff(t) < 0):
                back = int(np.count_nonzero(np.diff(t) < 0))
                order = np.argsort(t, kind="stable")
                t = t[order]
                data = data.iloc[order].reset_index(drop=True)
                issues.append(DataQualityIssue(
                    IssueKind.NON_MONOTONIC, self._source,
                    f"{p.topic}: time goes backwards {back} times; rows sorted by time",
                    stream=p.kind.value, count=back))
            data = data.copy(deep=False)      # copy-on-write: only t is new
            data["t"] = t
            streams.append(Stream(p.kind, choices[(p.role, p.name, p.topic)].body, data,
                                  self._source, topic=p.topic, clock=clock))
        status = [StatusRows(e.topic, e.msgtype, self._row_times(e.groups[""], use_header, shift,
                                                                 first, base_s),
                             e.groups[""].rows())
                  for e in self._topics.values()
                  if "" in e.groups and base_type(e.spec.typename) in SEGMENT_TYPES]
        seg = segments_from_status(status, self._source)
        read = {e.topic: e.messages for e in self._topics.values()}
        return CollectedStreams(tuple(streams), tuple(issues), clock, read,
                                tuple(dict.fromkeys(choices.values())), seg.segments, seg.facts)

    @staticmethod
    def _row_times(g: _Group, use_header: bool, shift: int, first: int,
                   base_s: float) -> npt.NDArray[np.float64]:
        """Trial times (s) of every row of a group, by the rules of :meth:`finish`."""
        header, log = g.header_ns(), g.log_ns()
        if use_header:
            ns = np.where(header > 0, header, log + shift)
            stale = (header > 0) & (np.abs(header - (log + shift)) > STALE_S * 1e9)
            ns = np.where(stale, log + shift, ns)
        else:
            ns = log
        return np.asarray((ns - first).astype(np.float64) / 1e9 + base_s)

    def _stale_stamps(self, pending: Sequence[_Pending], times: list[npt.NDArray[np.int64]],
                      shift: int) -> list[DataQualityIssue]:
        """Rows stamped more than :data:`STALE_S` from their log time (after the source's
        median shift): latched messages re-sent to the recorder (``/tf_static``, a mavros
        ``state`` from before the recording) or bad stamps. They take their (shifted) log time,
        in place in ``times``; one CLOCK issue says for which topics and by how much."""
        said: dict[str, tuple[int, float]] = {}
        for i, p in enumerate(pending):
            stale = (p.header > 0) & (np.abs(p.header - (p.log + shift)) > STALE_S * 1e9)
            if not stale.any():
                continue
            times[i] = np.where(stale, p.log + shift, times[i])
            worst = float(np.max(np.abs(p.header[stale] - (p.log[stale] + shift)))) / 1e9
            n, w = said.get(p.topic, (0, 0.0))
            said[p.topic] = (max(n, int(stale.sum())), max(w, worst))
        if not said:
            return []
        listing = "; ".join(f"{t}: {n} (up to {w:.0f} s)" for t, (n, w) in said.items())
        return [DataQualityIssue(
            IssueKind.CLOCK, self._source,
            f"messages stamped more than {STALE_S:g} s away from when they were recorded "
            f"(latched, or a stale stamp) are placed at their log time: {listing}",
            count=sum(n for n, _ in said.values()))]

    def _named_tf_frames(self) -> frozenset[str]:
        """TF child frames that ``bodies`` names (then the other frames are left out)."""
        frames = {g for e in self._topics.values() if e.spec.role == "tf" for g in e.groups}
        return frozenset(frames & set(self._options.bodies))

    def _log_to_header_shift(self, pending: Sequence[_Pending]) -> tuple[bool, int]:
        """(header clock used?, median stamp - log time in ns over rows with a stamp)."""
        if not self._options.use_header_stamp:
            return False, 0
        diffs = [p.header[p.header > 0] - p.log[p.header > 0] for p in pending]
        stacked = np.concatenate(diffs) if diffs else np.zeros(0, np.int64)
        if stacked.size == 0:
            return False, 0
        return True, int(np.median(stacked))

    def _build(self, entry: _Topic, group: str, g: _Group,
               issues: list[DataQualityIssue]) -> list[_Pending]:
        build = entry.spec.build
        if entry.spec.role == "pose" and is_pose_setpoint(entry.topic):
            build = build_pose_reference
        values = g.values()
        try:
            result = build(values, self._ctx, entry.topic)
        except (ValueError, TypeError, IndexError) as err:  # rows of unexpected shape
            label = entry.topic + (f" [{group}]" if group else "")
            issues.append(DataQualityIssue(
                IssueKind.SAMPLES_LOST, self._source,
                f"{label}: {len(values)} messages of {entry.msgtype} could not be converted "
                f"({type(err).__name__}: {err})", stream=entry.topic, count=len(values)))
            return []
        for note in result.notes:
            issues.append(DataQualityIssue(IssueKind.OTHER, self._source, note,
                                           stream=entry.topic))
        header, log = g.header_ns(), g.log_ns()
        role = entry.spec.role
        name = group if role == "tf" else topic_body_name(entry.topic)
        if role == "pose" and group:
            name = f"{name}_{group}"  # several poses on one topic (foxglove.PosesInFrame)
        out: list[_Pending] = []
        for part in result.parts:
            idx = part.rows
            out.append(_Pending(part.kind, role, name, group, entry.topic,
                                header if idx is None else header[idx],
                                log if idx is None else log[idx], part.data))
        return out

    def _body_names(self, pending: Sequence[_Pending]) -> dict[tuple[str, str, str], BodyChoice]:
        """The body of each pending stream by the rule of :mod:`ductam_logs.parsers.ros.bodies`."""
        bodies = self._options.bodies
        out: dict[tuple[str, str, str], BodyChoice] = {}
        named: list[tuple[str, str, str]] = []
        fc_names = {found[0].lower(): f"{found[0]} ({found[1]})" for p in pending
                    if (found := fc_namespace(p.topic)) and found[0]}
        for p in pending:
            key = (p.role, p.name, p.topic)
            if key in out:
                continue
            keys = (p.topic, p.frame, p.name) if p.frame and p.role in ("odom", "tf") \
                else (p.topic, p.name)
            mapped = next((bodies[k] for k in keys if k in bodies), None)
            if mapped is not None:
                out[key] = BodyChoice(p.topic, p.frame, mapped, _class_of(mapped, p),
                                      "named in bodies (manifest)")
                continue
            fc = fc_namespace(p.topic)
            if fc is not None:
                out[key] = BodyChoice(p.topic, p.frame, VEHICLE, BodyClass.VEHICLE,
                                      f"in the {fc[1]} namespace")
            elif p.role == "vehicle":
                out[key] = BodyChoice(p.topic, p.frame, VEHICLE, BodyClass.VEHICLE,
                                      "onboard message type")
            elif p.role == "twist":
                if p.kind is StreamKind.ANGULAR_VELOCITY:
                    out[key] = BodyChoice(p.topic, p.frame, VEHICLE, BodyClass.VEHICLE,
                                          "body-frame twist")
                else:
                    out[key] = BodyChoice(
                        p.topic, p.frame, other_body_name(p.topic), BodyClass.OTHER,
                        "a twist in no body frame, outside a flight controller's namespace")
            else:
                out[key] = BodyChoice(p.topic, p.frame, p.name, _class_of(p.name, p),
                                      "named from the topic" if p.role != "tf"
                                      else "TF child frame")
                if p.role in ("pose", "odom", "tf"):
                    named.append(key)
        # a TF child frame named like the body of an odometry topic of the same file whose
        # child frame is another one (nav2: /odom is base_link's pose in the frame odom;
        # the transform map -> odom is the frame odom) is "tf:FRAME"
        topic_bodies = {out[k].body: (out[k].topic, out[k].frame) for k in named
                        if k[0] != "tf"}
        for k in named:
            c = out[k]
            owner = topic_bodies.get(c.body)
            if k[0] == "tf" and owner is not None and owner[1] and owner[1] != c.frame:
                out[k] = BodyChoice(c.topic, c.frame, tf_body_name(c.body), c.body_class,
                                    f"TF child frame {c.body!r} (the body {c.body!r} is the "
                                    f"topic {owner[0]}, the pose of {owner[1]!r})")
        maps_vehicle = VEHICLE in set(bodies.values())
        for k in named:
            c = out[k]
            if c.body.lower() in VEHICLE_SUBJECTS:
                out[k] = BodyChoice(c.topic, c.frame, VEHICLE, BodyClass.VEHICLE,
                                    f"mocap subject {c.body!r} (this project's vehicle)")
                maps_vehicle = True
            elif c.body.lower() in fc_names:
                out[k] = BodyChoice(c.topic, c.frame, VEHICLE, BodyClass.VEHICLE,
                                    f"{c.body!r} is named like the flight controller's "
                                    f"namespace {fc_names[c.body.lower()]}")
                maps_vehicle = True
        if not maps_vehicle and not self._options.topics and not bodies:
            distinct = {out[k].body for k in named}
            if len(distinct) == 1:
                only = distinct.pop()
                for k in named:
                    c = out[k]
                    out[k] = BodyChoice(c.topic, c.frame, VEHICLE, BodyClass.VEHICLE,
                                        f"the only pose body ({only!r}) of a bare file")
        return out


def _class_of(body: str, p: _Pending) -> BodyClass:
    if body == VEHICLE:
        return BodyClass.VEHICLE
    if p.role == "force":
        return BodyClass.FORCE
    if is_mocap_topic(p.topic):
        return BodyClass.MOCAP
    if p.role == "tf":
        return BodyClass.FRAME
    return BodyClass.OTHER if p.role == "twist" else BodyClass.POSE


def _clock_notes(pending: Sequence[_Pending]) -> tuple[list[str], int]:
    """Per topic: how many rows had no header / a zero stamp (counted once per topic)."""
    seen: dict[str, tuple[int, int]] = {}
    for p in pending:
        no_hdr = int(np.count_nonzero(p.header < 0))
        zero = int(np.count_nonzero(p.header == 0))
        have = seen.get(p.topic, (0, 0))
        if p.kind in (StreamKind.ATTITUDE, StreamKind.ANGULAR_VELOCITY, StreamKind.ACCELERATION):
            continue  # same rows as the topic's other stream
        seen[p.topic] = (have[0] + no_hdr, have[1] + zero)
    notes = []
    for topic, (no_hdr, zero) in seen.items():
        parts = ([f"{no_hdr} without a header"] if no_hdr else []) + (
            [f"{zero} with a zero stamp"] if zero else [])
        if parts:
            notes.append(f"{topic}: {', '.join(parts)}")
    return notes, sum(a + b for a, b in seen.values())
