"""Force-rig analysis (paper Sec. IV-C): maximum push and pull from a scale or stand log.

Sign convention of rig force streams (schema): ``fx > 0`` = the vehicle pushes. Forces are
reported in newtons and in gram-force (1 g-f = 9.80665e-3 N, the standard definition, which is
what a scale reading in grams means).

The quad-mode comparison: a quadrotor tilted by ``theta`` that holds its weight ``m g`` with
collective thrust ``T`` produces ``T sin(theta)`` horizontally and ``T cos(theta) = m g``
vertically, so the same horizontal force F needs ``theta = atan(F / (m g))`` and
``T = sqrt(F^2 + (m g)^2)``. Pull gives a negative pitch (the paper's -24.0 deg). The ratio
``F / (m g)`` is computed in gram-force (F in g-f over m in g), so it does not depend on g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.base import MIN_SAMPLES, NotApplicable, Window

__all__ = [
    "GRAM_FORCE_N",
    "EquivalentTilt",
    "RigForces",
    "equivalent_tilt",
    "grams_force",
    "relative_difference_percent",
    "rig_forces",
]

#: One gram-force in newtons (standard gravity 9.80665 m/s^2).
GRAM_FORCE_N = 9.80665e-3


def grams_force(force_n: float) -> float:
    """Newtons to gram-force."""
    return force_n / GRAM_FORCE_N


@dataclass(frozen=True)
class EquivalentTilt:
    """Quad-mode pitch (deg, + = forward push) and collective thrust (N and g-f) for a force."""

    force_n: float
    pitch_deg: float
    thrust_n: float
    thrust_g: float


def equivalent_tilt(force_n: float, mass_kg: float) -> EquivalentTilt:
    """Pitch a quadrotor of ``mass_kg`` needs to make ``force_n`` horizontally (signed)."""
    if not mass_kg > 0:
        raise MetricsError("equivalent_tilt", f"mass {mass_kg} kg must be > 0")
    weight_n = mass_kg * 1000.0 * GRAM_FORCE_N
    pitch = math.degrees(math.atan2(force_n, weight_n))
    thrust = math.hypot(force_n, weight_n)
    return EquivalentTilt(force_n, pitch, thrust, grams_force(thrust))


def relative_difference_percent(value: float, reference: float) -> float:
    """``|value - reference| / |reference| * 100`` (the paper's 0.37 %: scale vs stand)."""
    if reference == 0:
        raise MetricsError("relative_difference", "reference value is 0")
    return abs(value - reference) / abs(reference) * 100.0


@dataclass(frozen=True)
class RigForces:
    """Largest push (fx > 0) and pull (fx < 0, reported positive) of a rig log."""

    max_push_n: float
    max_pull_n: float
    max_push_g: float
    max_pull_g: float
    push_tilt: EquivalentTilt
    pull_tilt: EquivalentTilt
    samples: int
    source: str = ""


def rig_forces(
    force: pd.DataFrame, mass_kg: float, window: Window | None = None, source: str = "",
    smooth_s: float = 0.0,
) -> RigForces | NotApplicable:
    """Maximum push and pull of a rig force frame (column ``fx``) inside ``window``.

    Args:
        smooth_s: optional centred moving-average length (s) applied before taking maxima,
            for a noisy load cell; 0 takes the raw samples, as a scale's display would.
    """
    part = Window.of(window).clip(force)
    fx = part["fx"].to_numpy(np.float64)
    ok = np.isfinite(fx)
    if ok.sum() < MIN_SAMPLES:
        return NotApplicable(f"only {int(ok.sum())} finite rig readings (fx) in the window")
    f = fx[ok]
    if smooth_s > 0:
        t = part["t"].to_numpy(np.float64)[ok]
        n = max(1, round(smooth_s / max(float(np.median(np.diff(t))), 1e-9)))
        f = np.convolve(f, np.ones(n) / n, mode="same")
    push = max(float(f.max()), 0.0)
    pull = max(float(-f.min()), 0.0)
    return RigForces(push, pull, grams_force(push), grams_force(pull),
                     equivalent_tilt(push, mass_kg), equivalent_tilt(-pull, mass_kg),
                     int(ok.sum()), source)
