"""Reports benchmark: end-to-end ``ductam-report report`` times and the campaign's speed-up.

Three figures (goals on 2 cores in brackets):

* ``report`` of the 4 MB pyulog sample (``../shared/data/ulog/pyulog_sample.ulg``), HTML and
  Rerun, as a user runs it: a fresh ``ductam-report`` process each time, so interpreter start,
  imports, parsing, alignment, metrics, figures and both outputs are all inside [< 3 s];
* ``report`` of a 10-minute simulated figure-8 flight (ULog + Vicon CSV + ROS 2 MCAP, written
  once by the simulator and cached in the work directory) [< 10 s];
* ``campaign`` over 20 simulated trials (figure-8, duct and quad, 10 seeds each, written once),
  ``--jobs 1`` against ``--jobs 2``, both with ``--force`` so every trial is redone; the ratio
  of the medians is the speed-up [>= 1.7x].

Runs alternate (jobs 1, jobs 2, jobs 1, ...); medians are printed with the machine's load
average, since other processes on a shared machine take cores from the parallel run.

Usage::

    /work/venv/bin/python bench/report.py [--runs 3] [--work /tmp/ductam-bench-report]
                                          [--skip-long] [--skip-short] [--skip-campaign]
                                          [--reference CHECKOUT]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _trials import figure8_trials  # bench/ is the script's directory

ROOT = Path(__file__).resolve().parents[1]
ULOG = ROOT.parent / "shared" / "data" / "ulog" / "pyulog_sample.ulg"
CLI = [sys.executable, "-m", "ductam_logs.cli.main"]


def _timed(cmd: list[str], tree: Path | None = None) -> float:
    """Wall time of ``cmd``; its CPU time (user + system) goes to ``CPU`` (less sensitive to
    a loaded machine). ``tree``: run the package from that checkout (the reference)."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env,
                          cwd=tree or ROOT)         # ``-m`` puts the working directory first
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    if done.returncode not in (0, 1):          # 1: a paper claim failed; the outputs are written
        raise SystemExit(f"failed ({done.returncode}): {' '.join(cmd)}\n{done.stderr[-2000:]}")
    return elapsed


CPU: list[float] = []


def _median(cmd: list[str], runs: int) -> tuple[float, list[float]]:
    times = [_timed(cmd) for _ in range(runs)]
    return statistics.median(times), times


def _side_by_side(cmd: list[str], runs: int, reference: Path, label: str, goal: str) -> None:
    """``cmd`` from this tree and from ``reference``, interleaved; medians of wall and CPU."""
    ours: list[tuple[float, float]] = []
    ref: list[tuple[float, float]] = []
    for _ in range(runs):
        ours.append((_timed(cmd, ROOT), CPU[-1]))
        ref.append((_timed(cmd, reference), CPU[-1]))
    for name, rows in (("this tree", ours), (f"reference {reference}", ref)):
        wall = statistics.median(r[0] for r in rows)
        cpu = statistics.median(r[1] for r in rows)
        print(f"{label}, {name}: median wall {wall:.2f} s, CPU {cpu:.2f} s (runs "
              f"{', '.join(f'{w:.2f}/{c:.2f}' for w, c in rows)}) goal {goal}; "
              f"load {os.getloadavg()[0]:.1f}")


def _long_flight(work: Path) -> Path:
    target = work / "figure8-duct-600s"
    if (target / "trial.toml").is_file():
        return target
    from ductam_logs.sim import simulate
    from ductam_logs.sim.writers import write_trial

    print("simulating a 10-minute figure-8 flight (once; cached) ...", flush=True)
    result = simulate("figure8", "duct", seed=0, duration_s=600.0)
    return write_trial(result, target)


def _campaign_trials(work: Path, count: int) -> Path:
    return figure8_trials(work / "campaign-trials", count)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--work", type=Path, default=Path("/tmp/ductam-bench-report"))
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--skip-long", action="store_true")
    parser.add_argument("--skip-campaign", action="store_true")
    parser.add_argument("--skip-report", action="store_true", help="only the campaign part")
    parser.add_argument("--skip-short", action="store_true",
                        help="leave out the pyulog sample's report")
    parser.add_argument("--reference", type=Path, default=None,
                        help="a checkout to time side by side (e.g. /work/main)")
    args = parser.parse_args()
    work: Path = args.work
    work.mkdir(parents=True, exist_ok=True)
    print(f"cores: {os.cpu_count()}, load average at start: {os.getloadavg()}")

    if not args.skip_report and not args.skip_short:
        out = work / "out-ulog"
        cmd = [*CLI, "report", str(ULOG), "--out", str(out), "--format", "html,rerun"]
        _timed(cmd)                                               # warm the page cache
        if args.reference is not None:
            _side_by_side(cmd, args.runs, args.reference, "report, pyulog sample", "< 3 s")
        med, times = _median(cmd, args.runs)
        size = ULOG.stat().st_size / 1e6
        print(f"report, pyulog sample ({size:.1f} MB ULog, html+rerun): median {med:.2f} s "
              f"(runs {', '.join(f'{t:.2f}' for t in times)}) goal < 3 s")

    if not args.skip_long and not args.skip_report:
        trial = _long_flight(work)
        cmd = [*CLI, "report", str(trial), "--out", str(work / "out-long"),
               "--format", "html,rerun"]
        if args.reference is not None:
            _side_by_side(cmd, args.runs, args.reference, "report, 10-minute flight", "< 10 s")
        med, times = _median(cmd, args.runs)
        mb = sum(p.stat().st_size for p in trial.rglob("*") if p.is_file()) / 1e6
        print(f"report, 10-minute simulated flight ({mb:.1f} MB of logs, html+rerun): "
              f"median {med:.2f} s (runs {', '.join(f'{t:.2f}' for t in times)}) goal < 10 s")

    if not args.skip_campaign:
        root = _campaign_trials(work, args.trials)
        base = [*CLI, "--quiet", "campaign", str(root), "--format", "html,rerun", "--force"]
        one, two = [], []
        for _ in range(args.runs):
            one.append(_timed([*base, "--out", str(work / "out-c1"), "--jobs", "1"]))
            two.append(_timed([*base, "--out", str(work / "out-c2"), "--jobs", "2"]))
        m1, m2 = statistics.median(one), statistics.median(two)
        print(f"campaign, {args.trials} trials: --jobs 1 median {m1:.2f} s "
              f"(runs {', '.join(f'{t:.2f}' for t in one)}); --jobs 2 median {m2:.2f} s "
              f"(runs {', '.join(f'{t:.2f}' for t in two)}); speed-up {m1 / m2:.2f}x "
              f"(best-of-runs ratio {min(one) / min(two):.2f}x) goal >= 1.7x")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
