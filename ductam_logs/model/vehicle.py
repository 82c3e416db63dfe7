"""The vehicle parameters and the rules that follow from them: which actuator channel drives
which rotor or duct, how a PWM pulse becomes a normalized command, and which values are plausible.

Every parser and writer uses these rules; none re-derives them (ULog ``actuator_outputs``, ROS
``RCOut`` / ``ActuatorOutputs``, the simulator's writers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import ModelError

__all__ = ["ACTUATOR_COLUMNS", "MAX_CHANNEL", "ROTOR_COLUMNS", "SCALAR_LIMITS", "VehicleParams"]

FloatArray = npt.NDArray[np.float64]

#: Number of actuator columns: u1..u4 / rpm1..rpm4 are rotors T1..T4, u5, u6 / rpm5, rpm6 the
#: ducted fans T5, T6.
ACTUATOR_COLUMNS = 6
ROTOR_COLUMNS = 4

#: Highest 1-based channel a setting may name: PX4's ``actuator_outputs`` has 16 outputs, the
#: widest output array of the formats read (ESC arrays hold 8 or 12).
MAX_CHANNEL = 16

#: Upper bound (inclusive; every scalar must also be finite and > 0) of each scalar setting, in
#: the field's unit. Generous: they catch unit mistakes (grams for kg) and junk (1e300).
SCALAR_LIMITS: dict[str, float] = {
    "mass_kg": 100.0,
    "duct_height_m": 10.0,
    "size_m": 10.0,
    "rotor_thrust_n_per_rpm2": 1e-3,
    "duct_push_n_per_rpm2": 1e-3,
    "duct_pull_n_per_rpm2": 1e-3,
    "gravity_m_s2": 100.0,
    "pwm_min_us": 10_000.0,
    "pwm_max_us": 10_000.0,
    "duct_pwm_center_us": 10_000.0,
    "max_rotor_rpm": 1e6,
    "max_duct_rpm": 1e6,
}


def _check_scalar(name: str, value: object) -> None:
    where = f"vehicle.{name}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(where, f"{value!r} is not a number")
    if not math.isfinite(value):
        raise ModelError(where, f"{value!r} is not a finite number")
    if value <= 0:
        raise ModelError(where, f"{value!r} must be positive")
    if value > SCALAR_LIMITS[name]:
        raise ModelError(where, f"{value!r} is above the plausible maximum "
                         f"{SCALAR_LIMITS[name]:g}")


def _check_channels(name: str, value: tuple[object, ...]) -> None:
    for c in value:
        if isinstance(c, bool) or not isinstance(c, int):
            raise ModelError(f"vehicle.{name}", f"{list(value)!r}: channel {c!r} is not an "
                             "integer")
        if not 1 <= c <= MAX_CHANNEL:
            raise ModelError(f"vehicle.{name}", f"{list(value)!r}: channel {c} is outside "
                             f"1..{MAX_CHANNEL} (channels are 1-based)")


@dataclass(frozen=True)
class VehicleParams:
    """Vehicle settings used by parsers (channel mapping, PWM) and metrics (thrust model).

    Defaults are DuctAM's (paper Sec. II and IV; values the paper does not give are the
    simulator's documented choices, see ``ductam_logs/sim/params.py``). Construction checks
    every value (:data:`SCALAR_LIMITS`, channels in 1..:data:`MAX_CHANNEL`, six distinct
    channels, ``pwm_min_us <= duct_pwm_center_us < pwm_max_us``) and raises
    :class:`~ductam_logs.errors.ModelError` naming ``vehicle.<field>`` and the value.

    Attributes:
        mass_kg: total mass (paper: 0.987 kg).
        rotor_channels: 1-based actuator output / ESC indices of rotors T1..T4.
        duct_channels: 1-based indices of ducted fans T5, T6.
        duct_height_m: height of the ducts' thrust line above the CoM, h_d (paper: 0.01 m).
        size_m: frame size x, y, z (paper: 230 x 220 x 130 mm).
        rotor_thrust_n_per_rpm2: rotor thrust T = k * rpm^2 (N / rpm^2).
        duct_push_n_per_rpm2: one duct's thrust for positive rpm (N / rpm^2).
        duct_pull_n_per_rpm2: one duct's thrust magnitude for negative rpm (N / rpm^2).
        gravity_m_s2: local gravity.
        pwm_min_us / pwm_max_us: PWM range of ``actuator_outputs`` (rotors: min = 0, max = 1).
        duct_pwm_center_us: PWM of a stopped bidirectional duct ESC; ducts map
            ``(pwm - center) / (max - center)`` to -1..1 (negative = reversed, pull).
        max_rotor_rpm / max_duct_rpm: speeds at full command (used to judge RPM plausibility).
    """

    mass_kg: float = 0.987
    rotor_channels: tuple[int, int, int, int] = (1, 2, 3, 4)
    duct_channels: tuple[int, int] = (5, 6)
    duct_height_m: float = 0.01
    size_m: tuple[float, float, float] = (0.230, 0.220, 0.130)
    rotor_thrust_n_per_rpm2: float = 8.26e-9
    duct_push_n_per_rpm2: float = 3.311e-9
    duct_pull_n_per_rpm2: float = 1.063e-9
    gravity_m_s2: float = 9.81
    pwm_min_us: float = 1000.0
    pwm_max_us: float = 2000.0
    duct_pwm_center_us: float = 1500.0
    max_rotor_rpm: float = 33000.0
    max_duct_rpm: float = 45000.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_channels"):
                _check_channels(f.name, value)
            elif isinstance(value, tuple):
                for v in value:
                    _check_scalar(f.name, v)
            else:
                _check_scalar(f.name, value)
        if len(set(self.actuator_channels)) != ACTUATOR_COLUMNS:
            raise ModelError("vehicle.duct_channels",
                             f"rotor channels {list(self.rotor_channels)} and duct channels "
                             f"{list(self.duct_channels)} must be {ACTUATOR_COLUMNS} distinct "
                             "channels")
        if not self.pwm_min_us <= self.duct_pwm_center_us < self.pwm_max_us:
            raise ModelError("vehicle.duct_pwm_center_us",
                             f"pwm_min_us {self.pwm_min_us:g} <= duct_pwm_center_us "
                             f"{self.duct_pwm_center_us:g} < pwm_max_us {self.pwm_max_us:g} "
                             "does not hold")

    # ----------------------------------------------------------------- channels and commands
    @property
    def actuator_channels(self) -> tuple[int, ...]:
        """The 1-based channel of each actuator column u1..u6 / rpm1..rpm6 (rotors, then ducts)."""
        return (*self.rotor_channels, *self.duct_channels)

    @staticmethod
    def is_duct(column: int) -> bool:
        """Whether actuator column ``column`` (1..6) is a ducted fan (5, 6) or a rotor (1..4)."""
        if not 1 <= column <= ACTUATOR_COLUMNS:
            raise ModelError("actuator column", f"{column} is outside 1..{ACTUATOR_COLUMNS}")
        return column > ROTOR_COLUMNS

    def command_from_pwm(self, pwm_us: npt.ArrayLike, column: int) -> FloatArray:
        """Normalized command of actuator column ``column`` (1..6) from PWM pulses (us).

        Rotors ``(pwm - pwm_min) / (pwm_max - pwm_min)`` (0..1); bidirectional ducts
        ``(pwm - center) / (pwm_max - center)`` (-1..1, negative = reversed, pull). Not clipped
        (PX4's disarmed value, e.g. 900 us, shows as slightly negative); NaN stays NaN.
        """
        pwm = np.asarray(pwm_us, dtype=np.float64)
        zero = self.duct_pwm_center_us if self.is_duct(column) else self.pwm_min_us
        return np.asarray((pwm - zero) / (self.pwm_max_us - zero), dtype=np.float64)

    def pwm_from_command(self, command: npt.ArrayLike, column: int) -> FloatArray:
        """PWM pulses (us) of actuator column ``column`` for normalized commands: the inverse
        of :meth:`command_from_pwm`."""
        u = np.asarray(command, dtype=np.float64)
        zero = self.duct_pwm_center_us if self.is_duct(column) else self.pwm_min_us
        return np.asarray(zero + u * (self.pwm_max_us - zero), dtype=np.float64)
