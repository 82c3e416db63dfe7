"""VehicleParams: the PWM rule, the channel map and the plausibility checks, once for all."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ductam_logs.errors import ModelError
from ductam_logs.model import VehicleParams
from ductam_logs.model.frames import ATTITUDE_COLUMNS, attitude_columns, quat_from_euler_zyx
from ductam_logs.model.schema import COLUMNS, StreamKind


def test_pwm_rule_rotors_and_bidirectional_ducts() -> None:
    v = VehicleParams(pwm_min_us=1100.0, pwm_max_us=1900.0, duct_pwm_center_us=1500.0)
    pwm = np.array([1100.0, 1500.0, 1900.0, 900.0, np.nan])
    np.testing.assert_allclose(v.command_from_pwm(pwm, 1), [0.0, 0.5, 1.0, -0.25, np.nan])
    np.testing.assert_allclose(v.command_from_pwm(pwm, 6), [-1.0, 0.0, 1.0, -1.5, np.nan])
    for column in range(1, 7):
        u = v.command_from_pwm(pwm, column)
        np.testing.assert_allclose(v.pwm_from_command(u, column), pwm)
    assert [VehicleParams.is_duct(c) for c in range(1, 7)] == [False] * 4 + [True] * 2
    with pytest.raises(ModelError):
        VehicleParams.is_duct(7)


def test_channel_map_is_rotors_then_ducts() -> None:
    v = VehicleParams(rotor_channels=(4, 5, 6, 7), duct_channels=(8, 1))
    assert v.actuator_channels == (4, 5, 6, 7, 8, 1)


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"mass_kg": math.nan}, "vehicle.mass_kg: nan is not a finite number"),
    ({"mass_kg": math.inf}, "vehicle.mass_kg: inf is not a finite number"),
    ({"mass_kg": 1e300}, "vehicle.mass_kg: 1e+300 is above the plausible maximum 100"),
    ({"mass_kg": 987.0}, "above the plausible maximum"),           # grams given as kg
    ({"mass_kg": -1.0}, "must be positive"),
    ({"size_m": (0.2, math.nan, 0.1)}, "vehicle.size_m: nan"),
    ({"duct_channels": (0, -5)}, "vehicle.duct_channels: [0, -5]: channel 0 is outside 1..16"),
    ({"duct_channels": ("a", "b")}, "channel 'a' is not an integer"),
    ({"duct_channels": (5.0, 6)}, "channel 5.0 is not an integer"),
    ({"duct_channels": (1, 6)}, "must be 6 distinct channels"),
    ({"pwm_max_us": 1500.0}, "duct_pwm_center_us 1500 < pwm_max_us 1500 does not hold"),
    ({"gravity_m_s2": True}, "True is not a number"),
])
def test_implausible_settings_are_refused_naming_field_and_value(kwargs: dict[str, object],
                                                                 needle: str) -> None:
    with pytest.raises(ModelError) as err:
        VehicleParams(**kwargs)  # type: ignore[arg-type]
    assert needle in str(err.value)


def test_attitude_columns_are_the_schema_columns_and_euler_from_the_quaternion() -> None:
    rpy = np.array([[0.1, -0.2, 0.3], [0.0, 0.5, -2.0]])
    q = quat_from_euler_zyx(rpy[:, 0], rpy[:, 1], rpy[:, 2])
    cols = attitude_columns(q)
    assert tuple(cols) == ATTITUDE_COLUMNS
    assert tuple(c.name for c in COLUMNS[StreamKind.ATTITUDE][1:]) == ATTITUDE_COLUMNS
    np.testing.assert_allclose(np.column_stack([cols["roll"], cols["pitch"], cols["yaw"]]), rpy,
                               atol=1e-12)
    given = attitude_columns(q, rpy + 1.0)                      # exact angles pass through
    np.testing.assert_array_equal(given["yaw"], rpy[:, 2] + 1.0)
    nan = attitude_columns(np.full((1, 4), np.nan))
    assert all(math.isnan(nan[c][0]) for c in ATTITUDE_COLUMNS)
