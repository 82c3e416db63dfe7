"""Benchmark: real-time factor of the DuctAM simulator against RotorPy 3.0, side by side.

1. One figure-8 run: ``ductam_logs.sim.simulate("figure8", ...)`` (full recording and the
   SimResult built) against RotorPy's ``Environment.run`` with ``SE3Control`` on a
   ``TwoDLissajous(A=1.6, B=0.8, a=1, b=2, height=1.0)`` figure-8 (the same 3.2 x 1.6 m size),
   the same duration, both at 100 Hz physics; ours also at its default 500 Hz.
   Medians of ``--repeats`` runs; the ratio of real-time factors.
2. A Monte-Carlo batch of ``--batch`` runs (default 1000) of the figure-8, summary only
   (``simulate_batch(results=False)``), in one process and over 2 worker processes; the
   aggregate real-time factor = runs x simulated seconds / wall seconds, and the same per
   CPU-second used (what one uncontended core gives; the machine may be shared).

Usage: ``/work/venv/bin/python bench/sim.py [--repeats 5] [--batch 1000]``
(RotorPy is a benchmark-only dependency: ``pip install rotorpy``.) Prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    """(wall s, CPU s of this process) of one call."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def _interleaved(fns: list[Callable[[], object]], repeats: int) -> list[tuple[float, float]]:
    """Median (wall, CPU) of each function, the functions run in turn in every repeat so
    they see the same machine load."""
    samples: list[list[tuple[float, float]]] = [[] for _ in fns]
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            samples[i].append(_timed(fn))
    return [(statistics.median(w for w, _ in s), statistics.median(c for _, c in s))
            for s in samples]


def rotorpy_run(duration_s: float, rate_hz: float) -> Callable[[], object]:
    import numpy as np
    from rotorpy.controllers.quadrotor_control import (  # type: ignore[import-untyped]
        SE3Control,
    )
    from rotorpy.environments import Environment  # type: ignore[import-untyped]
    from rotorpy.trajectories.lissajous_traj import TwoDLissajous  # type: ignore[import-untyped]
    from rotorpy.vehicles.crazyflie_params import quad_params  # type: ignore[import-untyped]
    from rotorpy.vehicles.multirotor import Multirotor  # type: ignore[import-untyped]
    from rotorpy.wind.default_winds import NoWind  # type: ignore[import-untyped]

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
    ap.add_argument("--rotorpy-500", action="store_true",
                    help="also time RotorPy at 500 Hz (our default rate; ~40 s per run)")
    args = ap.parse_args()

    from ductam_logs.sim import simulate, simulate_batch
    from ductam_logs.sim.scenarios import get_scenario

    duration = get_scenario("figure8").duration_s
    names = ["ductam sim figure8 (duct), full recording"] * 2
    rates = ["100", "500"]
    fns: list[Callable[[], object]] = [
        lambda: simulate("figure8", "duct", seed=0, physics_hz=100.0),
        lambda: simulate("figure8", "duct", seed=0, physics_hz=500.0),
    ]
    if not args.skip_rotorpy:
        names.insert(0, "RotorPy 3.0 SE3Control + TwoDLissajous")
        rates.insert(0, "100")
        fns.insert(0, rotorpy_run(duration, 100.0))
    timings = _interleaved(fns, args.repeats)
    rows = [(name, hz, wall, cpu) for name, hz, (wall, cpu) in zip(names, rates, timings,
                                                                    strict=True)]
    if args.rotorpy_500:
        wall, cpu = _interleaved([rotorpy_run(duration, 500.0)], 1)[0]
        rows.append(("RotorPy 3.0 SE3Control + TwoDLissajous (1 run)", "500", wall, cpu))

    batch_rows: list[tuple[str, float, float, float]] = []
    for workers in (1, 2):
        before = os.times()
        t0 = time.perf_counter()
        res = simulate_batch("figure8", "duct", range(args.batch), results=False,
                             workers=workers)
        t = time.perf_counter() - t0
        after = os.times()
        cpu = sum(getattr(after, f) - getattr(before, f)
                  for f in ("user", "system", "children_user", "children_system"))
        assert len(res.summary) == args.batch
        batch_rows.append((f"{args.batch} runs, summary only, {workers} process(es)", t,
                           args.batch * duration / t, args.batch * duration / cpu))

    print(f"figure-8, {duration:.1f} s simulated; medians of {args.repeats} interleaved runs\n")
    print("| simulator | physics Hz | wall s | real-time factor | RTF by CPU time |")
    print("|---|---|---|---|---|")
    for name, hz, wall, cpu in rows:
        print(f"| {name} | {hz} | {wall:.3f} | {duration / wall:.1f}x | {duration / cpu:.1f}x |")
    if not args.skip_rotorpy:
        ratio = rows[0][2] / rows[1][2]
        print(f"\nratio at 100 Hz (ductam RTF / RotorPy RTF): {ratio:.1f}x")
    print("\n| batch (500 Hz physics) | wall s | aggregate real-time factor | "
          "per CPU-second (one free core) |")
    print("|---|---|---|---|")
    for name, t, rtf, per_cpu in batch_rows:
        print(f"| {name} | {t:.2f} | {rtf:.0f}x | {per_cpu:.0f}x |")
    print(f"\n{os.cpu_count()} CPUs; load average (1, 5, 15 min) at the end: "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
