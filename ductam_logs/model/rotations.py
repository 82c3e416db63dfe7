"""Quaternion conversions, composition and slerp of :class:`scipy.spatial.transform.Rotation`,
in numpy, **bit for bit** the same numbers (``tests/test_model_rotations.py`` pins each against
scipy), without importing ``scipy.spatial`` (about 0.3-0.4 s of CPU: it imports
``scipy.sparse``, ``scipy.linalg`` and the k-d tree and hull code).

Each function repeats, element-wise and in the same order, the floating-point operations of
scipy's compiled rotation backend (normalisation ``q / sqrt(x^2 + y^2 + z^2 + w^2)``, the
matrix entries, the rotation-vector scale with its small-angle series below 1e-3 rad, the
Hamilton product). The transcendental functions (sin, cos, atan2) are the C library's, called
through :mod:`math` per element as scipy's C code calls them (numpy's vectorised ``np.sin`` may
differ in the last bit on some CPUs).

Quaternions here are scipy's internal order, scalar last: ``(x, y, z, w)``, shape (N, 4).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

__all__ = ["as_matrix", "as_rotvec", "compose", "from_quat_wxyz", "from_rotvec", "inv",
           "normalized", "slerp", "to_wxyz"]


def _libm(fn: Callable[[float], float], x: FloatArray) -> FloatArray:
    """``fn`` (math.sin, math.cos) of each element; NaN where ``x`` is not finite (C's value)."""
    out = np.full(x.shape, np.nan)
    ok = np.isfinite(x)
    vals = x[ok]
    out[ok] = np.fromiter(map(fn, vals.tolist()), dtype=np.float64, count=vals.size)
    return out


def _atan2(y: FloatArray, x: FloatArray) -> FloatArray:
    return np.fromiter(map(math.atan2, y.tolist(), x.tolist()), dtype=np.float64, count=y.size)


def normalized(q_xyzw: npt.ArrayLike) -> FloatArray:
    """Unit quaternions (N, 4); ValueError if a row's norm is zero or NaN (as scipy)."""
    q = np.array(q_xyzw, dtype=np.float64).reshape(-1, 4)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.all(norm != 0) or np.isnan(norm).any():
        raise ValueError("Found zero norm quaternions in `quat`.")
    return np.asarray(q / norm[:, None], dtype=np.float64)


def from_quat_wxyz(q_wxyz: npt.ArrayLike) -> FloatArray:
    """``Rotation.from_quat(q, scalar_first=True)``: (x, y, z, w) unit quaternions."""
    q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
    return normalized(np.roll(q, -1, axis=1))


def to_wxyz(q_xyzw: FloatArray) -> FloatArray:
    """``as_quat(scalar_first=True)`` (no canonical sign)."""
    return np.asarray(np.roll(q_xyzw, 1, axis=1), dtype=np.float64)


def as_matrix(q_xyzw: FloatArray) -> FloatArray:
    """Rotation matrices (N, 3, 3) of unit quaternions."""
    x, y, z, w = q_xyzw[:, 0], q_xyzw[:, 1], q_xyzw[:, 2], q_xyzw[:, 3]
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    m = np.empty((q_xyzw.shape[0], 3, 3))
    m[:, 0, 0] = x2 - y2 - z2 + w2
    m[:, 1, 0] = 2 * (xy + zw)
    m[:, 2, 0] = 2 * (xz - yw)
    m[:, 0, 1] = 2 * (xy - zw)
    m[:, 1, 1] = - x2 + y2 - z2 + w2
    m[:, 2, 1] = 2 * (yz + xw)
    m[:, 0, 2] = 2 * (xz + yw)
    m[:, 1, 2] = 2 * (yz - xw)
    m[:, 2, 2] = - x2 - y2 + z2 + w2
    return m


def from_rotvec(rotvec: npt.ArrayLike) -> FloatArray:
    """Quaternions (N, 4) of rotation vectors (axis * angle, rad), (N, 3); not re-normalised."""
    rv = np.asarray(rotvec, dtype=np.float64).reshape(-1, 3)
    x, y, z = rv[:, 0], rv[:, 1], rv[:, 2]
    angle = np.sqrt(x * x + y * y + z * z)
    small = angle <= 1e-3
    angle2 = angle * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        large = _libm(math.sin, angle / 2) / angle
        scale = np.where(small, 0.5 - angle2 / 48 + angle2 * angle2 / 3840, large)
    q = np.empty((rv.shape[0], 4))
    q[:, 0] = scale * x
    q[:, 1] = scale * y
    q[:, 2] = scale * z
    q[:, 3] = _libm(math.cos, angle / 2)
    return q


def as_rotvec(q_xyzw: FloatArray) -> FloatArray:
    """Rotation vectors (N, 3) of unit quaternions (angle in [0, pi])."""
    x, y, z, w = q_xyzw[:, 0], q_xyzw[:, 1], q_xyzw[:, 2], q_xyzw[:, 3]
    flip = ((w < 0) | ((w == 0) & (x < 0)) | ((w == 0) & (x == 0) & (y < 0))
            | ((w == 0) & (x == 0) & (y == 0) & (z < 0)))
    q = np.where(flip[:, None], q_xyzw * -1.0, q_xyzw)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    angle = 2 * _atan2(np.sqrt(x * x + y * y + z * z), w)
    small = angle <= 1e-3
    angle2 = angle * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        large = angle / _libm(math.sin, angle / 2)
        scale = np.where(small, 2 + angle2 / 12 + 7 * angle2 * angle2 / 2880, large)
    return np.stack([scale * x, scale * y, scale * z], axis=1)


def inv(q_xyzw: FloatArray) -> FloatArray:
    """Inverse rotations (the vector part negated)."""
    out = np.array(q_xyzw, dtype=np.float64)
    out[:, :3] *= -1.0
    return out


def compose(p: FloatArray, q: FloatArray) -> FloatArray:
    """``p * q`` (apply ``q`` first), (N, 4) or one row broadcast against N; normalised."""
    p0, p1, p2, p3 = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
    q0, q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    c0 = p1 * q2 - p2 * q1
    c1 = p2 * q0 - p0 * q2
    c2 = p0 * q1 - p1 * q0
    n = max(p.shape[0], q.shape[0])
    r = np.empty((n, 4))
    r[:, 0] = p3 * q0 + q3 * p0 + c0
    r[:, 1] = p3 * q1 + q3 * p1 + c1
    r[:, 2] = p3 * q2 + q3 * p2 + c2
    r[:, 3] = p3 * q3 - p0 * q0 - p1 * q1 - p2 * q2
    return normalized(r)


def slerp(times: FloatArray, rotations: FloatArray, t_query: FloatArray) -> FloatArray:
    """``Slerp(times, Rotation)(t_query)``: (M, 4) unit quaternions; ``times`` strictly
    increasing, ``t_query`` within them (ValueError otherwise, as scipy)."""
    tt = np.asarray(times, dtype=np.float64)
    if tt.ndim != 1 or tt.shape[0] != rotations.shape[0] or tt.shape[0] < 2:
        raise ValueError("slerp needs at least 2 rotations, one time each")
    delta = np.diff(tt)
    if np.any(delta <= 0):
        raise ValueError("Times must be in strictly increasing order.")
    start = rotations[:-1]
    rotvecs = as_rotvec(compose(inv(start), rotations[1:]))
    tq = np.atleast_1d(np.asarray(t_query, dtype=np.float64))
    ind = np.searchsorted(tt, tq) - 1
    ind[tq == tt[0]] = 0
    if np.any((ind < 0) | (ind > start.shape[0] - 1)):
        raise ValueError(f"Interpolation times must be within the range [{tt[0]}, {tt[-1]}], "
                         "both inclusive.")
    alpha = (tq - tt[ind]) / delta[ind]
    return compose(start[ind], from_rotvec(rotvecs[ind] * alpha[:, None]))
