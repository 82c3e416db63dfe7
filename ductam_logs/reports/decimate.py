"""Decimation of long series for plotting that keeps every extremum.

A 10-minute flight at 250 Hz has 150k samples per channel; a figure needs about a thousand. The
series is cut into equal buckets of samples and each bucket keeps its first sample, its minimum and
its maximum (for every column), and its first NaN, so peaks, dips and gaps survive exactly. The
first and last samples are always kept.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pandas as pd

__all__ = ["decimate_frame", "minmax_indices"]

IntArray = npt.NDArray[np.intp]


def minmax_indices(values: npt.ArrayLike, max_points: int = 2000) -> IntArray:
    """Sorted row indices to keep from ``values`` (N,) or (N, k) for at most ~``max_points`` rows.

    Every column's global and per-bucket minimum and maximum are kept; rows are returned once,
    in order. Short inputs (N <= max_points) keep every row.
    """
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    n = arr.shape[0]
    if n <= max(max_points, 4):
        return np.arange(n, dtype=np.intp)
    k = max(arr.shape[1], 1)
    buckets = max(max_points // (2 * k + 1), 1)
    size = int(np.ceil(n / buckets))
    buckets = int(np.ceil(n / size))
    padded = np.full((buckets * size, arr.shape[1]), np.nan)
    padded[:n] = arr
    blocks = padded.reshape(buckets, size, arr.shape[1])
    nan = np.isnan(blocks)
    lo = np.where(nan, np.inf, blocks).argmin(axis=1)       # (buckets, k)
    hi = np.where(nan, -np.inf, blocks).argmax(axis=1)
    base = (np.arange(buckets) * size)[:, None]
    keep = [base[:, 0], (base + lo).ravel(), (base + hi).ravel()]
    has_nan = nan.any(axis=1)                                 # keep gaps visible as gaps
    if has_nan.any():
        first_nan = nan.argmax(axis=1)
        keep.append((base + first_nan)[has_nan])
    idx = np.unique(np.concatenate([*keep, np.array([0, n - 1])]))
    return idx[idx < n].astype(np.intp)


def decimate_frame(frame: pd.DataFrame, columns: list[str], max_points: int = 2000) -> pd.DataFrame:
    """The rows of ``frame`` that :func:`minmax_indices` keeps for ``columns`` (plus ``t``)."""
    present = [c for c in columns if c in frame.columns]
    basis = frame[present] if present else frame[["t"]]
    idx = minmax_indices(basis.to_numpy(dtype=np.float64), max_points)
    return frame.iloc[idx][["t", *present]].reset_index(drop=True)
