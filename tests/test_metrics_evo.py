"""Agreement with evo's APE (translation part) on shared trajectories, to 1e-9.

evo is a benchmark-only dependency (GPL-3.0, not in the project's dependencies): these tests
skip when it is not installed.
"""

from __future__ import annotations

import numpy as np
import pytest

from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.resample import interp_columns
from ductam_logs.metrics.tracking import tracking_error
from ductam_logs.model.schema import StreamKind, make_frame

evo_sync = pytest.importorskip(
    "evo.core.sync", reason="evo is not installed (benchmark-only dependency: pip install evo)")
evo_metrics = pytest.importorskip("evo.core.metrics", reason="evo is not installed")
evo_traj = pytest.importorskip("evo.core.trajectory", reason="evo is not installed")


def _frame(kind: StreamKind, t: np.ndarray, p: np.ndarray):
    return make_frame(kind, t, {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]})


def _evo_rmse(t_ref, p_ref, t_est, p_est, max_diff: float) -> float:
    q_ref = np.tile([1.0, 0.0, 0.0, 0.0], (t_ref.size, 1))
    q_est = np.tile([1.0, 0.0, 0.0, 0.0], (t_est.size, 1))
    ref = evo_traj.PoseTrajectory3D(positions_xyz=p_ref, orientations_quat_wxyz=q_ref,
                                    timestamps=t_ref)
    est = evo_traj.PoseTrajectory3D(positions_xyz=p_est, orientations_quat_wxyz=q_est,
                                    timestamps=t_est)
    ref, est = evo_sync.associate_trajectories(ref, est, max_diff=max_diff)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    return float(ape.get_statistic(evo_metrics.StatisticsType.rmse))


def _trajectory(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.005
    ref = np.c_[1.6 * np.sin(0.5 * t), 0.8 * np.sin(t), 1.0 + 0.1 * np.sin(0.3 * t)]
    est = ref + rng.normal(0, 0.05, ref.shape)
    return t, ref, est


def test_same_association_matches_evo_ape_3d_and_xy() -> None:
    # the measured poses sit on every other reference stamp: evo's nearest-stamp association
    # and our interpolation at the measured times pick the same reference poses
    t, ref, est = _trajectory(20000, 0)
    t_est, p_est = t[::2], est[::2]
    ours = tracking_error(_frame(StreamKind.POSITION, t_est, p_est),
                          _frame(StreamKind.REFERENCE, t, ref), laps=False)
    assert not isinstance(ours, NotApplicable)
    evo_3d = _evo_rmse(t, ref, t_est, p_est, max_diff=1e-4)
    assert ours.error_3d.rmse_m == pytest.approx(evo_3d, abs=1e-9)
    flat = lambda p: np.c_[p[:, 0], p[:, 1], np.zeros(len(p))]  # noqa: E731
    evo_xy = _evo_rmse(t, flat(ref), t_est, flat(p_est), max_diff=1e-4)
    assert ours.xy.rmse_m == pytest.approx(evo_xy, abs=1e-9)


def test_interpolated_reference_matches_evo_on_the_pairs_we_form() -> None:
    # measured stamps between the reference's: give evo our interpolated reference at the
    # measured stamps (the same association), the RMSE must agree
    t, ref, est = _trajectory(10000, 1)
    t_est = t[:-1] + 0.0017
    p_est = est[:-1]
    ours = tracking_error(_frame(StreamKind.POSITION, t_est, p_est),
                          _frame(StreamKind.REFERENCE, t, ref), laps=False)
    assert not isinstance(ours, NotApplicable)
    ref_at = interp_columns(_frame(StreamKind.REFERENCE, t, ref), t_est, ["x", "y", "z"])
    evo_3d = _evo_rmse(t_est, ref_at, t_est, p_est, max_diff=1e-6)
    assert ours.error_3d.rmse_m == pytest.approx(evo_3d, abs=1e-9)
