"""Duct spool-up time constant: first-order response of the duct RPM to the duct command.

Model (per fan ``j``, the ESC following its command with a lag)::

    target_j(t) = g * u_j(t)   (0 inside the ESC deadband |u| < DEADBAND)
    tau * d rpm_j / dt = target_j - rpm_j

``u_j`` is the normalized duct command of ``actuator_outputs`` (-1..1, sign = direction), ``rpm_j``
the signed ESC speed of ``esc_status`` (same flight-controller clock), ``g`` the full-command speed
(rpm, linear, solved by least squares) and ``tau`` the spool-up time constant (s, bounded 1-D
search). The command is interpolated onto a 1 ms grid in thrust space (``u |u|`` is interpolated,
then the square root taken): the mixer's output stage makes ``u = sign * sqrt(thrust
fraction)``, so ``u |u|`` is what varies smoothly between logged samples (interpolating ``u``
misses the square root's steep start at every ramp from zero and biased ``tau`` low by ~1 %).

``tau`` is the *effective* lag from the logged command to the logged speed: a pure delay between
them (output latency, telemetry latency, where in its control step the command was stamped) is
not separable from ``tau`` on these logs (the fit conserves ``tau + delay`` to 0.1 ms; fitting
both leaves their split to the optimizer's start), so it is folded in. Its uncertainty is the
bootstrap interval widened on each side by ``COMMAND_TIMING_S`` (one control period: the logged
command's time is known only to the step it acted in).

Assumed, not fitted: the deadband (``DEADBAND``, the simulator's ESC setting) and one ``tau`` up
and down and in both directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize_scalar

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.calibration.bootstrap import DEFAULT_REPLICATES, bootstrap
from ductam_logs.metrics.calibration.estimate import Estimate
from ductam_logs.metrics.calibration.signals import (
    fcu_stream,
    first_order,
    label,
    uniform_grid,
)
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Trial

__all__ = ["DEADBAND", "SpoolFit", "fit_spool"]

FloatArray = npt.NDArray[np.float64]

#: |u| below which the bidirectional ESC does not spin (assumed; the simulator's value).
DEADBAND = 0.02
GRID_DT_S = 0.001
#: Timing allowance of the logged command, s (one 500 Hz control period).
COMMAND_TIMING_S = 0.002
MIN_RPM = 2000.0


@dataclass(frozen=True)
class SpoolFit:
    """``tau``: the estimate; ``full_speed_rpm``: fitted speed at full command, rpm;
    ``rms_residual_rpm``: RMS of the residuals, rpm."""

    tau: Estimate
    full_speed_rpm: float
    rms_residual_rpm: float


@dataclass(frozen=True)
class _Problem:
    grid: FloatArray
    t_u: FloatArray
    u: FloatArray  # (n, ducts) at t_u
    t_rpm: FloatArray
    y: FloatArray  # stacked rpm of all ducts

    def column(self, tau: float, delay: float) -> FloatArray:
        cols = []
        for j in range(self.u.shape[1]):
            w = np.interp(self.grid - delay, self.t_u, self.u[:, j] * np.abs(self.u[:, j]))
            uj = np.sign(w) * np.sqrt(np.abs(w))
            uj = np.where(np.abs(uj) < DEADBAND, 0.0, uj)
            cols.append(np.interp(self.t_rpm, self.grid, first_order(uj, GRID_DT_S, tau)))
        return np.concatenate(cols)

    def solve(self, y: FloatArray, tau: float, delay: float) -> tuple[float, float]:
        x = self.column(tau, delay)
        g = float(x @ y / (x @ x))
        r = y - g * x
        return g, float(r @ r)


def _tau(pb: _Problem, y: FloatArray) -> float:
    res = minimize_scalar(lambda tau: pb.solve(y, float(tau), 0.0)[1], bounds=(0.002, 1.0),
                          method="bounded", options={"xatol": 1e-6})
    return float(res.x)


def fit_spool(trial: Trial, replicates: int = DEFAULT_REPLICATES, seed: int = 0) -> SpoolFit:
    """Fit the duct spool-up time constant of one trial (module docstring).

    Raises:
        MetricsError: no duct command or RPM stream, or the ducts never ran.
    """
    act = fcu_stream(trial, StreamKind.ACTUATORS, "actuator_outputs")
    rpm = fcu_stream(trial, StreamKind.RPM, "esc_status")
    if act is None or rpm is None:
        raise MetricsError(trial.meta.name, "need the duct commands (actuator_outputs) and "
                           "RPM (esc_status) of one flight log to fit the spool-up")
    if act.source != rpm.source:
        raise MetricsError(trial.meta.name, f"duct commands ({act.source}) and RPM "
                           f"({rpm.source}) come from different logs (different clocks)")
    ch = trial.meta.vehicle.duct_channels
    ucols, rcols = [f"u{c}" for c in ch], [f"rpm{c}" for c in ch]
    if not set(ucols) <= set(act.data.columns) or not set(rcols) <= set(rpm.data.columns):
        raise MetricsError(trial.meta.name, f"no duct channels {ch} in {act.topic}/{rpm.topic}")
    ta = act.data["t"].to_numpy(np.float64)
    u = act.data[ucols].to_numpy(np.float64)
    tr = rpm.data["t"].to_numpy(np.float64)
    speeds = rpm.data[rcols].to_numpy(np.float64)
    oka = np.isfinite(ta) & np.all(np.isfinite(u), axis=1)
    okr = np.isfinite(tr) & np.all(np.isfinite(speeds), axis=1)
    ta, u, tr, speeds = ta[oka], u[oka], tr[okr], speeds[okr]
    if np.max(np.abs(speeds), initial=0.0) < MIN_RPM:
        raise MetricsError(trial.meta.name, f"the ducts never exceed {MIN_RPM:.0f} rpm: "
                           "nothing to fit a spool-up from")
    inside = (tr >= ta[0] + 0.2) & (tr <= ta[-1])
    tr, speeds = tr[inside], speeds[inside]
    grid = uniform_grid(float(ta[0]), float(ta[-1]), GRID_DT_S)
    pb = _Problem(grid, ta, u, tr, speeds.T.ravel())
    tau = _tau(pb, pb.y)
    g, sse = pb.solve(pb.y, tau, 0.0)
    fitted = g * pb.column(tau, 0.0)
    resid = pb.y - fitted
    period = float(np.median(np.diff(tr)))
    block = max(5, round(0.5 / period))

    def refit(y: FloatArray) -> FloatArray:
        return np.array([_tau(pb, y)])

    boot = bootstrap(fitted, resid, block, refit, replicates, seed)[:, 0]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    lo, hi = lo - COMMAND_TIMING_S, hi + COMMAND_TIMING_S
    how = (f"effective first-order lag of the ESC speed behind the duct command (includes any "
           f"command-to-telemetry delay), least squares over both fans with a fitted "
           f"full-command speed ({g:.0f} rpm); 95 % interval: {boot.size} moving-block "
           f"bootstrap replicates of the residuals (blocks {block * period:.2f} s), widened by "
           f"+-{1e3 * COMMAND_TIMING_S:.0f} ms for the command's timing (one control period)")
    se = math.hypot(float(np.std(boot, ddof=1)), COMMAND_TIMING_S / math.sqrt(3.0))
    est = Estimate(name="duct_tau_s", value=tau, unit="s", stderr=se,
                   ci95=(float(lo), float(hi)), samples=int(pb.y.size),
                   sources=(label(trial, act), label(trial, rpm)), method=how)
    return SpoolFit(tau=est, full_speed_rpm=g,
                    rms_residual_rpm=math.sqrt(sse / pb.y.size))
