"""ROS messages to trial streams: one :class:`MessageSpec` per message type we read.

The bag parser (:mod:`ductam_logs.parsers.ros.bag`) and the JSON MCAP parser share these specs.
A spec turns one decoded message (attribute access, as rosbags deserializes it) into rows:
``(group, header_stamp_ns, values)``; ``group`` is the TF child frame ("" otherwise),
``header_stamp_ns`` is -1 for messages without a header. Rows are collected per topic and group
in plain lists, then :meth:`MessageSpec.build` turns all rows of one group into stream columns
at once (numpy, vectorized).

Frames (see :mod:`ductam_logs.model.frames`):

* ROS standard types (geometry_msgs, nav_msgs, sensor_msgs, tf2_msgs) and mavros_msgs are ENU
  world / FLU body (mavros converts PX4's NED/FRD), used as is (:attr:`FrameConvention.ENU`).
* px4_msgs are PX4's NED world / FRD body: converted with the source's convention
  (``ParseOptions.frame``, default :attr:`FrameConvention.NED_FLIP`).

Conversions done here:

* ``PoseStamped``, ``PoseWithCovarianceStamped``, ``TransformStamped``, ``TFMessage`` ->
  position (x, y, z) + attitude. TF poses are relative to their parent frame as published
  (no chain composition).
* ``Odometry`` -> position with ``twist.linear`` rotated from the child (body) frame into the
  world (``v_W = R(q) v_B``), attitude, and ``twist.angular`` -> angular_velocity (body).
* ``Imu`` -> acceleration (specific force, body) + angular_velocity (body), and attitude when
  the orientation is given (``orientation_covariance[0] != -1``).
* ``TwistStamped``: a twist in a body frame (topic or ``frame_id`` naming ``body`` or
  ``base_link``) -> angular_velocity (its linear part is not converted: we have no attitude at
  its stamps); any other twist is a world-frame velocity -> a position stream with NaN x, y, z
  and vx, vy, vz (its angular part, world-frame rates, is not converted). What is left out is
  reported.
* ``WrenchStamped`` -> force (sensor axes, as given).
* mavros ``ESCStatus`` / ``ESCTelemetry`` -> rpm: ESC ``i`` (1-based) is mapped by
  ``VehicleParams.rotor_channels`` / ``duct_channels`` to rpm1..4 / rpm5..6; rotors as
  magnitudes, ducts keep their sign (negative = reversed).
* mavros ``PositionTarget`` -> reference; fields whose ``type_mask`` ignore bit is set are NaN
  (with the FORCE bit, ``acceleration_or_force`` is a force and is left out, reported).
* mavros ``AttitudeTarget`` -> attitude_reference (orientation, thrust as thrust_z).
* mavros ``State`` -> events: kind ``flight_mode`` (text = the mode) at the first message and
  at each mode change; kind ``info`` text ``armed`` / ``disarmed`` at each arming change.
* px4 ``VehicleOdometry`` (position, q, velocity in ``velocity_frame``, body angular velocity),
  ``VehicleAttitude``, ``VehicleLocalPosition`` (invalid flags -> NaN), ``TrajectorySetpoint``
  -> reference, ``ActuatorMotors`` -> actuators (control[channel-1]), ``ActuatorOutputs`` ->
  actuators (PWM normalized by ``VehicleParams``), ``EscStatus`` -> rpm (``esc_count`` valid
  ESCs), ``VehicleAttitudeSetpoint`` -> attitude_reference.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.model.frames import (
    FrameConvention,
    FrameConversion,
    attitude_columns,
    conversion_for,
    euler_zyx_from_quat,
    matrix_from_quat,
    normalize_quat,
)
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import VehicleParams

__all__ = [
    "SPECS",
    "BuildResult",
    "ConvertContext",
    "MessageSpec",
    "PartData",
    "base_type",
    "build_pose",
    "spec_for",
    "stamp_ns",
    "topic_body_name",
]

FloatArray = npt.NDArray[np.float64]
Row = tuple[str, int, tuple[Any, ...]]
#: All rows' values of one group: the spec's tuples, or (bulk-decoded fixed-width types,
#: :mod:`.cdr_bulk`) the same rows as one (rows, values) float64 array.
RowValues = Sequence[tuple[Any, ...]] | FloatArray
NAN = float("nan")

#: What a spec's body is: a pose of a named body, an odometry (named body whose rows' group is
#: its child frame), a TF child frame, the vehicle (onboard data), a force sensor, or a twist
#: (the vehicle's when in a body frame or a flight controller's namespace, else its own body).
Role = Literal["pose", "odom", "tf", "vehicle", "force", "twist"]


@dataclass(frozen=True)
class ConvertContext:
    """What conversions need from the parse options.

    Attributes:
        px4: the axis conversion of px4_msgs (NED/FRD) data.
        vehicle: channel mapping (rotor / duct ESC and output indices) and PWM range.
    """

    px4: FrameConversion = field(default_factory=lambda: conversion_for(FrameConvention.NED_FLIP))
    vehicle: VehicleParams = field(default_factory=VehicleParams)

    @property
    def enu(self) -> FrameConversion:
        return conversion_for(FrameConvention.ENU)


@dataclass(frozen=True, eq=False)
class PartData:
    """Columns of one stream (without ``t``) built from a group's rows.

    Attributes:
        kind: the stream kind.
        data: a frame of ``kind`` whose ``t`` is a placeholder (the parser sets it).
        rows: indices of the group's rows this stream keeps (None = all).
    """

    kind: StreamKind
    data: pd.DataFrame
    rows: npt.NDArray[np.intp] | None = None


@dataclass(frozen=True, eq=False)
class BuildResult:
    """Streams of one group plus notes on what was left out (become issues)."""

    parts: tuple[PartData, ...]
    notes: tuple[str, ...] = ()


RowsFn = Callable[[Any], Iterator[Row]]
BuildFn = Callable[[RowValues, ConvertContext, str], BuildResult]


@dataclass(frozen=True)
class MessageSpec:
    """How one message type becomes streams.

    Attributes:
        typename: normalized ROS 2 style name, e.g. ``geometry_msgs/msg/PoseStamped``.
        role: how the body is named (see :func:`ductam_logs.parsers.ros.bag` docs).
        rows: one message to rows ``(group, header_stamp_ns or -1, values)``.
        build: all rows' values of one group, the context and the topic -> streams.
    """

    typename: str
    role: Role
    rows: RowsFn
    build: BuildFn


# --------------------------------------------------------------------------- helpers
def stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a ROS time (``sec``/``nanosec``, ROS 1 JSON ``secs``/``nsecs``, ``nsec``)."""
    sec: Any = getattr(stamp, "sec", None)
    if sec is None:
        sec = getattr(stamp, "secs", 0)
    nsec: Any = getattr(stamp, "nanosec", None)
    if nsec is None:
        nsec = getattr(stamp, "nsec", None)
    if nsec is None:
        nsec = getattr(stamp, "nsecs", 0)
    return int(sec) * 1_000_000_000 + int(nsec)


def _hdr(msg: Any) -> int:
    return stamp_ns(msg.header.stamp)


def _xyz(v: Any) -> tuple[float, float, float]:
    return (float(v.x), float(v.y), float(v.z))


def _wxyz(q: Any) -> tuple[float, float, float, float]:
    return (float(q.w), float(q.x), float(q.y), float(q.z))


def _arr(values: RowValues, cols: slice | None = None) -> FloatArray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 1:
        a = a.reshape(len(values), -1)
    return a if cols is None else a[:, cols]


def _frame(kind: StreamKind, n: int, cols: dict[str, npt.ArrayLike]) -> pd.DataFrame:
    return make_frame(kind, np.zeros(n), cols)


def _position_part(xyz: FloatArray, vel: FloatArray | None = None) -> PartData:
    cols: dict[str, npt.ArrayLike] = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if vel is not None:
        cols.update(vx=vel[:, 0], vy=vel[:, 1], vz=vel[:, 2])
    return PartData(StreamKind.POSITION, _frame(StreamKind.POSITION, len(xyz), cols))


def _attitude_cols(q: FloatArray) -> dict[str, npt.ArrayLike]:
    return dict(attitude_columns(q))


def _attitude_part(q_src: FloatArray, conv: FrameConversion) -> PartData:
    q = conv.quaternions(normalize_quat(q_src))
    return PartData(StreamKind.ATTITUDE, _frame(StreamKind.ATTITUDE, len(q), _attitude_cols(q)))


def _vec_part(kind: StreamKind, names: tuple[str, str, str], v: FloatArray) -> PartData:
    return PartData(kind, _frame(kind, len(v), dict(zip(names, v.T, strict=True))))


def _rates_part(w: FloatArray) -> PartData:
    return _vec_part(StreamKind.ANGULAR_VELOCITY, ("wx", "wy", "wz"), w)


def _rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Body vectors ``v`` (N, 3) into the world by unit quaternions ``q`` (N, 4); NaN-safe."""
    out = np.full_like(v, np.nan)
    ok = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(v), axis=1)
    if ok.any():
        out[ok] = np.einsum("nij,nj->ni", matrix_from_quat(q[ok]), v[ok])
    return out


def _yaw_convert(yaw: FloatArray, conv: FrameConversion) -> FloatArray:
    """Heading angles (rad) of the source world to the trial world (via the heading vector)."""
    c = conv.world_matrix
    hx, hy = np.cos(yaw), np.sin(yaw)
    return np.asarray(np.arctan2(c[1, 0] * hx + c[1, 1] * hy, c[0, 0] * hx + c[0, 1] * hy))


def _yaw_rate_convert(rate: FloatArray, conv: FrameConversion) -> FloatArray:
    """Rates about the source's vertical axis to rates about the trial's z axis."""
    return np.asarray(rate * conv.world_matrix[2, 2])


# --------------------------------------------------------------------------- poses
def _pose_values(p: Any) -> tuple[float, ...]:
    return (*_xyz(p.position), *_wxyz(p.orientation))


def _rows_pose_stamped(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), _pose_values(msg.pose)


def _rows_pose_cov(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), _pose_values(msg.pose.pose)


def _transform_values(tf: Any) -> tuple[float, ...]:
    return (*_xyz(tf.translation), *_wxyz(tf.rotation))


def _rows_transform(msg: Any) -> Iterator[Row]:
    yield str(msg.child_frame_id), _hdr(msg), _transform_values(msg.transform)


def _rows_tf(msg: Any) -> Iterator[Row]:
    for tf in msg.transforms:
        yield str(tf.child_frame_id), _hdr(tf), _transform_values(tf.transform)


def build_pose(values: RowValues, ctx: ConvertContext, topic: str) -> BuildResult:
    """Rows ``(x, y, z, qw, qx, qy, qz)`` (ENU/FLU) -> position + attitude."""
    a = _arr(values)
    return BuildResult((_position_part(a[:, 0:3]), _attitude_part(a[:, 3:7], ctx.enu)))


def _rows_odometry(msg: Any) -> Iterator[Row]:
    tw = msg.twist.twist
    yield str(msg.child_frame_id), _hdr(msg), (*_pose_values(msg.pose.pose), *_xyz(tw.linear),
                                                *_xyz(tw.angular))


def _build_odometry(values: RowValues, ctx: ConvertContext,
                    topic: str) -> BuildResult:
    a = _arr(values)
    att = _attitude_part(a[:, 3:7], ctx.enu)
    q = att.data[["qw", "qx", "qy", "qz"]].to_numpy()
    v_world = _rotate(q, a[:, 7:10])
    return BuildResult((_position_part(a[:, 0:3], v_world), att, _rates_part(a[:, 10:13])))


# --------------------------------------------------------------------------- sensors
def _rows_imu(msg: Any) -> Iterator[Row]:
    cov0 = float(msg.orientation_covariance[0])
    yield "", _hdr(msg), (*_xyz(msg.linear_acceleration), *_xyz(msg.angular_velocity),
                          *_wxyz(msg.orientation), cov0)


def _build_imu(values: RowValues, ctx: ConvertContext, topic: str) -> BuildResult:
    a = _arr(values)
    parts = [_vec_part(StreamKind.ACCELERATION, ("ax", "ay", "az"), a[:, 0:3]),
             _rates_part(a[:, 3:6])]
    q = a[:, 6:10].copy()
    given = (a[:, 10] != -1.0) & (np.linalg.norm(q, axis=1) > 1e-9)
    if given.any():
        q[~given] = np.nan
        parts.append(_attitude_part(q, ctx.enu))
    return BuildResult(tuple(parts))


_BODY_FRAME = re.compile(r"body|base_link|imu", re.IGNORECASE)


def _rows_twist(msg: Any) -> Iterator[Row]:
    tw = msg.twist
    body = 1.0 if _BODY_FRAME.search(str(msg.header.frame_id)) else 0.0
    yield "", _hdr(msg), (*_xyz(tw.linear), *_xyz(tw.angular), body)


def _build_twist(values: RowValues, ctx: ConvertContext, topic: str) -> BuildResult:
    a = _arr(values)
    body = bool(_BODY_FRAME.search(topic)) or bool(np.all(a[:, 6] == 1.0))
    n = len(a)
    if body:
        return BuildResult((_rates_part(a[:, 3:6]),),
                           (f"{topic}: body-frame twist: angular -> angular_velocity; linear "
                            f"velocity of {n} messages not converted (no attitude at its stamps)",))
    nan3 = np.full((n, 3), np.nan)
    return BuildResult((_position_part(nan3, a[:, 0:3]),),
                       (f"{topic}: world-frame twist: linear -> position vx..vz (x, y, z NaN); "
                        f"angular (world-frame rates) of {n} messages not converted",))


def _rows_wrench(msg: Any) -> Iterator[Row]:
    w = msg.wrench
    yield "", _hdr(msg), (*_xyz(w.force), *_xyz(w.torque))


def _build_wrench(values: RowValues, ctx: ConvertContext,
                  topic: str) -> BuildResult:
    a = _arr(values)
    cols = dict(zip(("fx", "fy", "fz", "tx", "ty", "tz"), a.T, strict=True))
    return BuildResult((PartData(StreamKind.FORCE, _frame(StreamKind.FORCE, len(a), cols)),))


# --------------------------------------------------------------------------- motors
def _channel_columns(per_index: FloatArray, vehicle: VehicleParams, prefix: str,
                     rotor_abs: bool) -> dict[str, npt.ArrayLike]:
    """Columns ``prefix1..6`` from per-index values (N, K; index = channel - 1), NaN if absent."""
    n, k = per_index.shape
    cols: dict[str, npt.ArrayLike] = {}
    for i, ch in enumerate(vehicle.actuator_channels, start=1):
        v = per_index[:, ch - 1] if 1 <= ch <= k else np.full(n, np.nan)
        cols[f"{prefix}{i}"] = np.abs(v) if (rotor_abs and i <= 4) else v
    return cols


def _padded(rows: Sequence[Sequence[float]]) -> FloatArray:
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), max(width, 1)), np.nan)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def _rows_mavros_esc(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), (tuple(float(e.rpm) for e in msg.esc_status),)


def _rows_mavros_esc_telemetry(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), (tuple(float(e.rpm) for e in msg.esc_telemetry),)


def _build_rpm(values: RowValues, ctx: ConvertContext, topic: str) -> BuildResult:
    per = _padded([v[0] for v in values])
    cols = _channel_columns(per, ctx.vehicle, "rpm", rotor_abs=True)
    return BuildResult((PartData(StreamKind.RPM, _frame(StreamKind.RPM, len(per), cols)),))


def _rows_px4_esc(msg: Any) -> Iterator[Row]:
    count = int(msg.esc_count)
    yield "", -1, (tuple(float(e.esc_rpm) for e in list(msg.esc)[:count]),)


def _build_px4_rpm(values: RowValues, ctx: ConvertContext,
                   topic: str) -> BuildResult:
    empty = sum(1 for v in values if not v[0] or not any(v[0]))
    res = _build_rpm(values, ctx, topic)
    if empty:
        return BuildResult(res.parts, (f"{topic}: {empty} of {len(values)} esc_status messages "
                                       "have esc_count 0 or all-zero rpm (no RPM data)",))
    return res


def _rows_actuator_motors(msg: Any) -> Iterator[Row]:
    yield "", -1, tuple(float(c) for c in msg.control)


def _build_actuator_motors(values: RowValues, ctx: ConvertContext,
                           topic: str) -> BuildResult:
    cols = _channel_columns(_arr(values), ctx.vehicle, "u", rotor_abs=False)
    return BuildResult((PartData(StreamKind.ACTUATORS,
                                 _frame(StreamKind.ACTUATORS, len(values), cols)),))


def _rows_actuator_outputs(msg: Any) -> Iterator[Row]:
    n = int(msg.noutputs)
    out = [float(o) for o in msg.output]
    yield "", -1, tuple(o if i < n else NAN for i, o in enumerate(out))


def _build_actuator_outputs(values: RowValues, ctx: ConvertContext,
                            topic: str) -> BuildResult:
    v = ctx.vehicle
    pwm = _arr(values)
    cols = _channel_columns(pwm, v, "u", rotor_abs=False)
    for i in range(1, 7):
        cols[f"u{i}"] = v.command_from_pwm(cols[f"u{i}"], i)
    return BuildResult((PartData(StreamKind.ACTUATORS, _frame(StreamKind.ACTUATORS, len(pwm),
                                                              cols)),),
                       (f"{topic}: PWM normalized with pwm_min/max {v.pwm_min_us:g}/"
                        f"{v.pwm_max_us:g} us, duct center {v.duct_pwm_center_us:g} us",))


# --------------------------------------------------------------------------- setpoints
_PT_BITS = (1, 2, 4, 8, 16, 32, 64, 128, 256)  # px..pz, vx..vz, afx..afz
_PT_FORCE, _PT_YAW, _PT_YAW_RATE = 512, 1024, 2048


def _rows_position_target(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), (*_xyz(msg.position), *_xyz(msg.velocity),
                          *_xyz(msg.acceleration_or_force), float(msg.yaw), float(msg.yaw_rate),
                          int(msg.type_mask), int(msg.coordinate_frame))


def _build_position_target(values: RowValues, ctx: ConvertContext,
                           topic: str) -> BuildResult:
    a = _arr(values)
    mask = a[:, 11].astype(np.int64)
    vals = a[:, 0:11].copy()
    for j, bit in enumerate(_PT_BITS):
        vals[(mask & bit) != 0, j] = np.nan
    force = (mask & _PT_FORCE) != 0
    vals[force, 6:9] = np.nan
    vals[(mask & _PT_YAW) != 0, 9] = np.nan
    vals[(mask & _PT_YAW_RATE) != 0, 10] = np.nan
    names = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw", "yaw_rate")
    cols = dict(zip(names, vals.T, strict=True))
    notes = []
    if force.any():
        notes.append(f"{topic}: {int(force.sum())} setpoints carry a force (FORCE bit), not an "
                     "acceleration: ax..az left NaN")
    frames = a[:, 12].astype(np.int64)
    nonlocal_ = np.count_nonzero(frames != 1)
    if nonlocal_:
        notes.append(f"{topic}: {nonlocal_} setpoints have coordinate_frame "
                     f"{sorted(set(frames[frames != 1].tolist()))} (not LOCAL_NED=1, mavros "
                     "ENU local): values kept as given")
    part = PartData(StreamKind.REFERENCE, _frame(StreamKind.REFERENCE, len(a), cols))
    return BuildResult((part,), tuple(notes))


def _rows_trajectory_setpoint(msg: Any) -> Iterator[Row]:
    yield "", -1, (*[float(x) for x in msg.position], *[float(x) for x in msg.velocity],
                   *[float(x) for x in msg.acceleration], float(msg.yaw), float(msg.yawspeed))


def _build_trajectory_setpoint(values: RowValues, ctx: ConvertContext,
                               topic: str) -> BuildResult:
    a = _arr(values)
    c = ctx.px4
    p, v, acc = c.positions(a[:, 0:3]), c.positions(a[:, 3:6]), c.positions(a[:, 6:9])
    cols: dict[str, npt.ArrayLike] = {
        "x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "vx": v[:, 0], "vy": v[:, 1], "vz": v[:, 2],
        "ax": acc[:, 0], "ay": acc[:, 1], "az": acc[:, 2],
        "yaw": _yaw_convert(a[:, 9], c), "yaw_rate": _yaw_rate_convert(a[:, 10], c),
    }
    return BuildResult((PartData(StreamKind.REFERENCE,
                                 _frame(StreamKind.REFERENCE, len(a), cols)),))


def _attitude_reference_part(q: FloatArray, thrust: FloatArray) -> PartData:
    cols = _attitude_cols(q)
    cols.update(thrust_x=thrust[:, 0], thrust_y=thrust[:, 1], thrust_z=thrust[:, 2])
    return PartData(StreamKind.ATTITUDE_REFERENCE,
                    _frame(StreamKind.ATTITUDE_REFERENCE, len(q), cols))


def _rows_attitude_target(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), (*_wxyz(msg.orientation), float(msg.thrust), int(msg.type_mask))


def _build_attitude_target(values: RowValues, ctx: ConvertContext,
                           topic: str) -> BuildResult:
    a = _arr(values)
    mask = a[:, 5].astype(np.int64)
    q = normalize_quat(a[:, 0:4])
    q[(mask & 128) != 0] = np.nan
    thrust = np.full((len(a), 3), np.nan)
    thrust[:, 2] = np.where((mask & 64) != 0, np.nan, a[:, 4])
    return BuildResult((_attitude_reference_part(ctx.enu.quaternions(q), thrust),))


def _rows_vehicle_attitude_setpoint(msg: Any) -> Iterator[Row]:
    yield "", -1, (*[float(x) for x in msg.q_d], *[float(x) for x in msg.thrust_body])


def _build_vehicle_attitude_setpoint(values: RowValues, ctx: ConvertContext,
                                     topic: str) -> BuildResult:
    a = _arr(values)
    q = ctx.px4.quaternions(normalize_quat(a[:, 0:4]))
    return BuildResult((_attitude_reference_part(q, ctx.px4.body_vectors(a[:, 4:7])),))


# --------------------------------------------------------------------------- px4 state
def _rows_vehicle_odometry(msg: Any) -> Iterator[Row]:
    yield "", -1, (*[float(x) for x in msg.position], *[float(x) for x in msg.q],
                   *[float(x) for x in msg.velocity], *[float(x) for x in msg.angular_velocity],
                   int(msg.velocity_frame))


def _build_vehicle_odometry(values: RowValues, ctx: ConvertContext,
                            topic: str) -> BuildResult:
    a = _arr(values)
    c = ctx.px4
    att = _attitude_part(a[:, 3:7], c)
    q = att.data[["qw", "qx", "qy", "qz"]].to_numpy()
    vframe = a[:, 13].astype(np.int64)
    vel = c.positions(a[:, 7:10])
    body = vframe == 3
    if body.any():
        vel[body] = _rotate(q[body], c.body_vectors(a[body, 7:10]))
    parts = (_position_part(c.positions(a[:, 0:3]), vel), att,
             _rates_part(c.body_vectors(a[:, 10:13])))
    unknown = int(np.count_nonzero(vframe == 0))
    notes = (f"{topic}: {unknown} messages have velocity_frame UNKNOWN: taken as NED",) \
        if unknown else ()
    return BuildResult(parts, notes)


def _rows_vehicle_attitude(msg: Any) -> Iterator[Row]:
    yield "", -1, tuple(float(x) for x in msg.q)


def _build_vehicle_attitude(values: RowValues, ctx: ConvertContext,
                            topic: str) -> BuildResult:
    return BuildResult((_attitude_part(_arr(values), ctx.px4),))


def _rows_local_position(msg: Any) -> Iterator[Row]:
    yield "", -1, (float(msg.x), float(msg.y), float(msg.z), float(msg.vx), float(msg.vy),
                   float(msg.vz), bool(msg.xy_valid), bool(msg.z_valid), bool(msg.v_xy_valid),
                   bool(msg.v_z_valid))


def _build_local_position(values: RowValues, ctx: ConvertContext,
                          topic: str) -> BuildResult:
    a = _arr(values)
    pos, vel = a[:, 0:3].copy(), a[:, 3:6].copy()
    pos[a[:, 6] == 0, 0:2] = np.nan
    pos[a[:, 7] == 0, 2] = np.nan
    vel[a[:, 8] == 0, 0:2] = np.nan
    vel[a[:, 9] == 0, 2] = np.nan
    invalid = int(np.count_nonzero(np.any(a[:, 6:10] == 0, axis=1)))
    notes = (f"{topic}: {invalid} samples flagged invalid (xy/z/v_xy/v_z_valid false): NaN",) \
        if invalid else ()
    return BuildResult((_position_part(ctx.px4.positions(pos), ctx.px4.positions(vel)),), notes)


# --------------------------------------------------------------------------- events
def _rows_state(msg: Any) -> Iterator[Row]:
    yield "", _hdr(msg), (str(msg.mode), bool(msg.armed), bool(msg.connected))


def _build_state(values: RowValues, ctx: ConvertContext, topic: str) -> BuildResult:
    idx: list[int] = []
    kinds: list[str] = []
    texts: list[str] = []
    prev_mode: str | None = None
    prev_armed: bool | None = None
    for i, (mode, armed, *_) in enumerate(values):
        if mode != prev_mode:
            if mode:  # mavros sends "" before the FCU is connected
                idx.append(i)
                kinds.append("flight_mode")
                texts.append(mode)
            prev_mode = mode
        if armed != prev_armed:
            if prev_armed is not None or armed:
                idx.append(i)
                kinds.append("info")
                texts.append("armed" if armed else "disarmed")
            prev_armed = armed
    cols: dict[str, npt.ArrayLike] = {
        "kind": np.asarray(kinds, dtype=object), "level": np.full(len(idx), "info", dtype=object),
        "text": np.asarray(texts, dtype=object)}
    part = PartData(StreamKind.EVENTS, _frame(StreamKind.EVENTS, len(idx), cols),
                    np.asarray(idx, dtype=np.intp))
    return BuildResult((part,))


#: PX4 ``vehicle_status.arming_state`` ARMED (the same in every PX4 version).
PX4_ARMED = 2
#: PX4 ``vehicle_status.latest_disarming_reason`` values (``ARM_DISARM_REASON_*``).
PX4_DISARM_REASONS = {
    0: "transition to standby", 1: "stick gesture", 2: "RC switch", 3: "internal command",
    4: "external command", 5: "mission start", 6: "safety button", 7: "auto disarm on land",
    8: "auto disarm preflight", 9: "kill switch", 10: "lockdown", 11: "failure detector",
    12: "shutdown", 13: "unit test",
}


def _rows_vehicle_status(msg: Any) -> Iterator[Row]:
    yield "", -1, (int(msg.nav_state), int(msg.arming_state) == PX4_ARMED,
                   int(msg.latest_disarming_reason), bool(msg.failsafe))


def _build_vehicle_status(values: RowValues, ctx: ConvertContext,
                          topic: str) -> BuildResult:
    from ductam_logs.model.segments import NAV_STATE_NAMES

    state = [(NAV_STATE_NAMES.get(int(v[0]), f"nav_state {int(v[0])}"), bool(v[1]))
             for v in values]
    return _build_state(state, ctx, topic)


def _rows_land_detected(msg: Any) -> Iterator[Row]:
    yield "", -1, (bool(msg.landed),)


def _build_nothing(values: RowValues, ctx: ConvertContext,
                   topic: str) -> BuildResult:
    """Topics read for flight segments only (no stream)."""
    return BuildResult(())


def build_pose_reference(values: RowValues, ctx: ConvertContext,
                         topic: str) -> BuildResult:
    """A pose setpoint (mavros ``setpoint_position/local``, PoseStamped, ENU) -> reference:
    x, y, z and the yaw of the orientation (NaN when the quaternion is zero: not given)."""
    a = _arr(values)
    n = len(a)
    q = a[:, 3:7].copy()
    given = np.linalg.norm(q, axis=1) > 1e-9
    yaw = np.full(n, np.nan)
    if given.any():
        yaw[given] = euler_zyx_from_quat(normalize_quat(q[given]))[:, 2]
    nan = np.full(n, np.nan)
    cols: dict[str, npt.ArrayLike] = {
        "x": a[:, 0], "y": a[:, 1], "z": a[:, 2], "vx": nan, "vy": nan, "vz": nan,
        "ax": nan, "ay": nan, "az": nan, "yaw": yaw, "yaw_rate": nan}
    notes = () if given.all() else (
        f"{topic}: {int(n - given.sum())} of {n} pose setpoints have a zero quaternion: "
        "yaw not given (NaN)",)
    return BuildResult((PartData(StreamKind.REFERENCE, _frame(StreamKind.REFERENCE, n, cols)),),
                       notes)


# --------------------------------------------------------------------------- registry
def _spec(typename: str, role: Role, rows: RowsFn, build: BuildFn) -> MessageSpec:
    return MessageSpec(typename, role, rows, build)


SPECS: dict[str, MessageSpec] = {s.typename: s for s in (
    _spec("geometry_msgs/msg/PoseStamped", "pose", _rows_pose_stamped, build_pose),
    _spec("geometry_msgs/msg/PoseWithCovarianceStamped", "pose", _rows_pose_cov, build_pose),
    _spec("geometry_msgs/msg/TransformStamped", "tf", _rows_transform, build_pose),
    _spec("tf2_msgs/msg/TFMessage", "tf", _rows_tf, build_pose),
    _spec("nav_msgs/msg/Odometry", "odom", _rows_odometry, _build_odometry),
    _spec("sensor_msgs/msg/Imu", "vehicle", _rows_imu, _build_imu),
    _spec("geometry_msgs/msg/TwistStamped", "twist", _rows_twist, _build_twist),
    _spec("geometry_msgs/msg/WrenchStamped", "force", _rows_wrench, _build_wrench),
    _spec("mavros_msgs/msg/ESCStatus", "vehicle", _rows_mavros_esc, _build_rpm),
    _spec("mavros_msgs/msg/ESCTelemetry", "vehicle", _rows_mavros_esc_telemetry, _build_rpm),
    _spec("mavros_msgs/msg/PositionTarget", "vehicle", _rows_position_target,
          _build_position_target),
    _spec("mavros_msgs/msg/AttitudeTarget", "vehicle", _rows_attitude_target,
          _build_attitude_target),
    _spec("mavros_msgs/msg/State", "vehicle", _rows_state, _build_state),
    _spec("px4_msgs/msg/VehicleOdometry", "vehicle", _rows_vehicle_odometry,
          _build_vehicle_odometry),
    _spec("px4_msgs/msg/VehicleAttitude", "vehicle", _rows_vehicle_attitude,
          _build_vehicle_attitude),
    _spec("px4_msgs/msg/VehicleLocalPosition", "vehicle", _rows_local_position,
          _build_local_position),
    _spec("px4_msgs/msg/TrajectorySetpoint", "vehicle", _rows_trajectory_setpoint,
          _build_trajectory_setpoint),
    _spec("px4_msgs/msg/VehicleAttitudeSetpoint", "vehicle", _rows_vehicle_attitude_setpoint,
          _build_vehicle_attitude_setpoint),
    _spec("px4_msgs/msg/ActuatorMotors", "vehicle", _rows_actuator_motors,
          _build_actuator_motors),
    _spec("px4_msgs/msg/ActuatorOutputs", "vehicle", _rows_actuator_outputs,
          _build_actuator_outputs),
    _spec("px4_msgs/msg/EscStatus", "vehicle", _rows_px4_esc, _build_px4_rpm),
    _spec("px4_msgs/msg/VehicleStatus", "vehicle", _rows_vehicle_status, _build_vehicle_status),
    _spec("px4_msgs/msg/VehicleLandDetected", "vehicle", _rows_land_detected, _build_nothing),
)}


def base_type(typename: str) -> str:
    """``pkg/msg/Type`` from ROS 1 ``pkg/Type`` or ROS 2 ``pkg/msg/Type`` names."""
    parts = typename.strip().split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return typename.strip()


_VERSION_SUFFIX = re.compile(r"V\d+$")


def spec_for(typename: str) -> MessageSpec | None:
    """The spec reading ``typename`` (ROS 1 or 2 spelling), or None.

    Versioned px4_msgs names (``px4_msgs/msg/VehicleOdometryV1``) use the unversioned spec;
    the fields are those of the definition stored in the bag.
    """
    name = base_type(typename)
    spec = SPECS.get(name)
    if spec is None and name.startswith("px4_msgs/"):
        spec = SPECS.get(_VERSION_SUFFIX.sub("", name))
    return spec


#: Topic segments that say what a topic carries rather than whose it is (skipped when naming).
GENERIC_SEGMENTS = frozenset({
    "pose", "poses", "pose_stamped", "odom", "odometry", "data", "wrench", "status", "state",
    "twist", "velocity", "imu", "transform", "tf", "out", "in", "local", "raw", "filtered",
    "vrpn_client_node", "vrpn_client", "mocap", "vicon", "optitrack", "natnet",
    "estimated_odometry", "estimated_transform", "raw_transform",
})


def topic_body_name(topic: str) -> str:
    """Body name derived from a topic: its last segment that is not generic.

    ``/vrpn_client_node/DuctAM/pose`` -> ``DuctAM``; ``/rig/wrench`` -> ``rig``;
    ``/husky_velocity_controller/odom`` -> ``husky_velocity_controller``; ``/odom`` -> ``odom``.
    """
    segs = [s for s in topic.split("/") if s]
    for seg in reversed(segs):
        if seg.lower() not in GENERIC_SEGMENTS:
            return seg
    return segs[-1] if segs else topic
