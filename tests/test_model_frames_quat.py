"""FrameConversion.quaternions (quaternion products) against the matrix route it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from ductam_logs.model.frames import (
    FrameConvention,
    conversion_for,
    matrix_from_quat,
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
