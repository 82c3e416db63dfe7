"""Frame conventions and rotation helpers.

The trial model has one convention, the paper's:

* world frame ``W``: right-handed, **z up** (x and y horizontal);
* body frame ``B``: **FLU** (x forward along the ducted fans, y left, z up);
* quaternions are **(w, x, y, z)**, Hamilton, active body-to-world (``p_W = R(q) p_B``);
* Euler angles are **ZYX** (yaw psi about z_W, then pitch theta about the new y, then roll phi
  about x_B), in radians. Positive pitch tilts the thrust axis z_B forward (nose down), so a
  quadrotor needs positive pitch to push forward, as in the paper (54.3 deg push, -24.0 deg pull).

Sources bring other conventions. A :class:`FrameConvention` names how a source's world and body
axes map onto ours; :func:`conversion_for` gives the two constant matrices, and
``R_W_B = C_world @ R_src @ C_body.T``, ``p_W = C_world @ p_src``. Conversions are explicit: the
manifest (``frame = "ned_flip"``) or the parser options choose them, never a guess.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from ductam_logs.model import rotations

__all__ = [
    "ATTITUDE_COLUMNS",
    "FrameConvention",
    "FrameConversion",
    "attitude_columns",
    "conversion_for",
    "euler_zyx_from_quat",
    "matrix_from_quat",
    "normalize_quat",
    "quat_from_euler_xyz",
    "quat_from_euler_zyx",
    "quat_from_matrix",
    "quat_from_rotvec",
]

FloatArray = npt.NDArray[np.float64]


class FrameConvention(StrEnum):
    """How a source's axes relate to the trial's z-up world / FLU body."""

    #: Already z-up world and FLU body (ROS ENU/FLU, Vicon, the simulator).
    ENU = "enu"
    #: PX4 NED/FRD, mapped with the common mocap "flip": (x, y, z) -> (x, -y, -z). World x stays
    #: the mocap/PX4 x axis; used when the mocap feeds PX4 its x axis as "north".
    NED_FLIP = "ned_flip"
    #: PX4 NED/FRD to ROS ENU by the axis swap (x, y, z) -> (y, x, -z) (as mavros does).
    NED_TO_ENU = "ned_to_enu"
    #: OptiTrack Motive's Y-up world (and rigid-body axes): (x, y, z) -> (x, -z, y).
    Y_UP = "y_up"


_FLIP = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
_SWAP = ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0))
_YUP = ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))
_EYE = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True)
class FrameConversion:
    """Constant axis maps of one convention.

    Attributes:
        convention: the convention these matrices implement.
        world: ``C_world``, 3x3, maps source world coordinates to trial world (z up).
        body: ``C_body``, 3x3, maps source body coordinates to trial body (FLU).
    """

    convention: FrameConvention
    world: Matrix3
    body: Matrix3

    @property
    def world_matrix(self) -> FloatArray:
        return np.array(self.world, dtype=np.float64)

    @property
    def body_matrix(self) -> FloatArray:
        return np.array(self.body, dtype=np.float64)

    def positions(self, xyz: npt.ArrayLike) -> FloatArray:
        """World-frame vectors (N, 3) in source axes to trial world axes (same units).

        A NaN component stays in its own output component (no ``0 * NaN`` spreading).
        """
        return _apply_axes(self.world, xyz)

    def body_vectors(self, xyz: npt.ArrayLike) -> FloatArray:
        """Body-frame vectors (N, 3), e.g. angular velocity or specific force, to FLU."""
        return _apply_axes(self.body, xyz)

    def quaternions(self, q_wxyz: npt.ArrayLike) -> FloatArray:
        """Source body-to-world quaternions (N, 4; w, x, y, z) to trial ones, unit length.

        Rows with a NaN stay NaN. The sign of each output quaternion follows the input's.
        """
        q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
        out = np.full_like(q, np.nan)
        norm = np.linalg.norm(q, axis=1)
        ok = np.all(np.isfinite(q), axis=1) & (norm > 1e-9)
        if not ok.any():
            return out
        # R_W_B = C_world R C_body^T as quaternions: q_world * q * conj(q_body) (both C are
        # proper rotations); ~10x faster than the round trip through matrices, same result.
        q_world = _quat_of_axes(self.world)
        q_body_conj = _quat_of_axes(self.body) * np.array([1.0, -1.0, -1.0, -1.0])
        unit = q[ok] / norm[ok, None]
        out[ok] = _canonical(_quat_product(_quat_product(q_world, unit), q_body_conj))
        return out


def _quat_of_axes(m: Matrix3) -> FloatArray:
    """(w, x, y, z) of one proper rotation matrix (Shepperd's method; sign arbitrary)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    return np.array(q, dtype=np.float64)


def _quat_product(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """Hamilton products of (w, x, y, z) quaternions, (N, 4) or (4,), broadcast."""
    a_arr, b_arr = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    w1, x1, y1, z1 = (a_arr[..., i] for i in range(4))
    w2, x2, y2, z2 = (b_arr[..., i] for i in range(4))
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def _canonical(q: FloatArray) -> FloatArray:
    """Unit quaternions with scipy's canonical sign: w > 0, or the first non-zero of x, y, z
    positive when w == 0."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    lead = np.where(q[:, 0] != 0.0, q[:, 0],
                    np.where(q[:, 1] != 0.0, q[:, 1], np.where(q[:, 2] != 0.0, q[:, 2], q[:, 3])))
    return q * np.where(lead < 0.0, -1.0, 1.0)[:, None]


def _apply_axes(matrix: Matrix3, xyz: npt.ArrayLike) -> FloatArray:
    """``xyz @ matrix.T`` using only the non-zero entries, so NaN does not leak across axes."""
    v = np.asarray(xyz, dtype=np.float64)
    out = np.zeros(v.shape, dtype=np.float64)
    for i, row in enumerate(matrix):
        for j, c in enumerate(row):
            if c != 0.0:
                out[..., i] += c * v[..., j]
    return out


def conversion_for(convention: FrameConvention | str) -> FrameConversion:
    """The axis maps of ``convention`` (a :class:`FrameConvention` or its string value)."""
    conv = FrameConvention(convention)
    if conv is FrameConvention.ENU:
        return FrameConversion(conv, _EYE, _EYE)
    if conv is FrameConvention.NED_FLIP:
        return FrameConversion(conv, _FLIP, _FLIP)
    if conv is FrameConvention.NED_TO_ENU:
        return FrameConversion(conv, _SWAP, _FLIP)
    return FrameConversion(conv, _YUP, _YUP)


def normalize_quat(q_wxyz: npt.ArrayLike) -> FloatArray:
    """Unit quaternions (N, 4), NaN rows kept NaN, zero-norm rows set to NaN."""
    q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = q / norm
    out[~np.isfinite(norm[:, 0]) | (norm[:, 0] < 1e-12)] = np.nan
    return out


def _valid(q: FloatArray) -> npt.NDArray[np.bool_]:
    return np.all(np.isfinite(q), axis=1) & (np.linalg.norm(q, axis=1) > 1e-12)


def matrix_from_quat(q_wxyz: npt.ArrayLike) -> FloatArray:
    """Rotation matrices (N, 3, 3) from (w, x, y, z) quaternions (need not be unit)."""
    return rotations.as_matrix(rotations.from_quat_wxyz(q_wxyz))


def quat_from_matrix(rot: npt.ArrayLike) -> FloatArray:
    """(w, x, y, z) unit quaternions with w >= 0 from rotation matrices (N, 3, 3)."""
    from scipy.spatial.transform import Rotation  # imported when used (~0.3 s)
    r = np.asarray(rot, dtype=np.float64).reshape(-1, 3, 3)
    q = np.asarray(Rotation.from_matrix(r).as_quat(scalar_first=True, canonical=True))
    return q.astype(np.float64)


def euler_zyx_from_quat(q_wxyz: npt.ArrayLike) -> FloatArray:
    """(N, 3) roll, pitch, yaw in rad (ZYX intrinsic) from (w, x, y, z); NaN rows stay NaN."""
    q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
    out = np.full((q.shape[0], 3), np.nan)
    ok = _valid(q)
    if not ok.any():
        return out
    # closed form (~10x faster than scipy's as_euler); rows within ~0.8 deg of the gimbal
    # lock (|sin pitch| > 0.9999), where asin loses digits, are left to scipy
    u = q[ok] / np.linalg.norm(q[ok], axis=1, keepdims=True)
    w, x, y, z = u[:, 0], u[:, 1], u[:, 2], u[:, 3]
    sin_pitch = 2.0 * (w * y - z * x)
    rpy = np.column_stack([
        np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        np.arcsin(np.clip(sin_pitch, -1.0, 1.0)),
        np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
    ])
    near_lock = np.abs(sin_pitch) > 0.9999
    if near_lock.any():
        from scipy.spatial.transform import Rotation  # imported when used (~0.3 s)

        ypr = Rotation.from_quat(u[near_lock], scalar_first=True).as_euler("ZYX")
        rpy[near_lock] = ypr[:, ::-1]
    out[ok] = rpy
    return out


def quat_from_euler_zyx(
    roll: npt.ArrayLike, pitch: npt.ArrayLike, yaw: npt.ArrayLike
) -> FloatArray:
    """(w, x, y, z) from ZYX Euler angles in rad (arrays broadcast to N)."""
    from scipy.spatial.transform import Rotation  # imported when used (~0.3 s)
    r, p, y = np.broadcast_arrays(
        np.asarray(roll, np.float64), np.asarray(pitch, np.float64), np.asarray(yaw, np.float64)
    )
    ypr = np.stack([y.ravel(), p.ravel(), r.ravel()], axis=1)
    return np.asarray(Rotation.from_euler("ZYX", ypr).as_quat(scalar_first=True), np.float64)


def quat_from_rotvec(rotvec: npt.ArrayLike) -> FloatArray:
    """(w, x, y, z) from rotation vectors (helical angles; axis * angle, rad), (N, 3)."""
    rv = np.asarray(rotvec, dtype=np.float64).reshape(-1, 3)
    out = np.full((rv.shape[0], 4), np.nan)
    ok = np.all(np.isfinite(rv), axis=1)
    if ok.any():
        out[ok] = rotations.to_wxyz(rotations.from_rotvec(rv[ok]))
    return out


def quat_from_euler_xyz(angles: npt.ArrayLike) -> FloatArray:
    """(w, x, y, z) from Vicon's Euler XYZ angles (rad, (N, 3); rotation R = Rx Ry Rz)."""
    from scipy.spatial.transform import Rotation  # imported when used (~0.3 s)
    a = np.asarray(angles, dtype=np.float64).reshape(-1, 3)
    out = np.full((a.shape[0], 4), np.nan)
    ok = np.all(np.isfinite(a), axis=1)
    if ok.any():
        out[ok] = Rotation.from_euler("XYZ", a[ok]).as_quat(scalar_first=True)
    return out


#: The attitude columns of ``attitude`` and ``attitude_reference`` streams, in schema order.
ATTITUDE_COLUMNS = ("qw", "qx", "qy", "qz", "roll", "pitch", "yaw")


def attitude_columns(q_wxyz: npt.ArrayLike,
                     euler_rpy: npt.ArrayLike | None = None) -> dict[str, FloatArray]:
    """The attitude columns (:data:`ATTITUDE_COLUMNS`) from (N, 4) trial-frame (w, x, y, z)
    quaternions: the quaternion as given, and ZYX roll, pitch, yaw (rad) from
    :func:`euler_zyx_from_quat`, or ``euler_rpy`` (N, 3) when the caller has exact angles (the
    simulator, from its rotation matrices). NaN rows stay NaN.

    The one place that builds these columns: every parser and writer of attitude uses it.
    """
    q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
    eul = (euler_zyx_from_quat(q) if euler_rpy is None
           else np.asarray(euler_rpy, dtype=np.float64).reshape(-1, 3))
    if eul.shape[0] != q.shape[0]:
        raise ValueError(f"{q.shape[0]} quaternions but {eul.shape[0]} Euler rows")
    return {"qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3],
            "roll": eul[:, 0], "pitch": eul[:, 1], "yaw": eul[:, 2]}
