"""Rotor thrust coefficient over vehicle mass from the hover segments of flight trials.

Model: the four rotors' thrust ``k_r * sum_i rpm_i^2`` (N, along body z) is what the
accelerometer's body-z specific force ``f_z`` (m/s^2, ``sensor_combined``) measures::

    m * f_z = k_r * sum_i rpm_i^2      (at hover: k_r sum rpm^2 cos(tilt) = m (g + a_z), a_z ~ 0)

with ``rpm_i`` from ``esc_status`` (rpm). Hover samples (where drag is negligible and the model
holds best): speed below ``MAX_SPEED``, vertical acceleration ``|a_z|`` below ``MAX_ACCEL`` (the
derivative of the estimator's vertical velocity, smoothed over ``SMOOTH_S``), tilt below
``MAX_TILT_DEG``, every rotor above ``MIN_SPEED_FRACTION`` of the log's 99th-percentile rotor
speed (airborne: on the ground at idle ``f_z = g`` holds too), not within ``SETTLE_S`` of the
log's start (the simulated figure-8s start in hover and read 0.5-2 % high over their first
second: the run's initial transient). Each gives
``k_r / m = f_z / sum rpm^2``; the estimate is their mean.

Why the accelerometer and not ``(g + a_z) / (cos(tilt) sum rpm^2)``: the latter needs the
vertical acceleration from differentiated estimator velocity, and read 0.4 % high on the
simulated figure-8 hovers (the accelerometer form: +0.25 %, inside its interval; over whole
simulated flights, 0.03 %); the hover balance is kept as the selection rule. An accelerometer
bias enters 1:1 (0.05 m/s^2 = 0.5 % of g).

Identifiability: the rotors' thrust and the vehicle's kinematics give **only the ratio**
``k_r / m`` (scaling both leaves every motion unchanged). ``k_r`` follows from an assumed mass
(the trial's ``[vehicle] mass_kg`` or a given one), or the mass from an assumed ``k_r``; which
one was assumed is recorded. Unmodelled: vertical drag and gusts (zero-mean over a hover),
ground effect (fly hovers above ~2 rotor diameters), a thrust change with battery voltage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.calibration.bootstrap import DEFAULT_REPLICATES, bootstrap
from ductam_logs.metrics.calibration.signals import fcu_stream, label
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Trial

__all__ = ["HoverFit", "fit_hover"]

FloatArray = npt.NDArray[np.float64]

MAX_SPEED = 0.3  # m/s
MAX_ACCEL = 0.3  # m/s^2
MAX_TILT_DEG = 10.0
SMOOTH_S = 0.2
#: Least hover time (s) and samples a fit needs.
MIN_HOVER_S = 1.0
MIN_SAMPLES = 5
BLOCK_S = 1.0
#: Samples this close to the start of the log are skipped (estimator and ESC settling), s.
SETTLE_S = 1.0
#: Every rotor above this fraction of the log's 99th-percentile rotor speed: the rotors carry
#: the vehicle (excludes standing on the ground armed at idle, where f_z = g holds too).
MIN_SPEED_FRACTION = 0.3


@dataclass(frozen=True)
class HoverFit:
    """``ratio``: k_r / m, N/(rpm^2 kg) = m/(s^2 rpm^2); its bootstrap replicates, the
    number of hover samples, the hover time (s) and the streams used."""

    ratio: float
    replicates: FloatArray
    samples: int
    hover_s: float
    sources: tuple[str, ...]
    gravity_m_s2: float


def _smooth(x: FloatArray, n: int) -> FloatArray:
    if n <= 1:
        return x
    return np.convolve(np.pad(x, (n // 2, n - 1 - n // 2), mode="edge"), np.ones(n) / n,
                       mode="valid")


def fit_hover(trial: Trial, replicates: int = DEFAULT_REPLICATES, seed: int = 0) -> HoverFit:
    """``k_r / m`` from the hover samples of one flight trial (module docstring).

    Raises:
        MetricsError: missing RPM / position / attitude streams, or fewer than
            ``MIN_SAMPLES`` hover samples.
    """
    name = trial.meta.name
    rpm = fcu_stream(trial, StreamKind.RPM, "esc_status")
    pos = fcu_stream(trial, StreamKind.POSITION, "vehicle_local_position")
    att = fcu_stream(trial, StreamKind.ATTITUDE, "vehicle_attitude")
    acc = fcu_stream(trial, StreamKind.ACCELERATION, "sensor_combined")
    if rpm is None or pos is None or att is None or acc is None:
        raise MetricsError(name, "hover fit needs RPM (esc_status), position, attitude and "
                           "the accelerometer (sensor_combined) from the flight log")
    if len({rpm.source, pos.source, att.source, acc.source}) != 1:
        raise MetricsError(name, "RPM, position and attitude come from different logs")
    cols = [f"rpm{c}" for c in trial.meta.vehicle.rotor_channels]
    if not set(cols) <= set(rpm.data.columns):
        raise MetricsError(name, f"RPM stream has no rotor columns {cols}")
    tr = rpm.data["t"].to_numpy(np.float64)
    speeds = rpm.data[cols].to_numpy(np.float64)
    s2 = np.sum(speeds ** 2, axis=1)
    finite = speeds[np.all(np.isfinite(speeds), axis=1)]
    floor = MIN_SPEED_FRACTION * float(np.percentile(finite, 99)) if finite.size else math.inf
    carried = np.all(speeds > floor, axis=1)
    tp = pos.data["t"].to_numpy(np.float64)
    vel = pos.data[["vx", "vy", "vz"]].to_numpy(np.float64)
    period = float(np.median(np.diff(tp))) if tp.size > 1 else math.nan
    if not (tp.size > 10 and np.isfinite(period) and period > 0):
        raise MetricsError(name, "too few position samples for the vertical acceleration")
    vz = _smooth(vel[:, 2], max(1, round(SMOOTH_S / period)))
    az = np.gradient(vz, tp)
    ta = att.data["t"].to_numpy(np.float64)
    q = att.data[["qx", "qy"]].to_numpy(np.float64)
    cos_tilt = 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2)
    speed_i = np.interp(tr, tp, np.linalg.norm(vel, axis=1))
    az_i = np.interp(tr, tp, az)
    cos_i = np.interp(tr, ta, cos_tilt)
    on = (tr >= max(tp[0], ta[0]) + SETTLE_S) & (tr <= min(tp[-1], ta[-1]))
    hover = (on & (speed_i < MAX_SPEED) & (np.abs(az_i) < MAX_ACCEL)
             & (cos_i > math.cos(math.radians(MAX_TILT_DEG))) & carried & np.isfinite(s2))
    n = int(hover.sum())
    rpm_period = float(np.median(np.diff(tr)))
    if n < MIN_SAMPLES or n * rpm_period < MIN_HOVER_S:
        raise MetricsError(name, f"only {n} hover samples (speed < {MAX_SPEED} m/s, |a_z| < "
                           f"{MAX_ACCEL} m/s^2, tilt < {MAX_TILT_DEG:.0f} deg, rotors above "
                           f"{floor:.0f} rpm); need {MIN_HOVER_S:.0f} s and "
                           f"{MIN_SAMPLES} samples")
    g = trial.meta.vehicle.gravity_m_s2
    fz = np.interp(tr, acc.data["t"].to_numpy(np.float64), acc.data["az"].to_numpy(np.float64))
    ratio_i = fz[hover] / s2[hover]
    ratio = float(np.mean(ratio_i))
    boot = bootstrap(np.full(n, ratio), ratio_i - ratio, max(2, round(BLOCK_S / rpm_period)),
                     lambda y: np.array([np.mean(y)]), replicates, seed)[:, 0]
    return HoverFit(ratio=ratio, replicates=boot, samples=n, hover_s=n * rpm_period,
                    sources=(label(trial, rpm), label(trial, acc), label(trial, pos),
                             label(trial, att)),
                    gravity_m_s2=g)
