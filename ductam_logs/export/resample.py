"""The exporters' one resampling rule (CSV time axis, attitude at the position times).

Rule: a value at a query time is interpolated between the two valid (finite) samples around it:
linearly for plain columns, by the shorter arc for angles (Euler angles and yaw, rad, wrapped
back to (-pi, pi]), by slerp for quaternions. There is no value (NaN, an empty CSV cell)

* before the first or after the last valid sample (no extrapolation), and
* strictly between two valid samples more than ``max_gap_s`` apart (no bridging of gaps;
  a query exactly at a sample time keeps that sample).

No anti-alias filter is applied: downsampling is point sampling of the interpolant.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation, Slerp

__all__ = ["interp_angle", "interp_gapped", "slerp_gapped", "valid_mask"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def valid_mask(t_query: FloatArray, t: FloatArray, max_gap_s: float) -> BoolArray:
    """Queries that have a value under the rule, for samples at (sorted, finite) ``t``."""
    if t.size == 0:
        return np.zeros(t_query.size, dtype=bool)
    if t.size == 1:
        return np.asarray(t_query == t[0])
    inside = (t_query >= t[0]) & (t_query <= t[-1])
    idx = np.clip(np.searchsorted(t, t_query, side="left"), 1, t.size - 1)
    at_sample = t[idx] == t_query
    at_sample |= t[idx - 1] == t_query
    short = (t[idx] - t[idx - 1]) <= max_gap_s
    return np.asarray(inside & (short | at_sample))


def _finite(t: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
    ok = np.isfinite(t) & np.isfinite(v.reshape(v.shape[0], -1)).all(axis=1)
    t, v = t[ok], v[ok]
    if t.size > 1 and not bool((t[1:] > t[:-1]).all()):
        keep = np.append(t[1:] > t[:-1], True)   # equal stamps: the last one counts
        t, v = t[keep], v[keep]
    return t, v


def interp_gapped(t_query: FloatArray, t: FloatArray, v: FloatArray,
                  max_gap_s: float) -> FloatArray:
    """Linear interpolation of one column ``v`` sampled at ``t`` (same unit out)."""
    tt, vv = _finite(t, v)
    out = np.full(t_query.size, np.nan)
    ok = valid_mask(t_query, tt, max_gap_s)
    if ok.any():
        out[ok] = np.interp(t_query[ok], tt, vv)
    return out


def interp_angle(t_query: FloatArray, t: FloatArray, v: FloatArray,
                 max_gap_s: float) -> FloatArray:
    """Interpolation of an angle (rad) along the shorter arc; result in (-pi, pi]."""
    tt, vv = _finite(t, v)
    out = np.full(t_query.size, np.nan)
    ok = valid_mask(t_query, tt, max_gap_s)
    if ok.any():
        u = np.interp(t_query[ok], tt, np.unwrap(vv))
        out[ok] = np.pi - np.mod(np.pi - u, 2.0 * np.pi)
    return out


def slerp_gapped(t_query: FloatArray, t: FloatArray, q_wxyz: FloatArray,
                 max_gap_s: float) -> FloatArray:
    """Slerp of (w, x, y, z) quaternions onto ``t_query``; (M, 4), NaN rows without a value.

    At a sample time the sample itself is returned (normalized, its sign kept).
    """
    q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
    norm = np.linalg.norm(np.nan_to_num(q), axis=1)
    tt, qq = _finite(t[norm > 1e-9], q[norm > 1e-9])
    out = np.full((t_query.size, 4), np.nan)
    ok = valid_mask(t_query, tt, max_gap_s)
    if not ok.any():
        return out
    qq = qq / np.linalg.norm(qq, axis=1, keepdims=True)
    if tt.size == 1:
        out[ok] = qq[0]
        return out
    tq = t_query[ok]
    res = Slerp(tt, Rotation.from_quat(qq, scalar_first=True))(tq).as_quat(scalar_first=True)
    # keep the source's sign convention: pick the sign closer to the previous sample's
    prev = qq[np.clip(np.searchsorted(tt, tq, side="right") - 1, 0, tt.size - 1)]
    flip = np.sum(res * prev, axis=1) < 0.0
    res[flip] *= -1.0
    exact = np.searchsorted(tt, tq, side="left")
    hit = (exact < tt.size) & (tt[np.clip(exact, 0, tt.size - 1)] == tq)
    res[hit] = qq[exact[hit]]
    out[ok] = res
    return out
