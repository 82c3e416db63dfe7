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

from ductam_logs.model import rotations

__all__ = [
    "interp_column_list",
    "interp_columns",
    "interp_linear",
    "slerp_quat",
    "uniform_grid",
]

FloatArray = npt.NDArray[np.float64]


def _clean(t: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray]:
    ok = np.isfinite(t) & np.isfinite(values.reshape(values.shape[0], -1).sum(axis=1))
    if not ok.all():
        t, values = t[ok], values[ok]
    if t.size > 1 and not bool((t[1:] > t[:-1]).all()):
        # equal stamps: keep the last sample of each time (stable sort keeps order)
        order = np.argsort(t, kind="stable")
        t, values = t[order], values[order]
        keep = np.append(np.diff(t) > 0, True)
        t, values = t[keep], values[keep]
    return t, values


def _interp_cols(
    tq: FloatArray, tt: FloatArray, cols: list[FloatArray], max_gap_s: float | None
) -> list[FloatArray]:
    """Core of :func:`interp_linear` on separate 1-D columns (no stacking copies)."""
    ok = np.isfinite(tt)
    for c in cols:
        ok &= np.isfinite(c)
    if not ok.all():
        tt = tt[ok]
        cols = [c[ok] for c in cols]
    if tt.size > 1 and not bool((tt[1:] > tt[:-1]).all()):
        order = np.argsort(tt, kind="stable")
        tt = tt[order]
        keep = np.append(tt[1:] > tt[:-1], True)
        tt = tt[keep]
        cols = [c[order][keep] for c in cols]
    if tt.size == 0:
        return [np.full(tq.size, np.nan) for _ in cols]
    if tt.size == 1:
        return [np.where(tq == tt[0], c[0], np.nan) for c in cols]
    inside = (tq >= tt[0]) & (tq <= tt[-1])
    if max_gap_s is not None:
        gaps = np.flatnonzero(np.diff(tt) > max_gap_s)
        if gaps.size:  # queries strictly inside a gap (sample times themselves are kept)
            lo = np.searchsorted(tt[gaps], tq, side="left") - 1
            g = gaps[np.clip(lo, 0, None)]
            inside &= ~((lo >= 0) & (tq > tt[g]) & (tq < tt[g + 1]))
    everywhere = bool(inside.all())
    out = []
    for c in cols:  # np.interp: compiled, exact at the sample times
        v = np.interp(tq, tt, c)
        if not everywhere:
            v[~inside] = np.nan
        out.append(v)
    return out


def interp_linear(
    t_query: npt.ArrayLike,
    t: npt.ArrayLike,
    values: npt.ArrayLike,
    max_gap_s: float | None = None,
) -> FloatArray:
    """Linear interpolation of ``values`` (N,) or (N, k) sampled at ``t`` onto ``t_query`` (M,).

    Rows of ``values`` with a NaN are skipped. Queries outside ``[t[0], t[-1]]`` are NaN; so are
    queries strictly inside a stretch where consecutive samples are more than ``max_gap_s``
    apart (when given).

    Returns:
        (M,) or (M, k) float64 array, same units as ``values``.
    """
    tq = np.asarray(t_query, dtype=np.float64).ravel()
    tt = np.asarray(t, dtype=np.float64).ravel()
    vv = np.asarray(values, dtype=np.float64)
    if vv.ndim == 1:
        return _interp_cols(tq, tt, [vv], max_gap_s)[0]
    v2 = vv.reshape(vv.shape[0], -1)
    cols = _interp_cols(tq, tt, [v2[:, j] for j in range(v2.shape[1])], max_gap_s)
    return np.stack(cols, axis=1) if cols else np.zeros((tq.size, 0))


def interp_column_list(
    frame: pd.DataFrame,
    t_query: npt.ArrayLike,
    columns: Sequence[str],
    max_gap_s: float | None = None,
) -> list[FloatArray]:
    """:func:`interp_linear` of some columns of a stream frame, one 1-D array per column."""
    tq = np.asarray(t_query, dtype=np.float64).ravel()
    return _interp_cols(tq, frame["t"].to_numpy(dtype=np.float64),
                        [frame[c].to_numpy(dtype=np.float64) for c in columns], max_gap_s)


def interp_columns(
    frame: pd.DataFrame,
    t_query: npt.ArrayLike,
    columns: Sequence[str],
    max_gap_s: float | None = None,
) -> FloatArray:
    """:func:`interp_linear` of some columns of a stream frame; (M, len(columns))."""
    cols = interp_column_list(frame, t_query, columns, max_gap_s)
    return np.stack(cols, axis=1)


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
        out[inside] = rotations.to_wxyz(
            rotations.slerp(tt, rotations.from_quat_wxyz(q), tq[inside]))
    return out


def uniform_grid(start_s: float, end_s: float, dt_s: float) -> FloatArray:
    """Times ``start_s, start_s + dt_s, ...`` up to ``end_s`` (inclusive within 1e-9 s)."""
    n = int(np.floor((end_s - start_s) / dt_s + 1e-9)) + 1
    return start_s + dt_s * np.arange(max(n, 0), dtype=np.float64)
