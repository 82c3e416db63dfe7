"""Duct thrust coefficients from a force rig (digital scale or thrust stand) and the ESC RPM.

Model (per fan, both fans of the vehicle on the rig)::

    F_true(t) = k_push * sum_j max(rpm_j, 0)^2  -  k_pull * sum_j min(rpm_j, 0)^2      [N]
    reading(t_rig) = c + LPF_tau_s[F_true](t_rig + delta)

with ``rpm_j`` the duct speeds of ``esc_status`` (rpm, signed: negative = reversed), ``c`` the
rig's tare (N), ``tau_s`` the instrument's first-order display / load-cell filter (s) and
``delta`` the offset of the rig logger's clock against the flight controller's (s). The reading
is the rig's ``fx`` (+ = the vehicle pushes). ``k_push``, ``k_pull`` and ``c`` enter linearly
and are solved by least squares for each ``(delta, tau_s)``; those two are found by a coarse
search over ``delta`` then Nelder-Mead (variable projection). A scale that only pushed (no
reversed samples) gives ``k_push`` only.

A scale's span error is not identifiable from the scale alone: the coefficient is the one the
instrument reads (the simulated scale reads 0.37 % high, so its ``k_push`` is 0.37 % high).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.calibration.bootstrap import DEFAULT_REPLICATES, bootstrap
from ductam_logs.metrics.calibration.estimate import Estimate, with_type_b
from ductam_logs.metrics.calibration.signals import (
    fcu_stream,
    first_order,
    label,
    uniform_grid,
)
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = ["RigFit", "fit_rig", "rig_force_stream"]

FloatArray = npt.NDArray[np.float64]

#: Model grid step, s (200 Hz: well below the instruments' filters and the ESC's 50 Hz).
GRID_DT_S = 0.005
#: Least duct speed, rpm, for a direction to count as exercised.
MIN_RPM = 2000.0
#: Coarse clock-offset search step, s.
DELTA_STEP_S = 0.02
#: Filter time constant used in the coarse search, s.
COARSE_TAU_S = 0.3
#: Accuracy of the force instrument, % of reading (the +-0.5 % class of kitchen scales and
#: hobby thrust stands); uniform, so 0.5 / sqrt(3) % standard. A rig's calibration error cannot
#: be seen in its own data; on the simulated rail the runs also differ by ~0.1 % seed to seed
#: (the rotors' thrust component through the mount), more than one run's bootstrap shows.
INSTRUMENT_ACCURACY_PCT = 0.5
#: Shortest bootstrap block of the rig residuals, s (keeps their slow part: see fit_rig).
RIG_BLOCK_S = 3.0


@dataclass(frozen=True)
class RigFit:
    """The fit of one rig trial.

    Attributes:
        push / pull: the duct coefficients (``pull`` None when the rig never saw a pull).
        filter_s: the instrument's fitted filter time constant, s.
        clock_offset_s: rig clock + offset = flight-controller clock, s.
        tare_n: fitted zero offset of the reading, N.
        rms_residual_n: RMS of the fit's residuals, N.
        rig: ``"scale"`` / ``"stand"`` / the force source's format.
    """

    push: Estimate
    pull: Estimate | None
    filter_s: float
    clock_offset_s: float
    tare_n: float
    rms_residual_n: float
    rig: str


def rig_force_stream(trial: Trial) -> Stream | None:
    """The force stream of the trial's ``force-csv`` source (scale or thrust stand), or None."""
    ids = {s.id for s in trial.sources if s.format == "force-csv"}
    streams = [s for s in trial.find(StreamKind.FORCE) if s.source in ids and s.samples]
    return streams[0] if streams else None


@dataclass(frozen=True)
class _Problem:
    grid: FloatArray
    s_push: FloatArray
    s_pull: FloatArray
    t_force: FloatArray
    y: FloatArray
    use_pull: bool
    use_push: bool

    def design(self, delta: float, tau: float) -> FloatArray:
        tq = self.t_force + delta
        cols = []
        if self.use_push:
            cols.append(np.interp(tq, self.grid, first_order(self.s_push, GRID_DT_S, tau)))
        if self.use_pull:
            cols.append(-np.interp(tq, self.grid, first_order(self.s_pull, GRID_DT_S, tau)))
        cols.append(np.ones_like(tq))
        return np.column_stack(cols)

    def solve(self, y: FloatArray, delta: float, tau: float) -> tuple[FloatArray, float]:
        x = self.design(delta, tau)
        coef = np.asarray(np.linalg.lstsq(x, y, rcond=None)[0], dtype=np.float64)
        r = y - x @ coef
        return coef, float(r @ r)


def _duct_speeds(trial: Trial, rpm: Stream) -> FloatArray:
    cols = [f"rpm{c}" for c in trial.meta.vehicle.duct_channels]
    missing = [c for c in cols if c not in rpm.data.columns]
    if missing:
        raise MetricsError(trial.meta.name, f"RPM stream {rpm.topic!r} has no duct columns "
                           f"{missing} (duct channels {trial.meta.vehicle.duct_channels})")
    return rpm.data[cols].to_numpy(np.float64)


def _problem(trial: Trial, force: Stream, rpm: Stream) -> _Problem:
    t_rpm = rpm.data["t"].to_numpy(np.float64)
    speeds = _duct_speeds(trial, rpm)
    ok = np.isfinite(t_rpm) & np.all(np.isfinite(speeds), axis=1)
    t_rpm, speeds = t_rpm[ok], speeds[ok]
    if t_rpm.size < 10:
        raise MetricsError(trial.meta.name, f"only {t_rpm.size} finite duct RPM samples")
    grid = uniform_grid(float(t_rpm[0]), float(t_rpm[-1]), GRID_DT_S)
    fine = np.column_stack([np.interp(grid, t_rpm, speeds[:, j])
                            for j in range(speeds.shape[1])])
    s_push = np.sum(np.maximum(fine, 0.0) ** 2, axis=1)
    s_pull = np.sum(np.minimum(fine, 0.0) ** 2, axis=1)
    t_f = force.data["t"].to_numpy(np.float64)
    fx = force.data["fx"].to_numpy(np.float64)
    keep = np.isfinite(t_f) & np.isfinite(fx)
    use_push = bool(np.max(speeds) > MIN_RPM)
    use_pull = bool(np.min(speeds) < -MIN_RPM)
    if not use_push:
        raise MetricsError(trial.meta.name, "the ducts never ran forward above "
                           f"{MIN_RPM:.0f} rpm in {rpm.topic or 'the RPM stream'}: "
                           "nothing to fit a push coefficient from")
    return _Problem(grid, s_push, s_pull, t_f[keep], fx[keep], use_pull, use_push)


def _coarse_delta(pb: _Problem) -> float:
    """Clock offset with the smallest residual at ``COARSE_TAU_S`` over every offset that keeps
    at least 60 % of the rig samples on the RPM log's span."""
    lo = pb.grid[0] - pb.t_force[-1]
    hi = pb.grid[-1] - pb.t_force[0]
    fp = first_order(pb.s_push, GRID_DT_S, COARSE_TAU_S)
    fn = first_order(pb.s_pull, GRID_DT_S, COARSE_TAU_S)
    best, best_delta = math.inf, 0.0
    for delta in np.arange(lo, hi, DELTA_STEP_S):
        tq = pb.t_force + delta
        inside = (tq >= pb.grid[0]) & (tq <= pb.grid[-1])
        if inside.sum() < 0.6 * tq.size:
            continue
        cols = [np.interp(tq[inside], pb.grid, fp)]
        if pb.use_pull:
            cols.append(-np.interp(tq[inside], pb.grid, fn))
        cols.append(np.ones(int(inside.sum())))
        x = np.column_stack(cols)
        y = pb.y[inside]
        coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        r = y - x @ coef
        score = float(r @ r) / float(inside.sum())
        if score < best:
            best, best_delta = score, float(delta)
    if not math.isfinite(best):
        raise MetricsError("rig", "the rig log and the RPM log do not overlap in time")
    return best_delta


def _nonlinear(pb: _Problem, y: FloatArray, start: tuple[float, float]) -> tuple[float, float]:
    def cost(z: FloatArray) -> float:
        return pb.solve(y, float(z[0]), float(math.exp(z[1])))[1]

    res = minimize(cost, np.array([start[0], math.log(start[1])]), method="Nelder-Mead",
                   options={"xatol": 1e-4, "fatol": 1e-12, "maxiter": 400})
    return float(res.x[0]), float(math.exp(res.x[1]))


def fit_rig(trial: Trial, replicates: int = DEFAULT_REPLICATES, seed: int = 0) -> RigFit:
    """Fit ``k_push`` (and ``k_pull`` when reversed) from one rig trial (module docstring).

    Raises:
        MetricsError: no ``force-csv`` source, no duct RPM, the ducts never ran, or the two
            logs do not overlap.
    """
    force = rig_force_stream(trial)
    if force is None:
        raise MetricsError(trial.meta.name, "no force source (a force-csv scale or thrust "
                           "stand) to fit the duct coefficients from")
    rpm = fcu_stream(trial, StreamKind.RPM, "esc_status")
    if rpm is None:
        raise MetricsError(trial.meta.name, "no RPM stream (esc_status) for the ducts")
    pb = _problem(trial, force, rpm)
    d0 = _coarse_delta(pb)
    # keep the rig samples that stay on the RPM span (margin 0.5 s) for every offset tried
    tq = pb.t_force + d0
    inside = (tq >= pb.grid[0] + 0.5) & (tq <= pb.grid[-1] - 0.5)
    pb = _Problem(pb.grid, pb.s_push, pb.s_pull, pb.t_force[inside], pb.y[inside],
                  pb.use_pull, pb.use_push)
    delta, tau = _nonlinear(pb, pb.y, (d0, COARSE_TAU_S))
    coef, sse = pb.solve(pb.y, delta, tau)
    fitted = pb.design(delta, tau) @ coef
    resid = pb.y - fitted
    period = float(np.median(np.diff(pb.t_force)))
    block = max(5, round(max(RIG_BLOCK_S, 5.0 * tau) / period))

    def refit(y: FloatArray) -> FloatArray:
        d, s = _nonlinear(pb, y, (delta, tau))
        return pb.solve(y, d, s)[0]

    boot = bootstrap(fitted, resid, block, refit, replicates, seed)
    n = int(pb.y.size)
    source = rig_force_stream(trial)
    rig = next((s.details.get("rig", s.format) for s in trial.sources
                if source is not None and s.id == source.source), "rig")
    srcs = (label(trial, force), label(trial, rpm))
    how = (f"least squares of the {rig} reading against k * sum(rpm^2) of both fans through a "
           f"fitted first-order instrument filter ({tau:.3f} s), clock offset ({delta:+.3f} s) "
           f"and tare; 95 % interval from {boot.shape[0]} moving-block bootstrap replicates "
           f"of the residuals (blocks {block * period:.2f} s)")

    def est(name: str, j: int) -> Estimate:
        col = boot[:, j]
        lo, hi = np.percentile(col, [2.5, 97.5])
        boot_est = Estimate(name=name, value=float(coef[j]), unit="N/rpm^2",
                            stderr=float(np.std(col, ddof=1)), ci95=(float(lo), float(hi)),
                            samples=n, sources=srcs, method=how)
        return with_type_b(boot_est, INSTRUMENT_ACCURACY_PCT / 100.0 / math.sqrt(3.0),
                           f"the instrument's accuracy (+-{INSTRUMENT_ACCURACY_PCT} % of "
                           "reading, uniform)")

    push = est("duct_push_k_n_per_rpm2", 0)
    pull = est("duct_pull_k_n_per_rpm2", 1) if pb.use_pull else None
    return RigFit(push=push, pull=pull, filter_s=tau, clock_offset_s=delta,
                  tare_n=float(coef[-1]), rms_residual_n=math.sqrt(sse / n), rig=str(rig))
