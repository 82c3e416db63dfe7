"""Sample tables for plotting: gaps made explicit, then decimated keeping every extremum.

A time gap (no sample for much longer than the stream's usual spacing: a logger dropout, a mocap
occlusion) gets one NaN row so every drawing library breaks the line there instead of drawing a
straight segment across it; the table is then cut with
:func:`~ductam_logs.reports.decimate.minmax_indices` (each bucket keeps its first sample, every
column's minimum and maximum and its first NaN).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ductam_logs.reports.decimate import minmax_indices
from ductam_logs.reports.panels.model import SeriesTable

__all__ = ["GAP_FACTOR", "MAX_POINTS", "make_table", "make_xy_table", "thin", "with_gaps"]

FloatArray = npt.NDArray[np.float64]

#: Points per table in the interactive page (about 8 bytes per value there).
MAX_POINTS = 1200
#: A step longer than this many times the median step is a gap (and at least 0.05 s).
GAP_FACTOR = 8.0


def with_gaps(t: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``t`` and ``values`` (N, k) with a NaN row inserted inside every time gap."""
    if t.size < 3:
        return t, values
    dt = np.diff(t)
    positive = dt[dt > 0]
    if positive.size == 0:
        return t, values
    limit = max(GAP_FACTOR * float(np.median(positive)), 0.05)
    gaps = np.flatnonzero(dt > limit)
    if gaps.size == 0:
        return t, values
    t_gap = t[gaps] + 0.5 * dt[gaps]
    t_out = np.insert(t, gaps + 1, t_gap)
    v_out = np.insert(values, gaps + 1, np.nan, axis=0)
    return t_out, v_out


def make_table(t: npt.ArrayLike, columns: Sequence[npt.ArrayLike], names: Sequence[str],
               max_points: int = MAX_POINTS) -> SeriesTable:
    """A decimated :class:`SeriesTable` of ``columns`` (each (N,)) against ``t`` (N,)."""
    t_arr = np.asarray(t, dtype=np.float64)
    block = np.column_stack([np.asarray(c, dtype=np.float64) for c in columns]) if columns \
        else np.zeros((t_arr.size, 0))
    order = np.argsort(t_arr, kind="stable") if t_arr.size > 1 and np.any(np.diff(t_arr) < 0) \
        else None
    if order is not None:
        t_arr, block = t_arr[order], block[order]
    t_arr, block = with_gaps(t_arr, block)
    idx = minmax_indices(block if block.shape[1] else t_arr, max_points)
    return SeriesTable(t_arr[idx], block[idx], tuple(names))


def make_xy_table(t: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike,
                  max_points: int = MAX_POINTS) -> SeriesTable:
    """A decimated path ``y`` against ``x`` in time order (gaps found on ``t``), column ``y``."""
    t_arr = np.asarray(t, dtype=np.float64)
    block = np.column_stack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)])
    t_arr, block = with_gaps(t_arr, block)
    idx = minmax_indices(block, max_points)
    return SeriesTable(block[idx, 0], block[idx, 1:], ("y",))


def thin(table: SeriesTable, max_points: int) -> SeriesTable:
    """The same table decimated further (for the print rendering)."""
    if table.x.size <= max_points:
        return table
    idx = minmax_indices(table.columns if table.columns.shape[1] else table.x, max_points)
    return SeriesTable(table.x[idx], table.columns[idx], table.names)
