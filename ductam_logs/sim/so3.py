"""Plain-numpy rotation helpers vectorized over runs, for the simulator's inner loop.

Everything here works on stacked arrays: vectors ``(n, 3)``, rotation matrices ``(n, 3, 3)``
(body to world, columns are the body axes in world coordinates), quaternions ``(n, 4)`` as
(w, x, y, z). No scipy ``Rotation`` objects and no Python loops over runs: these run at every
physics step. Products are written out component by component (not BLAS), so one row gives
bit-identical results whether it is computed alone or inside a batch.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

def index_table(values: object) -> npt.NDArray[np.intp]:
    """A read-only integer array: a module-level index table of the physics loop (a constant:
    nobody can change it in place)."""
    arr = np.array(values, dtype=np.intp)
    arr.setflags(write=False)
    return arr


def sign_table(values: object) -> FloatArray:
    """A read-only float64 array: a module-level constant of the physics loop (sign tables,
    unit axes)."""
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)
    return arr


#: Above this many rows the element-by-element forms are used (the same arithmetic); at or
#: below it the block forms, which make fewer numpy calls (call overhead dominates small n).
WIDE = 32

__all__ = [
    "cross",
    "dot",
    "euler_zyx",
    "expm_so3",
    "hat",
    "index_table",
    "mat_t_vec",
    "matvec",
    "mul_rot",
    "mul_rot_t",
    "normalize",
    "orthonormalize",
    "quat_from_rot",
    "rot_from_quat",
    "rot_z",
    "sign_table",
    "vee",
]


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot product of (n, 3) arrays -> (n,)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of (n, 3) arrays (written out: np.cross is slow on small arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def normalize(a: FloatArray) -> FloatArray:
    """Rows of ``a`` scaled to unit length (rows of zeros stay zero)."""
    norm = np.sqrt(dot(a, a))
    return a / np.maximum(norm, 1e-12)[:, None]


def matvec(rot: FloatArray, v: FloatArray) -> FloatArray:
    """``rot @ v`` row-wise: (n, 3, 3) x (n, 3) -> (n, 3), summed left to right."""
    if rot.shape[0] > WIDE:  # column by column (the same sums; fewer temporaries for big n)
        return (rot[:, :, 0] * v[:, 0:1] + rot[:, :, 1] * v[:, 1:2]) + rot[:, :, 2] * v[:, 2:3]
    prod = rot * v[:, None, :]  # prod[:, i, j] = rot_ij v_j
    return (prod[:, :, 0] + prod[:, :, 1]) + prod[:, :, 2]


def mat_t_vec(rot: FloatArray, v: FloatArray) -> FloatArray:
    """``rot.T @ v`` row-wise: (n, 3, 3) x (n, 3) -> (n, 3), summed left to right."""
    if rot.shape[0] > WIDE:
        return (rot[:, 0, :] * v[:, 0:1] + rot[:, 1, :] * v[:, 1:2]) + rot[:, 2, :] * v[:, 2:3]
    prod = rot * v[:, :, None]  # prod[:, i, j] = rot_ij v_i
    return (prod[:, 0, :] + prod[:, 1, :]) + prod[:, 2, :]


def mul_rot(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a @ b`` for stacks of 3x3 matrices (numpy's stacked matmul: one 3x3 product per row,
    the same arithmetic whatever the stack size)."""
    return np.matmul(a, b)


def mul_rot_t(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a.T @ b`` for stacks of 3x3 matrices."""
    return np.matmul(a.transpose(0, 2, 1), b)


def hat(v: FloatArray) -> FloatArray:
    """Skew-symmetric matrices (n, 3, 3) with ``hat(v) @ u == cross(v, u)``."""
    n = v.shape[0]
    out = np.zeros((n, 3, 3))
    out[:, 0, 1] = -v[:, 2]
    out[:, 0, 2] = v[:, 1]
    out[:, 1, 0] = v[:, 2]
    out[:, 1, 2] = -v[:, 0]
    out[:, 2, 0] = -v[:, 1]
    out[:, 2, 1] = v[:, 0]
    return out


def vee(m: FloatArray) -> FloatArray:
    """Inverse of :func:`hat` applied to the skew part: (n, 3, 3) -> (n, 3)."""
    flat = m.reshape(m.shape[0], 9)  # [m21 - m12, m02 - m20, m10 - m01] / 2
    return (flat.take(_VEE_PLUS, axis=1) - flat.take(_VEE_MINUS, axis=1)) * 0.5


_VEE_PLUS = index_table([7, 2, 3])
_VEE_MINUS = index_table([5, 6, 1])


def expm_so3(phi: FloatArray) -> FloatArray:
    """Rotation matrices ``exp(hat(phi))`` (Rodrigues) for rotation vectors (n, 3), rad.

    ``R = I + a K + b K^2`` with ``a = sin(t)/t``, ``b = (1 - cos(t))/t^2``, written out per
    element (K^2 = phi phi^T - t^2 I): diagonal ``1 - b (y^2 + z^2)`` etc., off-diagonal
    ``(b x) y -+ a z`` etc. (computed as three columns each, then put in place).
    """
    sq = phi * phi  # x^2, y^2, z^2
    theta2 = (sq[:, 0] + sq[:, 1]) + sq[:, 2]
    small = theta2 < 1e-8
    n_small = np.count_nonzero(small)  # (cheaper than .all() / .any() on small arrays)
    if n_small == small.shape[0]:  # Taylor series, exact to double precision below 1e-4 rad
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    elif n_small == 0:  # the usual case: the general branch alone (same values)
        theta = np.sqrt(theta2)
        a = np.sin(theta) / theta
        b = (1.0 - np.cos(theta)) / (theta * theta)
    else:
        theta = np.sqrt(theta2)
        safe = np.where(small, 1.0, theta)
        a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
        b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    if phi.shape[0] > WIDE:
        return _expm_place(phi, sq, a, b)
    b1 = b[:, None]
    diag = 1.0 - b1 * (sq.take(_PAIR_A, axis=1) + sq.take(_PAIR_B, axis=1))
    prod = (b1 * phi).take(_B_ROW, axis=1) * phi.take(_B_COL, axis=1)  # bxy, bxz, byz
    opp = (a[:, None] * phi).take(_A_OPP, axis=1)  # az, ay, ax
    cols = np.concatenate([diag, prod + opp, prod - opp], axis=1)
    return cols.take(_EXPM_PLACE, axis=1).reshape(phi.shape[0], 3, 3)


def _expm_place(phi: FloatArray, sq: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """The elements of :func:`expm_so3` written one by one (for many rows)."""
    x, y, z = phi[:, 0], phi[:, 1], phi[:, 2]
    xx, yy, zz = sq[:, 0], sq[:, 1], sq[:, 2]
    out = np.empty((phi.shape[0], 3, 3))
    bx, by = b * x, b * y
    ax, ay, az = a * x, a * y, a * z
    out[:, 0, 0] = 1.0 - b * (yy + zz)
    out[:, 1, 1] = 1.0 - b * (xx + zz)
    out[:, 2, 2] = 1.0 - b * (xx + yy)
    out[:, 0, 1] = bx * y - az
    out[:, 1, 0] = bx * y + az
    out[:, 0, 2] = bx * z + ay
    out[:, 2, 0] = bx * z - ay
    out[:, 1, 2] = by * z - ax
    out[:, 2, 1] = by * z + ax
    return out


_PAIR_A = index_table([1, 0, 0])  # diagonal i: the squares of the other two components
_PAIR_B = index_table([2, 2, 1])
_B_ROW = index_table([0, 0, 1])  # (b x) y, (b x) z, (b y) z
_B_COL = index_table([1, 2, 2])
_A_OPP = index_table([2, 1, 0])  # a z, a y, a x
#: element p of the row-major 3x3 takes column _EXPM_PLACE[p] of
#: [d0, d1, d2, bxy + az, bxz + ay, byz + ax, bxy - az, bxz - ay, byz - ax]
_EXPM_PLACE = index_table([0, 6, 4, 3, 1, 8, 7, 5, 2])


def orthonormalize(rot: FloatArray) -> FloatArray:
    """One Newton step of the polar decomposition, ``1.5 R - 0.5 R R^T R`` (removes the
    drift of repeated products; exact for rotations)."""
    rrt = mul_rot(rot, rot.transpose(0, 2, 1))
    return 1.5 * rot - 0.5 * mul_rot(rrt, rot)


def rot_z(yaw: FloatArray) -> FloatArray:
    """Rotations about world z by ``yaw`` (n,), rad -> (n, 3, 3)."""
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((yaw.shape[0], 3, 3))
    out[:, 0, 0] = c
    out[:, 0, 1] = -s
    out[:, 1, 0] = s
    out[:, 1, 1] = c
    out[:, 2, 2] = 1.0
    return out


def euler_zyx(rot: FloatArray) -> FloatArray:
    """(n, 3) roll, pitch, yaw (ZYX, rad) from body-to-world matrices (+pitch = nose down)."""
    pitch = np.arcsin(np.clip(-rot[:, 2, 0], -1.0, 1.0))
    roll = np.arctan2(rot[:, 2, 1], rot[:, 2, 2])
    yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    return np.stack([roll, pitch, yaw], axis=1)


def quat_from_rot(rot: FloatArray) -> FloatArray:
    """(w, x, y, z) unit quaternions with w >= 0 from rotation matrices (n, 3, 3).

    Shepperd's method: picks the numerically largest of the four candidates per row.
    """
    m = rot
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cand = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    pick = np.argmax(cand, axis=1)
    q = np.empty((m.shape[0], 4))
    for case in range(4):
        sel = pick == case
        if not sel.any():
            continue
        r = m[sel]
        if case == 0:
            s = np.sqrt(1.0 + r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]) * 2.0
            q[sel] = np.stack([0.25 * s, (r[:, 2, 1] - r[:, 1, 2]) / s,
                               (r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 1, 0] - r[:, 0, 1]) / s], 1)
        elif case == 1:
            s = np.sqrt(1.0 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2]) * 2.0
            q[sel] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, 0.25 * s,
                               (r[:, 0, 1] + r[:, 1, 0]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s], 1)
        elif case == 2:
            s = np.sqrt(1.0 + r[:, 1, 1] - r[:, 0, 0] - r[:, 2, 2]) * 2.0
            q[sel] = np.stack([(r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 0, 1] + r[:, 1, 0]) / s,
                               0.25 * s, (r[:, 1, 2] + r[:, 2, 1]) / s], 1)
        else:
            s = np.sqrt(1.0 + r[:, 2, 2] - r[:, 0, 0] - r[:, 1, 1]) * 2.0
            q[sel] = np.stack([(r[:, 1, 0] - r[:, 0, 1]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s,
                               (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s], 1)
    q /= np.sqrt(np.sum(q * q, axis=1, keepdims=True))
    q[q[:, 0] < 0] *= -1.0
    return q


def rot_from_quat(q: FloatArray) -> FloatArray:
    """Rotation matrices (n, 3, 3) from (w, x, y, z) quaternions (normalized first)."""
    q = q / np.sqrt(np.sum(q * q, axis=1, keepdims=True))
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    out = np.empty((q.shape[0], 3, 3))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - w * z)
    out[:, 0, 2] = 2 * (x * z + w * y)
    out[:, 1, 0] = 2 * (x * y + w * z)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - w * x)
    out[:, 2, 0] = 2 * (x * z - w * y)
    out[:, 2, 1] = 2 * (y * z + w * x)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return out

