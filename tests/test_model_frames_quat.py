"""Fast rotation helpers (quaternion products, closed-form Euler) against the scipy routes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ductam_logs.model.frames import (
    FrameConvention,
    conversion_for,
    euler_zyx_from_quat,
    matrix_from_quat,
    quat_from_euler_zyx,
    quat_from_matrix,
)


@pytest.mark.parametrize("conv", list(FrameConvention))
def test_quaternions_equal_the_matrix_route(conv: FrameConvention) -> None:
    c = conversion_for(conv)
    rng = np.random.default_rng(3)
    q = rng.normal(size=(500, 4)) * rng.uniform(0.5, 2.0, (500, 1))  # not unit on purpose
    q[:4] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, -1], [0.5, -0.5, 0.5, -0.5]]  # w = 0 signs
    expected = quat_from_matrix(c.world_matrix @ matrix_from_quat(q) @ c.body_matrix.T)
    np.testing.assert_allclose(c.quaternions(q), expected, atol=1e-12)


def test_quaternions_keep_nan_and_zero_rows_nan() -> None:
    c = conversion_for(FrameConvention.NED_FLIP)
    h = np.sqrt(0.5)
    q = np.array([[2 * h, 0, 0, 2 * h], [np.nan, 0, 0, 0], [0, 0, 0, 0]])  # yaw +90 deg, norm 2
    out = c.quaternions(q)
    np.testing.assert_allclose(out[0], [h, 0, 0, -h], atol=1e-15)  # flip: yaw -90 deg, unit
    assert np.isnan(out[1:]).all()


@pytest.mark.filterwarnings("ignore:Gimbal lock detected")
def test_euler_zyx_equals_scipy_including_near_gimbal_lock() -> None:
    rng = np.random.default_rng(5)
    q = rng.normal(size=(2000, 4)) * 3.0
    pitch = np.array([np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-3, np.pi / 2 - 0.02, 1.5707])
    q[: pitch.size] = quat_from_euler_zyx(0.3, pitch, -1.2)
    expected = Rotation.from_quat(q, scalar_first=True).as_euler("ZYX")[:, ::-1]
    ours = euler_zyx_from_quat(q)
    # compare the rotations the angles describe (roll/yaw split is arbitrary at the lock)
    np.testing.assert_allclose(matrix_from_quat(quat_from_euler_zyx(*ours.T)),
                               matrix_from_quat(quat_from_euler_zyx(*expected.T)), atol=1e-9)
    regular = np.abs(expected[:, 1]) < np.deg2rad(89)
    np.testing.assert_allclose(ours[regular], expected[regular], atol=1e-12)
    assert np.isnan(euler_zyx_from_quat(np.array([[np.nan, 0, 0, 1.0], [0, 0, 0, 0]]))).all()
