"""Explicit interpolation helpers (no silent extrapolation).

The metrics compare streams sampled at different times. The rule is always the same: the
*measured* stream keeps its own samples and the other stream (the reference, the attitude for a
rotation, ...) is interpolated at the measured times. Query times outside the interpolated stream's
span, or inside a gap longer than ``max_gap_s``, get NaN, and the caller counts them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.spatial.transform import Rotation, Slerp

__all__ = [
    "interp_columns",
    "interp_linear",
    "slerp_quat",
    "uniform_grid",
]

FloatArray = npt.NDArray[np.float64]


def _clean(t: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray]:
    ok = np.isfinite(t) & np.all(np.isfinite(values.reshape(values.shape[0], -1)), axis=1)
    t, values = t[ok], values[ok]
    if t.size > 1 and np.any(np.diff(t) <= 0):
        # equal stamps: keep the last sample of each time (stable sort keeps order)
        order = np.argsort(t, kind="stable")
        t, values = t[order], values[order]
        keep = np.append(np.diff(t) > 0, True)
        t, values = t[keep], values[keep]
    return t, values


def interp_linear(
    t_query: npt.ArrayLike,
    t: npt.ArrayLike,
    values: npt.ArrayLike,
    max_gap_s: float | None = None,
) -> FloatArray:
    """Linear interpolation of ``values`` (N,) or (N, k) sampled at ``t`` onto ``t_query`` (M,).

    Rows of ``values`` with a NaN are skipped. Queries outside ``[t[0], t[-1]]`` are NaN; so are
    queries whose bracketing samples are more than ``max_gap_s`` apart (when given).

    Returns:
        (M,) or (M, k) float64 array, same units as ``values``.
    """
    tq = np.asarray(t_query, dtype=np.float64).ravel()
    tt = np.asarray(t, dtype=np.float64).ravel()
    vv = np.asarray(values, dtype=np.float64)
    one_d = vv.ndim == 1
    v2 = vv.reshape(vv.shape[0], -1)
    tt, v2 = _clean(tt, v2)
    out = np.full((tq.size, v2.shape[1]), np.nan)
    if tt.size == 0:
        return out[:, 0] if one_d else out
    if tt.size == 1:
        hit = tq == tt[0]
        out[hit] = v2[0]
        return out[:, 0] if one_d else out
    idx = np.searchsorted(tt, tq, side="right")
    inside = (tq >= tt[0]) & (tq <= tt[-1])
    i1 = np.clip(idx, 1, tt.size - 1)
    i0 = i1 - 1
    dt = tt[i1] - tt[i0]
    w = (tq - tt[i0]) / dt
    res = v2[i0] * (1.0 - w)[:, None] + v2[i1] * w[:, None]
    if max_gap_s is not None:
        inside &= dt <= max_gap_s
    out[inside] = res[inside]
    return out[:, 0] if one_d else out


def interp_columns(
    frame: pd.DataFrame,
    t_query: npt.ArrayLike,
    columns: Sequence[str],
    max_gap_s: float | None = None,
) -> FloatArray:
    """:func:`interp_linear` of some columns of a stream frame; (M, len(columns))."""
    values = frame.loc[:, list(columns)].to_numpy(dtype=np.float64)
    return np.asarray(
        interp_linear(t_query, frame["t"].to_numpy(dtype=np.float64), values, max_gap_s)
    ).reshape(-1, len(columns))


def slerp_quat(
    t_query: npt.ArrayLike,
    t: npt.ArrayLike,
    q_wxyz: npt.ArrayLike,
    max_gap_s: float | None = None,
) -> FloatArray:
    """Spherical linear interpolation of (w, x, y, z) quaternions onto ``t_query``; (M, 4).

    NaN rows are skipped; queries outside the span (or in a gap > ``max_gap_s``) are NaN.
    """
    tq = np.asarray(t_query, dtype=np.float64).ravel()
    tt = np.asarray(t, dtype=np.float64).ravel()
    q = np.asarray(q_wxyz, dtype=np.float64).reshape(-1, 4)
    norm_ok = np.linalg.norm(np.nan_to_num(q), axis=1) > 1e-9
    tt, q = _clean(tt[norm_ok], q[norm_ok])
    out = np.full((tq.size, 4), np.nan)
    if tt.size < 2:
        if tt.size == 1:
            out[tq == tt[0]] = q[0]
        return out
    inside = (tq >= tt[0]) & (tq <= tt[-1])
    if max_gap_s is not None:
        idx = np.clip(np.searchsorted(tt, tq, side="right"), 1, tt.size - 1)
        inside &= (tt[idx] - tt[idx - 1]) <= max_gap_s
    if inside.any():
        slerp = Slerp(tt, Rotation.from_quat(q, scalar_first=True))
        out[inside] = slerp(tq[inside]).as_quat(scalar_first=True)
    return out


def uniform_grid(start_s: float, end_s: float, dt_s: float) -> FloatArray:
    """Times ``start_s, start_s + dt_s, ...`` up to ``end_s`` (inclusive within 1e-9 s)."""
    n = int(np.floor((end_s - start_s) / dt_s + 1e-9)) + 1
    return start_s + dt_s * np.arange(max(n, 0), dtype=np.float64)
