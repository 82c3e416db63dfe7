"""Rotors and ducted fans: command -> speed (first-order spool-up lag) -> thrust (k rpm^2).

Commands are normalized ``u = rpm_target / max_rpm`` (rotors 0..1, ducts -1..1, negative =
reversed). The ESC follows the target speed with a first-order lag, discretized exactly
(``rpm += (target - rpm) (1 - exp(-dt / tau))``). Thrust is ``k rpm^2`` for the rotors and
``k_push rpm^2`` / ``-k_pull rpm^2`` for the ducts (Sec. II; coefficients in
:mod:`ductam_logs.sim.params`), times ``(1 + noise)`` with the seeded thrust noise.

The output stage :func:`rotor_command` / :func:`duct_command` inverts the model for the mixers:
thrust (N) -> command, with the saturation (idle speed, full speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.sim.params import ActuatorParams

FloatArray = npt.NDArray[np.float64]

__all__ = ["Actuators", "duct_command", "rotor_command", "thrust_from_rpm"]


def rotor_command(thrust_n: FloatArray, act: ActuatorParams) -> FloatArray:
    """Normalized rotor commands (n, 4) for desired thrusts (n, 4) N, saturated to
    [idle, max] speed."""
    rpm = np.sqrt(np.maximum(thrust_n, 0.0) / act.rotor_k_n_per_rpm2)
    return np.minimum(np.maximum(rpm, act.rotor_idle_rpm), act.rotor_max_rpm) / act.rotor_max_rpm


def duct_command(thrust_frac: FloatArray) -> FloatArray:
    """Normalized duct commands from normalized thrust commands (-1..1, fraction of full push
    for positive, of full pull for negative): ``u = sign * sqrt(|frac|)`` (thrust ~ rpm^2)."""
    frac = np.minimum(np.maximum(thrust_frac, -1.0), 1.0)
    return np.sign(frac) * np.sqrt(np.abs(frac))


def thrust_from_rpm(rpm: FloatArray, act: ActuatorParams) -> FloatArray:
    """Thrusts (n, 6) N from speeds (n, 6) rpm (ducts signed; reversed ducts pull)."""
    out = np.empty_like(rpm)
    r = rpm[:, :4]
    np.multiply(r, r, out=out[:, :4])
    out[:, :4] *= act.rotor_k_n_per_rpm2
    d = rpm[:, 4:]
    out[:, 4:] = np.where(d >= 0.0, act.duct_push_k_n_per_rpm2, act.duct_pull_k_n_per_rpm2) \
        * d * np.abs(d)
    return out


@dataclass
class Actuators:
    """Speed state of the six ESCs of ``n`` runs (mutable, owned by the loop).

    Attributes:
        rpm: (n, 6) current speeds, rpm (ducts signed).
    """

    rpm: FloatArray
    params: ActuatorParams
    dt: float

    def __post_init__(self) -> None:
        self._alpha = np.empty(6)
        self._alpha[:4] = 1.0 - math.exp(-self.dt / self.params.rotor_tau_s)
        self._alpha[4:] = 1.0 - math.exp(-self.dt / self.params.duct_tau_s)
        max_rpm = np.empty(6)
        max_rpm[:4] = self.params.rotor_max_rpm
        max_rpm[4:] = self.params.duct_max_rpm
        # the constants as (n, ...) rows (same values; same-shape loops are the cheap ones)
        n = self.rpm.shape[0]
        self._max_rpm = np.tile(max_rpm, (n, 1))
        self._alpha_n = np.tile(self._alpha, (n, 1))
        self._k_rotor_n = np.full((n, 4), self.params.rotor_k_n_per_rpm2)
        self._k_push_n = np.full((n, 2), self.params.duct_push_k_n_per_rpm2)
        self._k_pull_n = np.full((n, 2), self.params.duct_pull_k_n_per_rpm2)
        self._zero_n2 = np.zeros((n, 2))

    @classmethod
    def at_rest(cls, n: int, params: ActuatorParams, dt: float,
                hover_thrust_n: float = 0.0) -> Actuators:
        """Rotors spinning at the speed that gives ``hover_thrust_n`` each, ducts stopped."""
        rpm = np.zeros((n, 6))
        rpm[:, :4] = max(math.sqrt(hover_thrust_n / params.rotor_k_n_per_rpm2),
                         params.rotor_idle_rpm)
        return cls(rpm=rpm, params=params, dt=dt)

    def step(self, command: FloatArray, noise_rel: FloatArray) -> FloatArray:
        """Follow ``command`` (n, 6) for one step; return the thrusts (n, 6) N.

        Args:
            noise_rel: (n, 6) relative thrust perturbation (0 = none).
        """
        return self.step_gain(command, 1.0 + noise_rel)

    def step_gain(self, command: FloatArray, gain: FloatArray) -> FloatArray:
        """:meth:`step` with the thrust factor ``gain = 1 + noise_rel`` (n, 6) given (the loop
        holds it between disturbance updates)."""
        p = self.params
        target = command * self._max_rpm
        duct = command[:, 4:]
        dead = np.abs(duct) < p.duct_deadband
        if np.count_nonzero(dead):
            target[:, 4:][dead] = 0.0
        rpm = self.rpm
        rpm = self.rpm = rpm + (target - rpm) * self._alpha_n
        # thrust_from_rpm with the (n, ...) constants
        thrust = np.empty_like(rpm)
        r = rpm[:, :4]
        thrust[:, :4] = self._k_rotor_n * (r * r)
        d = rpm[:, 4:]
        thrust[:, 4:] = (np.where(d >= self._zero_n2, self._k_push_n, self._k_pull_n) * d) \
            * np.abs(d)
        return thrust * gain
