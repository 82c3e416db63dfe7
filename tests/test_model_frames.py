"""Frame conventions and rotation helpers, against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from ductam_logs.model.frames import (
    FrameConvention,
    conversion_for,
    euler_zyx_from_quat,
    matrix_from_quat,
    normalize_quat,
    quat_from_euler_xyz,
    quat_from_euler_zyx,
    quat_from_rotvec,
)

RNG = np.random.default_rng(7)


def test_positive_pitch_tilts_thrust_forward() -> None:
    """Paper convention: + pitch tilts body z (thrust) towards + world x (push)."""
    q = quat_from_euler_zyx(0.0, np.deg2rad(54.3), 0.0)
    z_body_in_world = matrix_from_quat(q)[0] @ np.array([0.0, 0.0, 1.0])
    assert z_body_in_world[0] > 0.8
    assert z_body_in_world[2] == pytest.approx(np.cos(np.deg2rad(54.3)))


def test_euler_round_trip() -> None:
    rpy = np.column_stack([RNG.uniform(-1, 1, 50), RNG.uniform(-1.2, 1.2, 50),
                           RNG.uniform(-3, 3, 50)])
    q = quat_from_euler_zyx(rpy[:, 0], rpy[:, 1], rpy[:, 2])
    np.testing.assert_allclose(euler_zyx_from_quat(q), rpy, atol=1e-12)


@pytest.mark.parametrize("conv", list(FrameConvention))
def test_conversions_are_proper_rotations(conv: FrameConvention) -> None:
    c = conversion_for(conv)
    for m in (c.world_matrix, c.body_matrix):
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(m) == pytest.approx(1.0)


def test_ned_flip_negates_pitch_and_yaw() -> None:
    rpy_ned = np.array([[0.1, 0.2, 0.3], [-0.4, 0.05, -2.5]])
    q_ned = quat_from_euler_zyx(rpy_ned[:, 0], rpy_ned[:, 1], rpy_ned[:, 2])
    rpy = euler_zyx_from_quat(conversion_for("ned_flip").quaternions(q_ned))
    np.testing.assert_allclose(rpy, rpy_ned * np.array([1, -1, -1]), atol=1e-12)


def test_ned_to_enu_yaw_is_quarter_turn_minus_heading() -> None:
    yaw_ned = np.array([0.0, 0.5, -1.0])
    q = quat_from_euler_zyx(np.zeros(3), np.full(3, 0.1), yaw_ned)
    rpy = euler_zyx_from_quat(conversion_for("ned_to_enu").quaternions(q))
    wrapped = np.angle(np.exp(1j * (np.pi / 2 - yaw_ned)))
    np.testing.assert_allclose(rpy[:, 2], wrapped, atol=1e-12)
    np.testing.assert_allclose(rpy[:, 1], -0.1, atol=1e-12)


def test_ned_positions() -> None:
    p = np.array([[1.0, 2.0, -3.0]])  # 3 m above ground in NED
    np.testing.assert_allclose(conversion_for("ned_flip").positions(p), [[1.0, -2.0, 3.0]])
    np.testing.assert_allclose(conversion_for("ned_to_enu").positions(p), [[2.0, 1.0, 3.0]])


def test_y_up_maps_up_to_z_and_yaw_about_vertical() -> None:
    c = conversion_for("y_up")
    np.testing.assert_allclose(c.positions([[0.0, 1.5, 0.0]]), [[0.0, 0.0, 1.5]], atol=1e-15)
    # a Motive body rotated about Motive's vertical (y) axis yaws about our z axis
    angle = 0.7
    q_motive = np.array([[np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0]])
    rpy = euler_zyx_from_quat(c.quaternions(q_motive))[0]
    np.testing.assert_allclose(rpy, [0.0, 0.0, angle], atol=1e-12)


def test_nan_and_zero_quaternions_stay_nan() -> None:
    q = np.array([[np.nan, 0, 0, 0], [0, 0, 0, 0], [2.0, 0, 0, 0]])
    out = conversion_for("ned_flip").quaternions(q)
    assert np.isnan(out[:2]).all()
    np.testing.assert_allclose(np.abs(out[2]), [1, 0, 0, 0])
    assert np.isnan(normalize_quat(q)[:2]).all()
    assert np.isnan(euler_zyx_from_quat(q)[:2]).all()


def test_rotvec_and_euler_xyz() -> None:
    q = quat_from_rotvec([[0.0, 0.0, np.pi / 2]])[0]
    np.testing.assert_allclose(q, [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12)
    # Euler XYZ (R = Rx Ry Rz) with only a z angle equals a pure yaw
    q2 = quat_from_euler_xyz([[0.0, 0.0, 0.3]])[0]
    np.testing.assert_allclose(euler_zyx_from_quat(q2[None])[0], [0, 0, 0.3], atol=1e-12)
    # and with two angles it differs from ZYX: check against explicit matrices
    a, b = 0.2, -0.4
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    got = matrix_from_quat(quat_from_euler_xyz([[a, b, 0.0]]))[0]
    np.testing.assert_allclose(got, rx @ ry, atol=1e-12)
