"""One calibrated value with its uncertainty and provenance (the unit of ``calibrate``'s output).

Uncertainty: every fit here is repeated on moving-block bootstrap resamples of its residuals
(blocks long enough to keep the residuals' correlation, see :mod:`.bootstrap`); ``stderr`` is
the standard deviation of the bootstrap estimates and ``ci95`` their 2.5 / 97.5 percentiles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Estimate", "combine", "with_type_b"]


@dataclass(frozen=True)
class Estimate:
    """A fitted (or assumed) parameter.

    Attributes:
        name: simulator parameter name (``ductam_logs/sim/params.py``), e.g.
            ``duct_push_k_n_per_rpm2``.
        value: point estimate in ``unit``.
        unit: e.g. ``"N/rpm^2"`` (per fan / per rotor), ``"s"``, ``"kg"``.
        stderr: bootstrap standard error, same unit (0 for an assumed value).
        ci95: (low, high) 95 % bootstrap percentile interval, same unit.
        samples: number of samples the fit used (summed over trials).
        sources: where it came from, ``"TRIAL: source/topic ..."`` strings.
        method: one sentence on how it was fitted (or that it was assumed).
        fitted: False for a value that was assumed, not fitted.
    """

    name: str
    value: float
    unit: str
    stderr: float
    ci95: tuple[float, float]
    samples: int
    sources: tuple[str, ...]
    method: str
    fitted: bool = True

    @property
    def relative_width(self) -> float:
        """Width of the 95 % interval over the value (nan for a zero value)."""
        return (self.ci95[1] - self.ci95[0]) / abs(self.value) if self.value else math.nan


def with_type_b(est: Estimate, rel_std: float, why: str) -> Estimate:
    """``est`` with a stated (type B) relative standard uncertainty ``rel_std`` added: in
    quadrature to ``stderr``, and to each side of the interval as ``1.96 * rel_std * value``
    in quadrature with that side's bootstrap half-width."""
    b = abs(est.value) * rel_std
    lo, hi = est.ci95
    return Estimate(
        name=est.name, value=est.value, unit=est.unit, stderr=math.hypot(est.stderr, b),
        ci95=(est.value - math.hypot(est.value - lo, 1.96 * b),
              est.value + math.hypot(hi - est.value, 1.96 * b)),
        samples=est.samples, sources=est.sources,
        method=f"{est.method}; plus {100 * rel_std:.2g} % (1 sigma) for {why}",
        fitted=est.fitted)


def combine(parts: Sequence[Estimate]) -> tuple[Estimate, float]:
    """Inverse-variance mean of per-trial estimates of one parameter, and the Birge ratio.

    When the trials disagree beyond their own uncertainties (Birge ratio
    ``sqrt(chi^2 / (n - 1)) > 1``) the combined standard error and interval are widened by that
    ratio, so the stated uncertainty covers the spread between trials. One part is returned
    unchanged (ratio 1).
    """
    if len(parts) == 1:
        return parts[0], 1.0
    values = np.array([p.value for p in parts])
    se = np.array([max(p.stderr, 1e-300) for p in parts])
    w = 1.0 / se ** 2
    mean = float(np.sum(w * values) / np.sum(w))
    se_mean = float(1.0 / math.sqrt(float(np.sum(w))))
    chi2 = float(np.sum(w * (values - mean) ** 2))
    birge = max(1.0, math.sqrt(chi2 / (len(parts) - 1)))
    half = 1.96 * se_mean * birge
    first = parts[0]
    method = (f"inverse-variance mean of {len(parts)} per-trial fits ({first.method})"
              + (f"; the trials disagree (Birge ratio {birge:.2f}), uncertainty widened by it"
                 if birge > 1.0 else ""))
    out = Estimate(name=first.name, value=mean, unit=first.unit, stderr=se_mean * birge,
                   ci95=(mean - half, mean + half), samples=sum(p.samples for p in parts),
                   sources=tuple(s for p in parts for s in p.sources), method=method)
    return out, birge
