"""Benchmark: real-time factor of the DuctAM simulator against RotorPy 3.0, side by side.

1. One figure-8 run: ``ductam_logs.sim.simulate("figure8", ...)`` (full recording and the
   SimResult built) against RotorPy's ``Environment.run`` with ``SE3Control`` on a
   ``TwoDLissajous(A=1.6, B=0.8, a=1, b=2, height=1.0)`` figure-8 (the same 3.2 x 1.6 m size),
   the same duration, both at 100 Hz physics; ours also at its default 500 Hz.
   Medians of ``--repeats`` runs; the ratio of real-time factors.
2. A Monte-Carlo batch of ``--batch`` runs (default 1000) of the figure-8, summary only
   (``simulate_batch(results=False)``), in one process and over 2 worker processes; the
   aggregate real-time factor = runs x simulated seconds / wall seconds.

Usage: ``/work/venv/bin/python bench/sim.py [--repeats 5] [--batch 1000]``
(RotorPy is a benchmark-only dependency: ``pip install rotorpy``.) Prints a markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def rotorpy_run(duration_s: float, rate_hz: float) -> Callable[[], object]:
    import numpy as np
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.lissajous_traj import TwoDLissajous
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind

    def go() -> object:
        x0 = {"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]),
              "w": np.zeros(3), "wind": np.zeros(3),
              "rotor_speeds": np.array([1788.53, 1788.53, 1788.53, 1788.53])}
        env = Environment(vehicle=Multirotor(quad_params, initial_state=x0),
                          controller=SE3Control(quad_params),
                          trajectory=TwoDLissajous(A=1.6, B=0.8, a=1, b=2, height=1.0),
                          wind_profile=NoWind(), sim_rate=rate_hz)
        return env.run(t_final=duration_s, plot=False, animate_bool=False, verbose=False)

    return go


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--skip-rotorpy", action="store_true")
    args = ap.parse_args()

    from ductam_logs.sim import simulate, simulate_batch
    from ductam_logs.sim.scenarios import get_scenario

    duration = get_scenario("figure8").duration_s
    rows: list[tuple[str, str, float, float]] = []
    rotor_rtf = float("nan")
    if not args.skip_rotorpy:
        t = _median_time(rotorpy_run(duration, 100.0), args.repeats)
        rotor_rtf = duration / t
        rows.append(("RotorPy 3.0 SE3Control + TwoDLissajous", "100", t, rotor_rtf))
    for hz in (100.0, 500.0):
        t = _median_time(lambda hz=hz: simulate("figure8", "duct", seed=0, physics_hz=hz),
                         args.repeats)
        rows.append(("ductam sim figure8 (duct), full recording", f"{hz:.0f}", t, duration / t))
    ours_100 = rows[-2][3]

    batch_rows: list[tuple[str, float, float]] = []
    for workers in (1, 2):
        t0 = time.perf_counter()
        res = simulate_batch("figure8", "duct", range(args.batch), results=False,
                             workers=workers)
        t = time.perf_counter() - t0
        assert len(res.summary) == args.batch
        batch_rows.append((f"{args.batch} runs, summary only, {workers} process(es)", t,
                           args.batch * duration / t))

    print(f"figure-8, {duration:.1f} s simulated; medians of {args.repeats} runs\n")
    print("| simulator | physics Hz | wall s | real-time factor |")
    print("|---|---|---|---|")
    for name, hz, t, rtf in rows:
        print(f"| {name} | {hz} | {t:.3f} | {rtf:.1f}x |")
    if rotor_rtf == rotor_rtf:
        print(f"\nratio at 100 Hz (ductam / RotorPy): {ours_100 / rotor_rtf:.1f}x")
    print("\n| batch (500 Hz physics) | wall s | aggregate real-time factor |")
    print("|---|---|---|")
    for name, t, rtf in batch_rows:
        print(f"| {name} | {t:.2f} | {rtf:.0f}x |")


if __name__ == "__main__":
    main()
