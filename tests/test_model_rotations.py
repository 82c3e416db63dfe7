"""model/rotations.py gives scipy's Rotation / Slerp numbers bit for bit."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from ductam_logs.model import rotations as rot


def _quats(rng: np.random.Generator, n: int) -> np.ndarray:
    """Unnormalised (w, x, y, z): random, near identity (angles < 1e-3), w < 0, w == 0."""
    q = rng.standard_normal((n, 4)) * rng.uniform(0.1, 3.0, (n, 1))
    q[: n // 8, 1:] *= 1e-5                                   # tiny rotations
    q[n // 8: n // 4, 0] = 0.0                                # half turns
    if n >= 16:
        q[n // 4: n // 4 + 3, :] = [[0.0, 0.0, -1.0, 2.0], [0.0, -0.0, 0.0, -1.0],
                                    [0.0, 0.0, 0.0, 3.0]]
    return q


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.asarray(a, np.float64).tobytes() == np.asarray(
        b, np.float64).tobytes()


def test_from_quat_and_matrix_are_scipys() -> None:
    q = _quats(np.random.default_rng(1), 4000)
    r = Rotation.from_quat(q, scalar_first=True)
    ours = rot.from_quat_wxyz(q)
    assert _same(ours, r.as_quat())
    assert _same(rot.to_wxyz(ours), r.as_quat(scalar_first=True))
    assert _same(rot.as_matrix(ours), r.as_matrix())


def test_zero_and_nan_quaternions_raise_like_scipy() -> None:
    for bad in ([[0.0, 0.0, 0.0, 0.0]], [[np.nan, 0.0, 0.0, 1.0]]):
        with pytest.raises(ValueError, match="zero norm"):
            Rotation.from_quat(bad, scalar_first=True)
        with pytest.raises(ValueError, match="zero norm"):
            rot.from_quat_wxyz(bad)


def test_rotvec_both_ways_is_scipys() -> None:
    rng = np.random.default_rng(2)
    rv = rng.standard_normal((5000, 3)) * rng.uniform(0.0, 3.0, (5000, 1))
    rv[:600] *= 1e-4                                          # the small-angle series
    rv[600:620] = 0.0
    rv[620] = [np.pi, 0.0, 0.0]
    r = Rotation.from_rotvec(rv)
    ours = rot.from_rotvec(rv)
    assert _same(ours, r.as_quat())
    assert _same(rot.to_wxyz(ours), r.as_quat(scalar_first=True))
    q = _quats(rng, 5000)
    assert _same(rot.as_rotvec(rot.from_quat_wxyz(q)),
                 Rotation.from_quat(q, scalar_first=True).as_rotvec())


def test_non_finite_rotation_vectors_give_nan_like_scipy() -> None:
    rv = np.array([[np.inf, 0.0, 0.0], [np.nan, 1.0, 0.0]])
    with np.errstate(invalid="ignore"):
        ref = Rotation.from_rotvec(rv).as_quat()
    assert np.array_equal(rot.from_rotvec(rv), ref, equal_nan=True)


def test_composition_and_inverse_are_scipys() -> None:
    rng = np.random.default_rng(3)
    a, b = _quats(rng, 3000), _quats(rng, 3000)
    ra, rb = Rotation.from_quat(a, scalar_first=True), Rotation.from_quat(b, scalar_first=True)
    qa, qb = rot.from_quat_wxyz(a), rot.from_quat_wxyz(b)
    assert _same(rot.compose(qa, qb), (ra * rb).as_quat())
    assert _same(rot.compose(rot.inv(qa), qb), (ra.inv() * rb).as_quat())
    # one rotation against many (the contact's "relative to the first orientation")
    assert _same(rot.as_rotvec(rot.compose(rot.inv(qa[:1]), qa)),
                 (ra[0].inv() * ra).as_rotvec())


@pytest.mark.parametrize("n", [2, 3, 50, 20_000])
def test_slerp_is_scipys(n: int) -> None:
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.001, 0.02, n))
    q = _quats(rng, n)
    # a smooth attitude too (consecutive rotations close: the small-angle series)
    if n > 10:
        q[n // 2:] = Rotation.from_rotvec(
            np.outer(np.linspace(0, 3, n - n // 2), [0.3, -0.2, 0.9])).as_quat(scalar_first=True)
    tq = np.concatenate([[t[0], t[-1]], t[1:-1], rng.uniform(t[0], t[-1], 3 * n)])
    ref = Slerp(t, Rotation.from_quat(q, scalar_first=True))(tq).as_quat(scalar_first=True)
    ours = rot.to_wxyz(rot.slerp(t, rot.from_quat_wxyz(q), tq))
    assert _same(ours, ref)


def test_slerp_rejects_what_scipy_rejects() -> None:
    q = rot.from_quat_wxyz(np.tile([1.0, 0.0, 0.0, 0.0], (3, 1)))
    with pytest.raises(ValueError, match="increasing"):
        rot.slerp(np.array([0.0, 1.0, 1.0]), q, np.array([0.5]))
    with pytest.raises(ValueError, match="within the range"):
        rot.slerp(np.array([0.0, 1.0, 2.0]), q, np.array([2.5]))
    with pytest.raises(ValueError, match="at least 2"):
        rot.slerp(np.array([0.0]), q[:1], np.array([0.0]))


def test_the_report_path_conversions_import_no_scipy() -> None:
    """In a fresh interpreter the frame helpers the report uses import no scipy at all."""
    code = (
        "import sys, numpy as np\n"
        "from ductam_logs.model import frames\n"
        "from ductam_logs.metrics.resample import slerp_quat\n"
        "q = np.tile([0.9, 0.1, 0.2, 0.3], (50, 1))\n"
        "frames.matrix_from_quat(q); frames.quat_from_rotvec(np.ones((5, 3)))\n"
        "slerp_quat(np.linspace(0, 1, 7), np.linspace(0, 1, 50), q)\n"
        "assert not [m for m in sys.modules if m.startswith('scipy')], 'scipy imported'\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_as_rotvec_of_wxyz_is_scipys_near_the_taylor_switch_and_at_pi() -> None:
    """The Vicon writer's rotation vectors (sim/writers/vicon_csv.py) are scipy's, bit for bit."""
    rng = np.random.default_rng(11)
    blocks = []
    for scale in (1.0, 1e-2, 1e-3, 6e-4, 1e-5, 0.0):  # around the 1e-3 rad Taylor switch too
        q = rng.normal(size=(2000, 4)) * [1.0, scale, scale, scale]
        q[:, 0] += 1.0 if scale == 0.0 else 0.0
        blocks.append(q)
    q = np.concatenate(blocks)
    q[:5] = [[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0],
             [-0.5, 0.5, -0.5, 0.5], [3.0, 0.0, 0.0, 0.0]]  # w < 0, angle pi, unnormalized
    want = Rotation.from_quat(q, scalar_first=True).as_rotvec()
    assert np.array_equal(rot.as_rotvec(rot.from_quat_wxyz(q)), want)
