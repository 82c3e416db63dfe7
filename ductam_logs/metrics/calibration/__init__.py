"""Calibration from a lab's own logs (``ductam-report calibrate``): duct thrust coefficients
and spool-up from force-rig trials, the rotor coefficient or the mass from hover segments.

Modules: :mod:`.rig` (duct k from scale / stand), :mod:`.spool` (duct tau), :mod:`.hover`
(k_r / m), :mod:`.estimate` (values with uncertainty, combining trials), :mod:`.bootstrap`,
:mod:`.toml_out` (PARAMS.toml). Depends on model + metrics only (never on the simulator).
See docs/calibration.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.calibration.bootstrap import DEFAULT_REPLICATES
from ductam_logs.metrics.calibration.estimate import Estimate, combine, with_type_b
from ductam_logs.metrics.calibration.hover import HoverFit, fit_hover
from ductam_logs.metrics.calibration.rig import fit_rig, rig_force_stream
from ductam_logs.metrics.calibration.spool import fit_spool
from ductam_logs.model.trial import Task, Trial

#: Accelerometer bias allowed for in k_r / m, m/s^2 (uniform +-; a calibrated MEMS IMU).
ACCEL_BIAS_M_S2 = 0.05

__all__ = ["Calibration", "CalibrationInput", "Estimate", "FitNote", "calibrate"]


@dataclass(frozen=True)
class CalibrationInput:
    """One trial and the label errors and provenance use for it (its path)."""

    label: str
    trial: Trial


@dataclass(frozen=True)
class FitNote:
    """Per-trial diagnostics of one fit (nuisance parameters, residuals)."""

    trial: str
    kind: str
    values: Mapping[str, float]


@dataclass(frozen=True)
class Calibration:
    """Fitted ``parameters``, ``assumed`` values, per-trial ``fits`` and ``warnings``."""

    parameters: tuple[Estimate, ...]
    assumed: tuple[Estimate, ...]
    fits: tuple[FitNote, ...]
    warnings: tuple[str, ...] = field(default_factory=tuple)


def _is_rig(trial: Trial) -> bool:
    return rig_force_stream(trial) is not None


def _wrap(label: str, err: MetricsError) -> MetricsError:
    return MetricsError(label, err.reason)


def _ratio_estimate(fits: Sequence[tuple[str, HoverFit]]) -> Estimate:
    parts = []
    for label, f in fits:
        lo, hi = np.percentile(f.replicates, [2.5, 97.5])
        parts.append(Estimate(
            name="rotor_k_over_mass", value=f.ratio, unit="N/(rpm^2 kg)",
            stderr=float(np.std(f.replicates, ddof=1)), ci95=(float(lo), float(hi)),
            samples=f.samples, sources=f.sources,
            method=f"mean of accelerometer f_z / sum rpm^2 over {f.hover_s:.1f} s of hover "
                   f"in {label}; 95 % interval from {f.replicates.size} moving-block bootstrap "
                   "replicates (1 s blocks)"))
    ratio = combine(parts)[0]
    g = fits[0][1].gravity_m_s2
    return with_type_b(ratio, ACCEL_BIAS_M_S2 / g / math.sqrt(3.0),
                       f"an accelerometer bias (+-{ACCEL_BIAS_M_S2} m/s^2, uniform)")


def _scaled(base: Estimate, name: str, unit: str, factor: float, inverse: bool,
            method: str) -> Estimate:
    """``factor * base`` (or ``factor / base``) with its interval mapped the same way."""
    if inverse:
        value, lo, hi = factor / base.value, factor / base.ci95[1], factor / base.ci95[0]
        se = factor * base.stderr / base.value ** 2
    else:
        value, lo, hi = factor * base.value, factor * base.ci95[0], factor * base.ci95[1]
        se = factor * base.stderr
    return Estimate(name=name, value=value, unit=unit, stderr=se, ci95=(lo, hi),
                    samples=base.samples, sources=base.sources, method=method)


def calibrate(inputs: Sequence[CalibrationInput], mass_kg: float | None = None,
              rotor_k_n_per_rpm2: float | None = None,
              replicates: int = DEFAULT_REPLICATES, seed: int = 0) -> Calibration:
    """Fit what the trials allow (module docstring; docs/calibration.md).

    Rig trials (a ``force-csv`` source) give the duct coefficients and the spool-up; the
    other trials give ``k_r / m`` from their hover samples, turned into ``k_r`` with the
    assumed mass (``mass_kg``, else the first flight trial's ``[vehicle] mass_kg``) or into
    the mass with an assumed ``rotor_k_n_per_rpm2``.

    Raises:
        MetricsError: (``error: TRIAL: reason``) a force-rig trial without a force source, a
            trial with nothing to fit, or both ``mass_kg`` and ``rotor_k_n_per_rpm2`` given.
    """
    if not inputs:
        raise MetricsError("calibrate", "no trials given")
    if mass_kg is not None and rotor_k_n_per_rpm2 is not None:
        raise MetricsError("calibrate", "give the mass or the rotor coefficient, not both: "
                           "hover identifies only their ratio")
    push, pull, tau = [], [], []
    hovers: list[tuple[str, HoverFit]] = []
    notes: list[FitNote] = []
    flight_mass: float | None = None
    for item in inputs:
        trial = item.trial
        try:
            if _is_rig(trial):
                rf = fit_rig(trial, replicates, seed)
                sf = fit_spool(trial, replicates, seed)
                push.append(rf.push)
                if rf.pull is not None:
                    pull.append(rf.pull)
                tau.append(sf.tau)
                notes.append(FitNote(item.label, f"rig ({rf.rig})", {
                    "filter_s": rf.filter_s, "clock_offset_s": rf.clock_offset_s,
                    "tare_n": rf.tare_n, "rms_residual_n": rf.rms_residual_n}))
                notes.append(FitNote(item.label, "spool-up", {
                    "full_speed_rpm": sf.full_speed_rpm,
                    "rms_residual_rpm": sf.rms_residual_rpm}))
            elif trial.meta.task is Task.FORCE_RIG:
                raise MetricsError(trial.meta.name, "no force source (a force-csv scale or "
                                   "thrust-stand file in trial.toml) on a force-rig trial")
            else:
                hf = fit_hover(trial, replicates, seed)
                hovers.append((item.label, hf))
                flight_mass = trial.meta.vehicle.mass_kg if flight_mass is None \
                    else flight_mass
                notes.append(FitNote(item.label, "hover", {
                    "rotor_k_over_mass": hf.ratio, "hover_s": hf.hover_s,
                    "samples": float(hf.samples), "gravity_m_s2": hf.gravity_m_s2}))
        except MetricsError as err:
            raise _wrap(item.label, err) from err
    params: list[Estimate] = []
    warnings: list[str] = []
    for group in (push, pull, tau):
        if group:
            est, birge = combine(group)
            params.append(est)
            if birge > 1.0:
                warnings.append(f"{est.name}: the trials disagree (Birge ratio {birge:.2f}); "
                                "uncertainty widened")
    assumed: list[Estimate] = []
    if hovers:
        ratio = _ratio_estimate(hovers)
        if rotor_k_n_per_rpm2 is not None:
            k = rotor_k_n_per_rpm2
            assumed.append(Estimate("rotor_k_n_per_rpm2", k, "N/rpm^2", 0.0, (k, k), 0,
                                    ("--rotor-k",), "assumed (given), not fitted", False))
            params.append(_scaled(ratio, "mass_kg", "kg", k, True,
                                  f"assumed rotor coefficient / fitted k_r/m ({ratio.method})"))
        else:
            m = mass_kg if mass_kg is not None else float(flight_mass or 0.0)
            where = "--mass-kg" if mass_kg is not None else "trial.toml [vehicle] mass_kg"
            assumed.append(Estimate("mass_kg", m, "kg", 0.0, (m, m), 0, (where,),
                                    "assumed, not fitted (hover gives only k_r / m)", False))
            params.append(_scaled(ratio, "rotor_k_n_per_rpm2", "N/rpm^2", m, False,
                                  f"assumed mass x fitted k_r/m ({ratio.method})"))
        params.append(ratio)
    return Calibration(parameters=tuple(params), assumed=tuple(assumed), fits=tuple(notes),
                       warnings=tuple(warnings))
