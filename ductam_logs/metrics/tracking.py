"""Position tracking error against the reference trajectory (paper Sec. IV-B: xy RMSE).

The measured positions keep their own samples; the reference (setpoint) is linearly
interpolated at the measured times (:func:`~ductam_logs.metrics.resample.interp_linear`),
never extrapolated. Samples outside the reference's span, in a reference gap longer than
``max_gap_s``, or with a NaN are excluded and counted in ``samples_excluded``.

Errors are Euclidean distances in the world frame (m): ``xy`` = horizontal, ``z`` = |dz|,
``3d`` = full. RMSE = sqrt(mean(e^2)) over the samples in the window, unweighted (each measured
sample counts once, as evo's APE does after association).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.metrics.base import MIN_SAMPLES, NotApplicable, Window
from ductam_logs.metrics.resample import interp_column_list

__all__ = [
    "ErrorStats",
    "LapTracking",
    "TrackingResult",
    "active_reference_window",
    "detect_laps",
    "tracking_error",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ErrorStats:
    """RMSE, mean and max of a distance error, m."""

    rmse_m: float
    mean_m: float
    max_m: float

    @staticmethod
    def of(err: FloatArray, err_sq: FloatArray | None = None) -> ErrorStats:
        """Statistics of distances ``err`` (m); ``err_sq`` = ``err**2`` when already known."""
        sq = err * err if err_sq is None else err_sq
        return ErrorStats(float(np.sqrt(np.mean(sq))), float(np.mean(err)), float(np.max(err)))


@dataclass(frozen=True)
class LapTracking:
    """Tracking error of one lap ``[start_s, end_s]`` (xy and 3-D, m)."""

    index: int
    start_s: float
    end_s: float
    xy: ErrorStats
    error_3d: ErrorStats
    samples: int


@dataclass(frozen=True)
class TrackingResult:
    """Tracking error of a vehicle position stream against the reference, m.

    Attributes:
        xy / z / error_3d: error statistics (the paper's figure is ``xy.rmse_m``).
        samples: measured samples used; samples_excluded: measured samples in the window left
            out (outside the reference span, in a reference gap, NaN).
        window: the window actually used.
        position_source / reference_source: ids of the sources compared.
        laps: per-lap figures (empty when laps could not be found; see ``laps_reason``).
    """

    xy: ErrorStats
    z: ErrorStats
    error_3d: ErrorStats
    samples: int
    samples_excluded: int
    window: Window
    position_source: str
    reference_source: str
    laps: tuple[LapTracking, ...] = ()
    laps_reason: str | None = None


@dataclass(frozen=True, eq=False)
class _Deltas:
    """Measured minus reference, per axis (m), at the kept measured times."""

    t: FloatArray
    dx: FloatArray
    dy: FloatArray
    dz: FloatArray
    excluded: int


def _errors(
    position: pd.DataFrame, reference: pd.DataFrame, window: Window, max_gap_s: float | None
) -> _Deltas | NotApplicable:
    pos = window.clip(position)
    if len(pos) == 0:
        return NotApplicable(f"no position samples in window {window.describe()}")
    t = pos["t"].to_numpy(np.float64)
    rx, ry, rz = interp_column_list(reference, t, ["x", "y", "z"], max_gap_s=max_gap_s)
    dx = pos["x"].to_numpy(np.float64) - rx
    dy = pos["y"].to_numpy(np.float64) - ry
    dz = pos["z"].to_numpy(np.float64) - rz
    ok = np.isfinite(dx) & np.isfinite(dy) & np.isfinite(dz)
    n_ok = int(np.count_nonzero(ok))
    if n_ok < MIN_SAMPLES:
        return NotApplicable(
            f"only {n_ok} of {len(pos)} position samples in {window.describe()} have a "
            f"reference to compare with (need {MIN_SAMPLES})")
    if n_ok < t.size:
        t, dx, dy, dz = t[ok], dx[ok], dy[ok], dz[ok]
    return _Deltas(t, dx, dy, dz, int(ok.size - n_ok))


def active_reference_window(reference: pd.DataFrame, min_speed_m_s: float = 0.05) -> Window:
    """The span of the reference during which it moves (speed > ``min_speed_m_s``).

    Used as the default window of a trajectory-tracking trial so that takeoff hover and landing
    do not count; the whole reference span when it never moves.
    """
    t = reference["t"].to_numpy(np.float64)
    xyz = reference[["x", "y", "z"]].to_numpy(np.float64)
    ok = np.isfinite(t) & np.all(np.isfinite(xyz), axis=1)
    t, xyz = t[ok], xyz[ok]
    if t.size < 2:
        return Window()
    dt = np.diff(t)
    speed = np.linalg.norm(np.diff(xyz, axis=0), axis=1) / np.where(dt > 0, dt, np.inf)
    moving = np.flatnonzero(speed > min_speed_m_s)
    if moving.size == 0:
        return Window(float(t[0]), float(t[-1]))
    return Window(float(t[moving[0]]), float(t[moving[-1] + 1]))


def detect_laps(reference: pd.DataFrame, window: Window, min_lap_s: float = 2.0) -> tuple[
        tuple[float, ...], str | None]:
    """Lap boundary times of a closed reference path: the times it returns to its start point
    moving in the starting direction.

    Returns the boundaries (first = window start; lap i runs from boundary i to i + 1; a tail
    after the last return is not a lap) and None, or () and the reason.
    """
    ref = window.clip(reference)
    t = ref["t"].to_numpy(np.float64)
    xy = ref[["x", "y"]].to_numpy(np.float64)
    ok = np.all(np.isfinite(xy), axis=1)
    t, xy = t[ok], xy[ok]
    if t.size < 10:
        return (), f"only {t.size} reference samples in the window"
    dist = np.linalg.norm(xy - xy[0], axis=1)
    extent = float(np.max(dist))
    if extent < 0.1:
        return (), f"reference extent {extent:.3f} m: not a lap path"
    # back at the start point *heading the same way* (a figure-8 crosses its centre twice a lap)
    vel = np.gradient(xy, t, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    k0 = int(np.argmax(speed > 1e-3)) if np.any(speed > 1e-3) else 0
    head0 = vel[k0] / max(float(speed[k0]), 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = (vel @ head0) / speed
    near = (dist < 0.05 * extent) & (np.nan_to_num(cos, nan=0.0) > 0.7)
    near[: k0 + 1] = True
    bounds = [float(t[0])]
    i = 0
    while True:
        far = np.flatnonzero(~near[i:])
        if far.size == 0:
            break
        j = i + int(far[0])
        back = np.flatnonzero(near[j:])
        if back.size == 0:
            break
        k = j + int(back[0])
        # the closest approach inside this visit of the start point
        leave = np.flatnonzero(~near[k:])
        end = k + (int(leave[0]) if leave.size else near.size - k)
        m = k + int(np.argmin(dist[k:end]))
        if t[m] - bounds[-1] >= min_lap_s:
            bounds.append(float(t[m]))
        i = end
        if leave.size == 0:
            break
    if len(bounds) < 2:
        return (), "the reference never returns to its start point"
    return tuple(bounds), None


def tracking_error(
    position: pd.DataFrame,
    reference: pd.DataFrame,
    window: Window | None = None,
    *,
    position_source: str = "",
    reference_source: str = "",
    max_gap_s: float | None = 0.5,
    laps: bool = True,
) -> TrackingResult | NotApplicable:
    """Tracking error of ``position`` (a position frame) against ``reference`` (a reference frame).

    Args:
        window: the time window (default: everything).
        max_gap_s: reference gaps longer than this are not interpolated across.
        laps: also compute per-lap figures (laps found by :func:`detect_laps`).
    """
    win = Window.of(window)
    if len(reference) == 0 or not (np.isfinite(reference["x"].to_numpy(np.float64)).any()
                                   and np.isfinite(reference["y"].to_numpy(np.float64)).any()):
        return NotApplicable("the reference has no finite x, y samples")
    got = _errors(position, reference, win, max_gap_s)
    if isinstance(got, NotApplicable):
        return got
    t, excluded = got.t, got.excluded
    sq_xy = got.dx * got.dx + got.dy * got.dy
    sq_3 = sq_xy + got.dz * got.dz
    e_xy, e_3 = np.sqrt(sq_xy), np.sqrt(sq_3)
    e_z = np.abs(got.dz)
    lap_rows: list[LapTracking] = []
    laps_reason: str | None = "not requested"
    if laps:
        lap_win = win if win.start_s is not None else Window(float(t[0]), win.end_s)
        bounds, laps_reason = detect_laps(reference, lap_win)
        for i in range(len(bounds) - 1):
            a, b = bounds[i], bounds[i + 1]
            m = (t >= a) & (t < b)
            if m.sum() >= MIN_SAMPLES:
                lap_rows.append(LapTracking(len(lap_rows) + 1, a, b, ErrorStats.of(e_xy[m]),
                                            ErrorStats.of(e_3[m]), int(m.sum())))
    return TrackingResult(
        xy=ErrorStats.of(e_xy, sq_xy), z=ErrorStats.of(e_z), error_3d=ErrorStats.of(e_3, sq_3),
        samples=int(t.size), samples_excluded=excluded, window=win,
        position_source=position_source, reference_source=reference_source,
        laps=tuple(lap_rows), laps_reason=laps_reason)
