"""Attitude statistics: mean |pitch| exactly as the paper's Eq. (17), plus |roll| and max |pitch|.

Eq. (17): ``mean|theta| = (1/N) sum_i |theta_i|`` over the N samples of the attitude stream in
the window, its own samples (no resampling, no time weighting). Pitch is the ZYX Euler pitch of
the trial convention (+ = thrust tilted forward). Samples with a NaN angle are left out and
counted. When the Euler columns are NaN but quaternions exist, angles come from the quaternions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.metrics.base import MIN_SAMPLES, NotApplicable, Window
from ductam_logs.model.frames import euler_zyx_from_quat

__all__ = ["AttitudeResult", "attitude_angles", "attitude_stats", "tilt_free"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class AttitudeResult:
    """Attitude statistics over a window, degrees.

    Attributes:
        mean_abs_pitch_deg: Eq. (17). mean_abs_roll_deg: the same for roll.
        max_abs_pitch_deg / max_abs_roll_deg: largest magnitudes.
        min_pitch_deg / max_pitch_deg: signed extremes (pulling tilts back: negative).
        mean_pitch_deg: signed mean.
        samples: N of Eq. (17); samples_excluded: samples in the window with a NaN angle.
    """

    mean_abs_pitch_deg: float
    mean_abs_roll_deg: float
    max_abs_pitch_deg: float
    max_abs_roll_deg: float
    min_pitch_deg: float
    max_pitch_deg: float
    mean_pitch_deg: float
    samples: int
    samples_excluded: int
    window: Window
    source: str = ""


def attitude_angles(frame: pd.DataFrame) -> FloatArray:
    """(N, 3) roll, pitch, yaw in rad of an attitude frame (from quaternions where Euler is NaN)."""
    eul = frame[["roll", "pitch", "yaw"]].to_numpy(np.float64).copy()
    missing = ~np.all(np.isfinite(eul), axis=1)
    if missing.any():
        q = frame[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)[missing]
        eul[missing] = euler_zyx_from_quat(q)
    return eul


def attitude_stats(
    attitude: pd.DataFrame, window: Window | None = None, source: str = ""
) -> AttitudeResult | NotApplicable:
    """Eq. (17) and companions over the attitude samples inside ``window``."""
    win = Window.of(window)
    part = win.clip(attitude)
    if len(part) == 0:
        return NotApplicable(f"no attitude samples in window {win.describe()}")
    eul = attitude_angles(part)
    roll, pitch = eul[:, 0], eul[:, 1]
    ok = np.isfinite(roll) & np.isfinite(pitch)
    n = int(ok.sum())
    if n < MIN_SAMPLES:
        return NotApplicable(f"only {n} finite attitude samples in window {win.describe()}")
    r, p = np.degrees(roll[ok]), np.degrees(pitch[ok])
    return AttitudeResult(
        mean_abs_pitch_deg=float(np.mean(np.abs(p))),
        mean_abs_roll_deg=float(np.mean(np.abs(r))),
        max_abs_pitch_deg=float(np.max(np.abs(p))),
        max_abs_roll_deg=float(np.max(np.abs(r))),
        min_pitch_deg=float(np.min(p)), max_pitch_deg=float(np.max(p)),
        mean_pitch_deg=float(np.mean(p)),
        samples=n, samples_excluded=int((~ok).sum()), window=win, source=source)


def tilt_free(attitude: pd.DataFrame) -> bool:
    """True when roll and pitch are exactly 0 in every finite sample (a planar odometry that
    carries yaw only: it measures no tilt, so its mean |pitch| of 0 is not a measurement)."""
    eul = attitude_angles(attitude)[:, :2]
    ok = np.all(np.isfinite(eul), axis=1)
    return bool(ok.any()) and bool(np.all(eul[ok] == 0.0))
