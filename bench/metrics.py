"""Metrics benchmark: xy tracking RMSE with the reference interpolated at the measured times,
ours against evo's APE (translation part), on the same 100k measured poses, side by side.

Two timings each, both ending with one number:

* "metric": on inputs already built (our two stream frames; evo's two ``PoseTrajectory3D``):
  ours ``tracking_error`` (the reference linearly interpolated at the measured stamps; xy error;
  RMSE); evo ``sync.associate_trajectories`` (nearest stamp within ``max_diff``) and
  ``APE(translation_part)`` on z-zeroed positions (so its 3-D APE is the xy one);
* "from arrays": the same, plus building those inputs from numpy arrays (``make_frame`` /
  ``PoseTrajectory3D``).

The measured stamps lie on every other reference stamp, so evo's association and our
interpolation form the same pairs and the two numbers must agree (printed, with their
difference). Runs are interleaved (ours, evo, ours, ...) after one warm-up each; the medians
and their ratio are printed. evo is a benchmark-only dependency: ``pip install evo``.

Usage::

    /work/venv/bin/python bench/metrics.py [--poses 100000] [--runs 7]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def _data(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    t_ref = np.arange(2 * n) * 0.005
    ref = np.c_[1.6 * np.sin(0.3 * t_ref), 0.8 * np.sin(0.6 * t_ref), np.ones_like(t_ref)]
    t_est = t_ref[::2]
    est = ref[::2] + rng.normal(0, 0.05, (n, 3))
    return t_ref, ref, t_est, est


def our_inputs(t_ref: np.ndarray, ref: np.ndarray, t_est: np.ndarray,
               est: np.ndarray) -> tuple[Any, Any]:
    from ductam_logs.model.schema import StreamKind, make_frame

    pos = make_frame(StreamKind.POSITION, t_est, {"x": est[:, 0], "y": est[:, 1],
                                                  "z": est[:, 2]})
    refr = make_frame(StreamKind.REFERENCE, t_ref, {"x": ref[:, 0], "y": ref[:, 1],
                                                    "z": ref[:, 2]})
    return pos, refr


def our_metric(pos: Any, refr: Any) -> float:
    from ductam_logs.metrics.tracking import tracking_error

    res = tracking_error(pos, refr, laps=False)
    return float(res.xy.rmse_m)


def evo_inputs(t_ref: np.ndarray, ref: np.ndarray, t_est: np.ndarray,
               est: np.ndarray) -> tuple[Any, Any]:
    from evo.core.trajectory import PoseTrajectory3D

    flat_ref = np.c_[ref[:, :2], np.zeros(len(ref))]
    flat_est = np.c_[est[:, :2], np.zeros(len(est))]
    tr = PoseTrajectory3D(positions_xyz=flat_ref,
                          orientations_quat_wxyz=np.tile([1.0, 0, 0, 0], (len(ref), 1)),
                          timestamps=t_ref)
    te = PoseTrajectory3D(positions_xyz=flat_est,
                          orientations_quat_wxyz=np.tile([1.0, 0, 0, 0], (len(est), 1)),
                          timestamps=t_est)
    return tr, te


def evo_metric(tr: Any, te: Any) -> float:
    from evo.core import metrics, sync

    tr, te = sync.associate_trajectories(tr, te, max_diff=1e-4)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((tr, te))
    return float(ape.get_statistic(metrics.StatisticsType.rmse))


def _time(fn: Callable[[], float]) -> tuple[float, float]:
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    data = _data(args.poses)
    cases: dict[str, Callable[[], float]] = {
        "ours, metric": lambda: our_metric(*ours_in),
        "evo,  metric": lambda: evo_metric(*evo_in),
        "ours, from arrays": lambda: our_metric(*our_inputs(*data)),
        "evo,  from arrays": lambda: evo_metric(*evo_inputs(*data)),
    }
    ours_in, evo_in = our_inputs(*data), evo_inputs(*data)
    times: dict[str, list[float]] = {k: [] for k in cases}
    values: dict[str, float] = {}
    for fn in cases.values():  # warm-up
        fn()
    for _ in range(args.runs):
        for name, fn in cases.items():
            dt, values[name] = _time(fn)
            times[name].append(dt)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"xy RMSE over {args.poses} measured poses ({2 * args.poses} reference poses), "
          f"median of {args.runs} interleaved runs")
    for name in cases:
        print(f"  {name:18s}: {med[name] * 1e3:9.2f} ms   rmse = {values[name]:.12f} m")
    diff = abs(values["ours, metric"] - values["evo,  metric"])
    print(f"  |ours - evo| rmse : {diff:.3e} m")
    print(f"  ratio evo / ours, metric on built inputs : "
          f"{med['evo,  metric'] / med['ours, metric']:6.1f}x  (goal >= 20x)")
    print(f"  ratio evo / ours, from numpy arrays      : "
          f"{med['evo,  from arrays'] / med['ours, from arrays']:6.1f}x")


if __name__ == "__main__":
    main()
