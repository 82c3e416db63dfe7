"""ULog setpoints: the position/velocity/acceleration reference and the attitude reference.

Field names changed across PX4 versions; both layouts are read:

* ``trajectory_setpoint`` / ``vehicle_local_position_setpoint``: new ``position[3]``,
  ``velocity[3]``, ``acceleration[3]``; old ``x, y, z``, ``vx, vy, vz`` and
  ``acc_x, acc_y, acc_z`` (or ``ax, ay, az``, or ``acceleration[3]``); ``yaw`` (rad, NED) and
  ``yawspeed`` (rad/s) in both. NaN means "not commanded" and stays NaN.
* ``vehicle_attitude_setpoint``: ``q_d[4]`` (w, x, y, z, FRD to NED) and ``thrust_body[3]``
  (normalized, FRD; old logs: a scalar ``thrust`` along -z FRD). Rows whose ``q_d`` is not valid
  fall back to ``roll_body, pitch_body, yaw_body`` (NED ZYX Euler) when those are finite.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ductam_logs.model.frames import euler_zyx_from_quat, quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind
from ductam_logs.parsers.ulog.motion import attitude_columns
from ductam_logs.parsers.ulog.topics import Built, TopicTable, ULogContext

__all__ = ["build_attitude_reference", "build_reference", "trial_yaw"]

FloatArray = npt.NDArray[np.float64]


def _triple(table: TopicTable, vector: str, *scalar_sets: tuple[str, str, str]) -> FloatArray:
    """(N, 3): ``vector[0..2]`` if logged, else the first complete set of scalars, else NaN."""
    if table.has_vector(vector, 3):
        return table.vector(vector, 3)
    for names in scalar_sets:
        found = table.scalars(names)
        if found is not None:
            return found
    return np.full((len(table), 3), np.nan)


def trial_yaw(ctx: ULogContext, yaw_src: FloatArray) -> FloatArray:
    """Source (NED) heading angles, rad, to trial-frame yaw (NaN stays NaN).

    With ``ned_flip`` this is ``-yaw``; with ``ned_to_enu`` it is ``pi/2 - yaw`` (wrapped).
    """
    out = np.full(yaw_src.shape, np.nan)
    ok = np.isfinite(yaw_src)
    if ok.any():
        half = 0.5 * yaw_src[ok]
        heading = np.zeros((half.size, 4))  # rotation about the source's z axis by yaw
        heading[:, 0], heading[:, 3] = np.cos(half), np.sin(half)
        out[ok] = euler_zyx_from_quat(ctx.conversion.quaternions(heading))[:, 2]
    return out


def _yaw_rate_sign(ctx: ULogContext) -> float:
    """How a source rate about world z maps onto trial world z (-1 for NED to z up)."""
    return float((ctx.conversion.world_matrix @ np.array([0.0, 0.0, 1.0]))[2])


def build_reference(ctx: ULogContext, table: TopicTable) -> Built:
    """A position/velocity/acceleration/yaw reference stream from either setpoint layout."""
    pos = _triple(table, "position", ("x", "y", "z"))
    vel = _triple(table, "velocity", ("vx", "vy", "vz"))
    acc = _triple(table, "acceleration", ("acc_x", "acc_y", "acc_z"), ("ax", "ay", "az"))
    conv = ctx.conversion
    cols: dict[str, FloatArray] = {}
    for names, vec in ((("x", "y", "z"), conv.positions(pos)),
                       (("vx", "vy", "vz"), conv.positions(vel)),
                       (("ax", "ay", "az"), conv.positions(acc))):
        for i, name in enumerate(names):
            cols[name] = vec[:, i]
    cols["yaw"] = trial_yaw(ctx, table.col("yaw"))
    cols["yaw_rate"] = _yaw_rate_sign(ctx) * table.col("yawspeed")
    return ctx.stream(StreamKind.REFERENCE, table.topic, table.timestamps_us(), cols)


def _q_setpoint(table: TopicTable) -> FloatArray:
    q = table.vector("q_d", 4)
    bad = ~np.all(np.isfinite(q), axis=1) | (np.linalg.norm(q, axis=1) < 1e-6)
    if table.has("q_d_valid"):
        bad |= table.raw("q_d_valid") == 0
    eul = table.scalars(("roll_body", "pitch_body", "yaw_body"))
    if eul is not None:
        use = bad & np.all(np.isfinite(eul), axis=1)
        if use.any():
            q[use] = quat_from_euler_zyx(eul[use, 0], eul[use, 1], eul[use, 2])
            bad &= ~use
    q[bad] = np.nan
    return q


def build_attitude_reference(ctx: ULogContext, table: TopicTable) -> Built:
    """``vehicle_attitude_setpoint`` to an attitude-reference stream (quaternion, Euler,
    normalized body thrust in FLU: rotors push along +z, ducts along +-x)."""
    cols, bad = attitude_columns(ctx, _q_setpoint(table))
    if table.has_vector("thrust_body", 3):
        thrust = table.vector("thrust_body", 3)
    else:
        thrust = np.zeros((len(table), 3))
        thrust[:, 2] = -table.col("thrust")
    flu = ctx.conversion.body_vectors(thrust)
    cols.update({"thrust_x": flu[:, 0], "thrust_y": flu[:, 1], "thrust_z": flu[:, 2]})
    built = ctx.stream(StreamKind.ATTITUDE_REFERENCE, table.topic, table.timestamps_us(), cols)
    if bad:
        built = built + Built.of_issue(ctx.issue(
            IssueKind.GAP, f"{table.topic}: {bad} of {len(table)} attitude setpoints have no "
            "valid quaternion (rows kept, NaN)", StreamKind.ATTITUDE_REFERENCE.value, bad))
    return built
