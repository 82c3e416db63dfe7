"""PX4 ULog flight logs (``.ulg``) to trial streams, read with our ULog reader (reader.py).

What is read (body ``vehicle`` unless said; instance 0 of a topic is its main stream, other
instances become extra streams whose topic is ``name[multi_id]``):

============================  ===================  ==========================================
topic                         stream               notes
============================  ===================  ==========================================
vehicle_local_position        position             x y z, vx vy vz
vehicle_attitude              attitude             q (also body rates in old logs)
vehicle_angular_velocity      angular_velocity     else vehicle_rates, else vehicle_attitude
sensor_combined               acceleration         else vehicle_acceleration
trajectory_setpoint           reference            else vehicle_local_position_setpoint
vehicle_attitude_setpoint     attitude_reference   q_d, thrust_body
vehicle_rates_setpoint        rate_reference       roll, pitch, yaw (FRD to FLU)
estimator_innovations         innovations          external vision ev_*, heading; else
                                                   ekf2_innovations (older logs)
estimator_innovation_test_    innovation_test_     external vision ev_*, heading
ratios                        ratios
vehicle_imu_status            vibration            each IMU; else estimator_status.vibe
actuator_motors               actuators            normalized already
actuator_outputs              actuators            PWM, normalized with VehicleParams
esc_status                    rpm                  first esc_count ESCs
vehicle_odometry, vehicle_    position + attitude  pose_frame / velocity_frame respected
mocap_odometry, vehicle_
visual_odometry
logged messages, ductam_mode, events (body "")     one stream, sorted by time
vehicle_status
vehicle_status, actuator_     segments             arming, flight mode, kills (flight.py)
armed, vehicle_land_detected,
ductam_mode, logged messages
initial/changed parameters    parameters           params.py
============================  ===================  ==========================================

Samples with impossible times are left out and counted (timecheck.py).

Bodies: :attr:`ParseOptions.bodies` maps a topic (``name`` or ``name[i]``) to another body,
e.g. ``{"vehicle_mocap_odometry": "mocap"}``. Clock: ``px4_boot_us``;
``t_trial = timestamp_us * 1e-6 + offset`` with ``offset = -(start timestamp of the log)``
unless :attr:`ParseOptions.clock_offset_s` is given. Frames: PX4 NED/FRD to z-up/FLU with
``ned_flip`` by default (:attr:`ParseOptions.frame` overrides). Sample times are never
changed. Dropouts, corruption, a cut-off end and empty topics become
data-quality issues; a file that cannot be read at all raises :class:`ParseError`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Final

import numpy as np

from ductam_logs.model.frames import FrameConvention, conversion_for
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import DataQualityIssue, IssueKind, SourceData, SourceInfo
from ductam_logs.parsers.base import ParseOptions, source_id_for
from ductam_logs.parsers.ulog.actuators import (
    build_actuator_motors,
    build_actuator_outputs,
    build_rpm,
)
from ductam_logs.parsers.ulog.estimator import (
    build_innovations,
    build_test_ratios,
    build_vibration,
)
from ductam_logs.parsers.ulog.events import build_events
from ductam_logs.parsers.ulog.flight import SEGMENT_TOPICS, build_segments
from ductam_logs.parsers.ulog.motion import (
    build_acceleration,
    build_angular_velocity,
    build_attitude,
    build_odometry,
    build_position,
)
from ductam_logs.parsers.ulog.params import build_parameters, unreadable_count
from ductam_logs.parsers.ulog.quality import duct_idle, file_issues
from ductam_logs.parsers.ulog.rates import build_rate_reference
from ductam_logs.parsers.ulog.read import ULogRead, has_ulog_magic, read_ulog
from ductam_logs.parsers.ulog.records import LoggedMessage, ULogFile
from ductam_logs.parsers.ulog.setpoints import build_attitude_reference, build_reference
from ductam_logs.parsers.ulog.timecheck import time_window
from ductam_logs.parsers.ulog.topics import Built, TopicTable, ULogContext

__all__ = ["DEFAULT_FRAME", "ULOG_TOPICS", "ULogParser"]

#: The axis convention of PX4 logs unless the options say otherwise.
DEFAULT_FRAME: Final = FrameConvention.NED_FLIP

#: Every topic the parser reads (the reader gathers exactly these).
ULOG_TOPICS: Final = (
    "vehicle_local_position", "vehicle_attitude", "vehicle_angular_velocity", "vehicle_rates",
    "sensor_combined", "vehicle_acceleration", "trajectory_setpoint",
    "vehicle_local_position_setpoint", "vehicle_attitude_setpoint", "actuator_motors",
    "actuator_outputs", "esc_status", "vehicle_odometry", "vehicle_mocap_odometry",
    "vehicle_visual_odometry", "ductam_mode", "vehicle_status", "actuator_armed",
    "vehicle_land_detected", "vehicle_rates_setpoint", "estimator_innovations",
    "ekf2_innovations", "estimator_innovation_test_ratios", "vehicle_imu_status",
    "estimator_status",
)

_Builder = Callable[[ULogContext, TopicTable], "Built | None"]

#: (stream kind, topics in order of preference, builder); the first topic present is used.
_ONE_OF: Final[tuple[tuple[StreamKind, tuple[str, ...], _Builder], ...]] = (
    (StreamKind.POSITION, ("vehicle_local_position",), build_position),
    (StreamKind.ATTITUDE, ("vehicle_attitude",), build_attitude),
    (StreamKind.ANGULAR_VELOCITY,
     ("vehicle_angular_velocity", "vehicle_rates", "vehicle_attitude"), build_angular_velocity),
    (StreamKind.ACCELERATION, ("sensor_combined", "vehicle_acceleration"), build_acceleration),
    (StreamKind.REFERENCE, ("trajectory_setpoint", "vehicle_local_position_setpoint"),
     build_reference),
    (StreamKind.ATTITUDE_REFERENCE, ("vehicle_attitude_setpoint",), build_attitude_reference),
    (StreamKind.RATE_REFERENCE, ("vehicle_rates_setpoint",), build_rate_reference),
    (StreamKind.INNOVATIONS, ("estimator_innovations", "ekf2_innovations"), build_innovations),
    (StreamKind.INNOVATION_TEST_RATIOS, ("estimator_innovation_test_ratios",),
     build_test_ratios),
    (StreamKind.VIBRATION, ("vehicle_imu_status", "estimator_status"), build_vibration),
)
#: Topics that each give their own streams, in this order after the ones above.
_EACH: Final[tuple[tuple[str, _Builder], ...]] = (
    ("actuator_motors", build_actuator_motors),
    ("actuator_outputs", build_actuator_outputs),
    ("esc_status", build_rpm),
    ("vehicle_odometry", build_odometry),
    ("vehicle_mocap_odometry", build_odometry),
    ("vehicle_visual_odometry", build_odometry),
)
_INFO_KEYS: Final = ("sys_name", "ver_sw", "ver_hw", "ver_sw_branch", "sys_os_name",
                     "sys_uuid", "time_ref_utc")
_MAX_DETAIL_CHARS: Final = 500


def _tables(read: ULogRead) -> Mapping[str, tuple[TopicTable, ...]]:
    """The loaded topic instances by name, instance 0 first (without a ``timestamp`` field a
    topic cannot be placed in time and is left out; see :func:`_untimed`)."""
    formats = read.log.formats
    by_name: dict[str, list[TopicTable]] = {}
    for d in read.log.topics:
        if "timestamp" not in d.data:
            continue
        fmt = formats.get(d.name)
        counts = {f[2]: int(f[1]) for f in fmt.fields} if fmt is not None else {}
        by_name.setdefault(d.name, []).append(
            TopicTable(d.name, int(d.multi_id), MappingProxyType(d.data),
                       MappingProxyType(counts)))
    return {k: tuple(sorted(v, key=lambda t: t.multi_id)) for k, v in by_name.items()}


def _untimed(ctx: ULogContext, read: ULogRead) -> list[DataQualityIssue]:
    """One SAMPLES_LOST issue per loaded topic instance without a ``timestamp`` field."""
    issues = []
    for d in read.log.topics:
        if "timestamp" not in d.data:
            n = len(d)
            issues.append(ctx.issue(IssueKind.SAMPLES_LOST, f"topic {d.name} has no timestamp "
                                    f"field; its {n} messages are left out", d.name, n))
    return issues


def _build_all(ctx: ULogContext, tables: Mapping[str, tuple[TopicTable, ...]]) -> Built:
    built = Built()
    for _kind, names, builder in _ONE_OF:
        for name in names:
            parts = [builder(ctx, t) for t in tables.get(name, ())]
            found = [p for p in parts if p is not None]
            if found:
                for part in found:
                    built = built + part
                break
    for name, builder in _EACH:
        for table in tables.get(name, ()):
            each = builder(ctx, table)
            if each is not None:
                built = built + each
    return built


def _logged_texts(log: ULogFile) -> list[LoggedMessage]:
    """Untagged messages first, then the tagged ones tag by tag (each in file order)."""
    return [*log.logged_untagged,
            *(m for messages in log.logged_tagged.values() for m in messages)]


def _short(value: object) -> str:
    text = str(value)
    if len(text) <= _MAX_DETAIL_CHARS:
        return text
    return f"{text[:_MAX_DETAIL_CHARS]}... ({len(text)} chars)"


def _details(read: ULogRead, frame: FrameConvention, loaded: Sequence[str]) -> dict[str, str]:
    """Provenance facts of the log as str -> str."""
    log = read.log
    info = log.info
    details = {key: _short(info[key]) for key in _INFO_KEYS if key in info}
    release = log.version_release()
    if release:
        details["ver_sw_release"] = release
    start, last = int(log.start_timestamp), int(log.last_timestamp)
    details.update({
        "start_timestamp_us": str(start),
        "last_timestamp_us": str(last),
        "duration_s": f"{(last - start) * 1e-6:.6f}",
        "appended_data": "true" if log.has_data_appended else "false",
        "file_corruption": "true" if log.corrupt else "false",
        "truncated_bytes": str(read.tail.bytes_lost),
        "unread_bytes": str(read.skipped_bytes),
        "dropouts": str(len(log.dropouts)),
        "dropout_total_ms": str(sum(int(d.duration) for d in log.dropouts)),
        "frame": frame.value,
        "topics": ",".join(loaded),
    })
    for key, value in info.items():
        if isinstance(value, str | int | float) and key not in _INFO_KEYS:
            details[f"info.{key}"] = _short(value)
    return details


class ULogParser:
    """PX4 ULog flight log (our reader, parsers/ulog/reader.py)."""

    name = "ulog"
    description = "PX4 ULog flight log (.ulg): pose, setpoints, actuators, ESC rpm, events"
    suffixes: tuple[str, ...] = (".ulg",)

    def sniff(self, path: Path) -> bool:
        """True for a file starting with the ULog magic bytes (whatever its suffix)."""
        return path.is_file() and has_ulog_magic(path)

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        """Read ``path`` into streams on the trial clock (see the module docstring)."""
        path = Path(path)
        wanted = [t for t in ULOG_TOPICS if not options.topics or t in options.topics]
        read = read_ulog(path, wanted)
        log = read.log
        frame = FrameConvention(options.frame or DEFAULT_FRAME)
        start_us = int(log.start_timestamp)
        offset = (options.clock_offset_s if options.clock_offset_s is not None
                  else -start_us * 1e-6)
        source = source_id_for(path, options)
        tables = _tables(read)
        texts = _logged_texts(log)
        window = time_window(start_us, [t.timestamps_us() for ts in tables.values() for t in ts]
                             + [np.array([m.timestamp for m in texts], dtype=np.float64)])
        ctx = ULogContext(source, conversion_for(frame), start_us, offset, options.vehicle,
                          options.bodies, window)
        built = _build_all(ctx, tables)
        built = built + build_events(ctx, texts, _first(tables, "ductam_mode"),
                                     _first(tables, "vehicle_status"))
        segments = build_segments(ctx, tables, texts)
        idle = duct_idle(ctx, built.streams, segments)
        issues = (list(built.issues) + list(idle.issues) + _untimed(ctx, read)
                  + file_issues(ctx, read, wanted, {d.name for d in log.topics},
                                quiet=SEGMENT_TOPICS))
        unknown = [t for t in options.topics if t not in ULOG_TOPICS]
        if unknown:
            issues.append(ctx.issue(IssueKind.OTHER, f"topics {unknown} are not read by the "
                                    f"ULog parser (it reads {', '.join(ULOG_TOPICS)})"))
        parameters = build_parameters(ctx, log)
        bad_values = unreadable_count(parameters)
        if bad_values:
            issues.append(ctx.issue(IssueKind.CORRUPTION, f"{bad_values} parameter values are "
                                    "not numbers (damaged bytes; kept as NaN)",
                                    count=bad_values))
        kinds = {s.kind for s in built.streams}
        if StreamKind.POSITION not in kinds and StreamKind.ATTITUDE not in kinds:
            issues.append(ctx.issue(IssueKind.MISSING, "no vehicle position or attitude in "
                                    "this log (no local position, attitude or odometry topic)"))
        info = SourceInfo(
            id=source, path=str(path), format=self.name, role=options.role or "flight_log",
            size_bytes=read.size_bytes, sha256=read.sha256, clock=ctx.clock,
            details=MappingProxyType({**_details(read, frame, sorted(tables)), **idle.facts}),
        )
        return SourceData(info, built.streams, tuple(issues),
                          segments=segments,
                          parameters=parameters)


def _first(tables: Mapping[str, tuple[TopicTable, ...]], name: str) -> TopicTable | None:
    found = tables.get(name, ())
    return found[0] if found else None
