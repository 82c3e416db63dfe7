"""The onboard computer's ROS 2 recording of a simulated run as an MCAP (``onboard.mcap``).

What a Jetson running vrpn_client_ros and mavros would record (profile ``ros2``, ``cdr``
messages, ``ros2msg`` schemas with the full definition text from
:func:`ductam_logs.parsers.ros.typesys.msgdef_text`):

=================================  ====================================  ======================
topic                              type                                  from
=================================  ====================================  ======================
/vrpn_client_node/<Subject>/pose   geometry_msgs/msg/PoseStamped         ``mocap`` (z-up world;
                                                                         occluded frames are
                                                                         not published)
/mavros/esc_status/status          mavros_msgs/msg/ESCStatus             ``fcu`` rpm: one item
                                                                         per ESC in channel
                                                                         order (6, or up to
                                                                         the highest channel)
/mavros/setpoint_raw/local         mavros_msgs/msg/PositionTarget        ``fcu`` reference (ENU
                                                                         as mavros takes it)
/mavros/imu/data                   sensor_msgs/msg/Imu                   ``imu`` (FLU body) +
                                                                         ``fcu`` attitude
/mavros/state                      mavros_msgs/msg/State                 1 Hz, mode OFFBOARD
/rig/wrench                        geometry_msgs/msg/WrenchStamped       ``rig`` force (rig
                                                                         trials only; NaN
                                                                         torque written 0;
                                                                         several rigs:
                                                                         /rig/<body>/wrench)
=================================  ====================================  ======================

Times: ``header.stamp`` is the wall clock of the sample, ``SimClocks.mcap_wall_ns_at_t0`` plus
the sim time in ns; the MCAP log (and publish) time is the stamp plus
:data:`TRANSPORT_DELAY_NS` (the time the message reached the recorder). The ground truth
records both offsets. Messages are written in log-time order.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers._files import atomic_path
from ductam_logs.sim.writers._streams import (
    find_stream,
    nearest_rows,
    poses_of,
    wall_ns,
)
from ductam_logs.sim.writers.ulog_px4 import ESC_VOLTAGE_V, esc_current_a
from ductam_logs.sim.writers.vicon_csv import mocap_subjects

__all__ = [
    "ESC_TOPIC",
    "IMU_TOPIC",
    "SETPOINT_TOPIC",
    "STATE_TOPIC",
    "TRANSPORT_DELAY_NS",
    "WRENCH_TOPIC",
    "McapSummary",
    "has_wrench",
    "pose_topic",
    "wrench_topic",
    "write_onboard_mcap",
]

ESC_TOPIC: Final = "/mavros/esc_status/status"
SETPOINT_TOPIC: Final = "/mavros/setpoint_raw/local"
IMU_TOPIC: Final = "/mavros/imu/data"
STATE_TOPIC: Final = "/mavros/state"
WRENCH_TOPIC: Final = "/rig/wrench"
#: Delay from a message's header stamp to its MCAP log time (ns): 1 ms on the onboard computer.
TRANSPORT_DELAY_NS: Final = 1_000_000
#: PositionTarget constants (mavros_msgs/msg/PositionTarget).
_FRAME_LOCAL_NED = 1
_IGNORE_BITS: Final[Mapping[str, int]] = {
    "x": 1, "y": 2, "z": 4, "vx": 8, "vy": 16, "vz": 32, "ax": 64, "ay": 128, "az": 256,
    "yaw": 1024, "yaw_rate": 2048,
}
_MAV_STATE_ACTIVE = 4

FloatArray = npt.NDArray[np.float64]


def pose_topic(subject: str) -> str:
    """The vrpn_client_ros pose topic of a mocap subject."""
    return f"/vrpn_client_node/{subject}/pose"


@dataclass(frozen=True)
class _Msg:
    log_ns: int
    order: int
    topic: str
    typename: str
    body: dict[str, Any]


def _header(stamp_ns: int, frame_id: str) -> dict[str, Any]:
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": frame_id}


def _vec(v: FloatArray) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q_wxyz: FloatArray) -> dict[str, float]:
    return {"x": float(q_wxyz[1]), "y": float(q_wxyz[2]), "z": float(q_wxyz[3]),
            "w": float(q_wxyz[0])}


def _t(stream: Stream) -> FloatArray:
    return stream.data["t"].to_numpy(np.float64)


def _poses(result: SimResult, order: int) -> Iterator[_Msg]:
    for k, subject in enumerate(mocap_subjects(result)):
        poses = poses_of(result.recording.mocap, subject)
        if poses is None:
            continue
        stamps = wall_ns(result.clocks, poses.t)
        topic = pose_topic(subject)
        for i in np.flatnonzero(poses.valid):
            yield _Msg(int(stamps[i]) + TRANSPORT_DELAY_NS, order + k, topic,
                       "geometry_msgs/msg/PoseStamped",
                       {"header": _header(int(stamps[i]), "world"),
                        "pose": {"position": _vec(poses.p[i]), "orientation": _quat(poses.q[i])}})


def _esc(result: SimResult, order: int) -> Iterator[_Msg]:
    rpm = find_stream(result.recording.fcu, StreamKind.RPM)
    if rpm is None:
        return
    vehicle = result.truth.meta.vehicle
    channels = [c - 1 for c in vehicle.actuator_channels]
    values = rpm.data[[f"rpm{i}" for i in range(1, 7)]].to_numpy(np.float64)
    current = esc_current_a(values, vehicle)
    n_esc = max(6, max(channels) + 1)
    by_esc = np.zeros((values.shape[0], n_esc))
    amps = np.zeros((values.shape[0], n_esc))
    for j, ch in enumerate(channels):
        by_esc[:, ch] = np.where(np.isfinite(values[:, j]), values[:, j], 0.0)
        amps[:, ch] = current[:, j]
    stamps = wall_ns(result.clocks, _t(rpm))
    for i in range(values.shape[0]):
        head = _header(int(stamps[i]), "")
        items = [{"header": head, "rpm": round(by_esc[i, e]), "voltage": ESC_VOLTAGE_V,
                  "current": float(amps[i, e])} for e in range(n_esc)]
        yield _Msg(int(stamps[i]) + TRANSPORT_DELAY_NS, order, ESC_TOPIC,
                   "mavros_msgs/msg/ESCStatus", {"header": head, "esc_status": items})


def _setpoints(result: SimResult, order: int) -> Iterator[_Msg]:
    ref = find_stream(result.recording.fcu, StreamKind.REFERENCE)
    if ref is None:
        return
    cols = ["x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw", "yaw_rate"]
    values = ref.data[cols].to_numpy(np.float64)
    bits = np.array([_IGNORE_BITS[c] for c in cols])
    masks = (~np.isfinite(values) * bits).sum(axis=1)
    stamps = wall_ns(result.clocks, _t(ref))
    for i in range(values.shape[0]):
        v = values[i]
        yield _Msg(int(stamps[i]) + TRANSPORT_DELAY_NS, order, SETPOINT_TOPIC,
                   "mavros_msgs/msg/PositionTarget",
                   {"header": _header(int(stamps[i]), "map"),
                    "coordinate_frame": _FRAME_LOCAL_NED, "type_mask": int(masks[i]),
                    "position": _vec(v[0:3]), "velocity": _vec(v[3:6]),
                    "acceleration_or_force": _vec(v[6:9]), "yaw": float(v[9]),
                    "yaw_rate": float(v[10])})


def _imu(result: SimResult, order: int) -> Iterator[_Msg]:
    imu = result.recording.imu
    acc = find_stream(imu, StreamKind.ACCELERATION) or find_stream(
        result.recording.fcu, StreamKind.ACCELERATION)
    if acc is None:
        return
    t = _t(acc)
    a = acc.data[["ax", "ay", "az"]].to_numpy(np.float64)
    w = np.full_like(a, np.nan)
    gyro = find_stream(imu, StreamKind.ANGULAR_VELOCITY) or find_stream(
        result.recording.fcu, StreamKind.ANGULAR_VELOCITY)
    if gyro is not None and gyro.samples:
        rows = nearest_rows(_t(gyro), t, 0.01)
        ok = rows >= 0
        w[ok] = gyro.data[["wx", "wy", "wz"]].to_numpy(np.float64)[rows[ok]]
    q = np.full((t.size, 4), np.nan)
    att = find_stream(result.recording.fcu, StreamKind.ATTITUDE,
                      result.truth.meta.vehicle_body)
    if att is not None and att.samples:
        rows = nearest_rows(_t(att), t, 0.05)
        ok = rows >= 0
        q[ok] = att.data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)[rows[ok]]
    stamps = wall_ns(result.clocks, t)
    cov = [0.0] * 9
    for i in range(t.size):
        yield _Msg(int(stamps[i]) + TRANSPORT_DELAY_NS, order, IMU_TOPIC, "sensor_msgs/msg/Imu",
                   {"header": _header(int(stamps[i]), "base_link"), "orientation": _quat(q[i]),
                    "orientation_covariance": cov, "angular_velocity": _vec(w[i]),
                    "angular_velocity_covariance": cov, "linear_acceleration": _vec(a[i]),
                    "linear_acceleration_covariance": cov})


def _state(result: SimResult, order: int) -> Iterator[_Msg]:
    spans = [(float(s.data["t"].iloc[0]), float(s.data["t"].iloc[-1]))
             for s in result.recording.fcu if s.samples and s.kind is not StreamKind.EVENTS]
    if not spans:
        return
    t0, t1 = min(a for a, _ in spans), max(b for _, b in spans)
    ticks = t0 + np.arange(int(np.floor(t1 - t0)) + 1, dtype=np.float64)
    stamps = wall_ns(result.clocks, ticks)
    for s in stamps:
        yield _Msg(int(s) + TRANSPORT_DELAY_NS, order, STATE_TOPIC, "mavros_msgs/msg/State",
                   {"header": _header(int(s), ""), "connected": True, "armed": True,
                    "guided": True, "manual_input": False, "mode": "OFFBOARD",
                    "system_status": _MAV_STATE_ACTIVE})


def wrench_topic(body: str, n_rigs: int = 1) -> str:
    """``/rig/wrench`` for the only rig of a run, ``/rig/<body>/wrench`` when there are several."""
    return WRENCH_TOPIC if n_rigs == 1 else f"/rig/{body}/wrench"


def _wrench(result: SimResult, order: int) -> Iterator[_Msg]:
    rigs = [s for s in result.recording.rig if s.kind is StreamKind.FORCE and s.samples]
    for k, force in enumerate(rigs):
        topic = wrench_topic(force.body, len(rigs))
        f = force.data[["fx", "fy", "fz"]].to_numpy(np.float64)
        tq = force.data[["tx", "ty", "tz"]].to_numpy(np.float64)
        stamps = wall_ns(result.clocks, _t(force))
        for i in range(f.shape[0]):
            yield _Msg(int(stamps[i]) + TRANSPORT_DELAY_NS, order + k, topic,
                       "geometry_msgs/msg/WrenchStamped",
                       {"header": _header(int(stamps[i]), force.body or "rig"),
                        "wrench": {"force": _vec(np.nan_to_num(f[i], nan=0.0)),
                                   "torque": _vec(np.nan_to_num(tq[i], nan=0.0))}})


def has_wrench(result: SimResult) -> bool:
    """True when the run has a rig force stream (and the MCAP gets ``/rig/wrench``)."""
    s = find_stream(result.recording.rig, StreamKind.FORCE)
    return s is not None and s.samples > 0


@dataclass(frozen=True)
class McapSummary:
    """What :func:`write_onboard_mcap` wrote: messages per topic, first stamp and log time
    (ns since the Unix epoch; None when nothing was written)."""

    path: Path
    counts: Mapping[str, int]
    first_stamp_ns: int | None
    first_log_ns: int | None


def write_onboard_mcap(result: SimResult, path: Path) -> McapSummary:
    """Write the onboard MCAP of ``result`` to ``path`` atomically."""
    from mcap_ros2.writer import Writer

    from ductam_logs.parsers.ros.typesys import msgdef_text, typestore

    messages: list[_Msg] = []
    for k, source in enumerate((_poses, _esc, _setpoints, _imu, _state, _wrench)):
        messages.extend(source(result, 100 * k))
    messages.sort(key=lambda m: (m.log_ns, m.order))
    store = typestore(2)
    with atomic_path(Path(path)) as tmp, tmp.open("wb") as fh:
        writer = Writer(fh)
        schemas: dict[str, Any] = {}
        for m in messages:
            schema = schemas.get(m.typename)
            if schema is None:
                schema = writer.register_msgdef(m.typename, msgdef_text(m.typename, 2, store))
                schemas[m.typename] = schema
            writer.write_message(m.topic, schema, m.body, log_time=m.log_ns,
                                 publish_time=m.log_ns)
        writer.finish()
    counts: dict[str, int] = {}
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return McapSummary(
        path=Path(path), counts=MappingProxyType(counts),
        first_stamp_ns=min((m.log_ns - TRANSPORT_DELAY_NS for m in messages), default=None),
        first_log_ns=min((m.log_ns for m in messages), default=None),
    )
