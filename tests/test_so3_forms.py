"""The two forms of the row-wise rotation kernels (block forms for few rows, element-wise above
``so3.WIDE``) give the same bits, and both agree with scipy's Rotation (an independent
implementation). A wrong index table in either form fails here."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ductam_logs.sim import so3


def _vectors(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    phi = rng.normal(scale=0.8, size=(n, 3))
    phi[0] = 0.0                      # the Taylor branch
    phi[1] = [1e-6, -2e-6, 5e-7]      # small angle, mixed with large ones
    return phi


@pytest.mark.parametrize("fn", ["expm_so3", "vee", "matvec", "mat_t_vec"])
def test_block_and_wide_forms_are_bit_identical(fn: str) -> None:
    n = so3.WIDE + 8
    phi = _vectors(n)
    rot = so3.expm_so3(phi)
    v = np.random.default_rng(3).normal(size=(n, 3))
    args = {"expm_so3": (phi,), "vee": (rot,), "matvec": (rot, v), "mat_t_vec": (rot, v)}[fn]
    wide = getattr(so3, fn)(*args)                               # n > WIDE: element-wise
    rows = np.concatenate([getattr(so3, fn)(*(a[i:i + 1] for a in args)) for i in range(n)])
    assert np.array_equal(wide, rows), fn                        # n = 1: block forms


def test_both_forms_match_scipy() -> None:
    phi = _vectors(so3.WIDE + 8)
    want = Rotation.from_rotvec(phi).as_matrix()
    np.testing.assert_allclose(so3.expm_so3(phi), want, atol=1e-14)
    np.testing.assert_allclose(so3.expm_so3(phi[:4]), want[:4], atol=1e-14)
    v = np.ones((4, 3))
    np.testing.assert_allclose(so3.matvec(want[:4], v), want[:4] @ v[0], atol=1e-14)
    np.testing.assert_allclose(so3.mat_t_vec(want[:4], v),
                               np.einsum("nji,j->ni", want[:4], v[0]), atol=1e-14)


def test_the_loop_tables_are_read_only() -> None:
    with pytest.raises(ValueError):
        so3._EXPM_PLACE[0] = 1
