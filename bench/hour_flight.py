"""A 1-hour flight: written by the simulator's writers, then ``report`` of it, with peak memory.

The flight is ``simulate figure8 --mode duct --duration 3600`` (two laps of the figure-8, then
hover to the hour) with every format: the PX4 ULog (``sensor_combined`` at
``--sensor-combined-hz``, default 200 Hz: PX4 logs it at every publication, i.e. at
``IMU_INTEG_RATE``, 200 Hz by default; ``vehicle_angular_velocity`` 200 Hz, attitude and
attitude setpoint 100 Hz, local position, trajectory setpoint and ESC status 50 Hz, actuator
outputs ~89 Hz, mode and status topics, logged messages), the onboard ROS 2 MCAP (IMU 200 Hz,
Vicon poses 100 Hz, ESC status, setpoints, state) and the Vicon CSV (100 Hz). It is generated
once into ``--work`` (a fresh ``ductam-report simulate`` process; wall, CPU and peak RSS
printed) with ``--physics-hz`` (default 200, 2.5x less simulation than the 500 Hz default;
the streams recorded at 250 Hz, IMU and angular velocity, are then at 200 Hz, every other at
its own rate; the physics rate must give whole steps per 10 ms Vicon frame, so 250 Hz does
not work). Then it is reported ``--runs`` times,
each a fresh ``ductam-report report DIR --format html,rerun`` process: wall, CPU (user +
system) and the peak resident set size of that process (``ru_maxrss`` of the child),
medians, load printed.

Usage::

    PYTHONPATH=$PWD /work/main/.venv/bin/python bench/hour_flight.py [--runs 3]
        [--work /tmp/ductam-bench-hour] [--duration 3600] [--physics-hz 200]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ductam_logs.cli.main"]

#: Measures one child: wall, user + system CPU and peak RSS (MB) of that child alone.
_CHILD = r"""
import resource, subprocess, sys, time, json
start = time.perf_counter()
done = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - start
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"rc": done.returncode, "wall": wall, "cpu": r.ru_utime + r.ru_stime,
                  "rss_mb": r.ru_maxrss / 1024, "err": done.stderr[-1500:]}))
"""


def _measure(cmd: list[str]) -> dict[str, float]:
    import json

    out = subprocess.run([sys.executable, "-c", _CHILD, *cmd], capture_output=True, text=True,
                         check=True, env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT)
    res: dict[str, float] = json.loads(out.stdout)
    if res["rc"] not in (0, 1):
        raise SystemExit(f"failed ({res['rc']}): {' '.join(cmd)}\n{res['err']}")
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--work", type=Path, default=Path("/tmp/ductam-bench-hour"))
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--physics-hz", type=float, default=200.0)
    ap.add_argument("--sensor-combined-hz", type=float, default=200.0,
                    help="logging.acceleration_hz: sensor_combined's rate (PX4 logs it at "
                         "every publication, IMU_INTEG_RATE, 200 Hz by default)")
    args = ap.parse_args()
    trial = args.work / f"figure8-duct-{args.duration:g}s"
    print(f"load average at start: {os.getloadavg()[0]:.1f}")
    if not (trial / "trial.toml").is_file():
        gen = _measure([*CLI, "simulate", "figure8", "--mode", "duct", "--duration",
                        f"{args.duration:g}", "--set", f"physics_hz={args.physics_hz:g}",
                        "--set", f"logging.acceleration_hz={args.sensor_combined_hz:g}",
                        "--out", str(trial)])
        print(f"simulate ({args.duration:g} s, physics {args.physics_hz:g} Hz, all formats): "
              f"wall {gen['wall']:.1f} s, CPU {gen['cpu']:.1f} s, peak RSS "
              f"{gen['rss_mb']:.0f} MB; load {os.getloadavg()[0]:.1f}")
    sizes = {p.name: p.stat().st_size / 1e6 for p in trial.iterdir() if p.is_file()}
    print("files: " + ", ".join(f"{k} {v:.1f} MB" for k, v in sorted(sizes.items())))
    rows = []
    for i in range(args.runs):
        t0 = time.perf_counter()
        rows.append(_measure([*CLI, "report", str(trial), "--out", str(args.work / f"out-{i}"),
                              "--format", "html,rerun"]))
        print(f"  run {i + 1}: wall {rows[-1]['wall']:.1f} s, CPU {rows[-1]['cpu']:.1f} s, "
              f"peak RSS {rows[-1]['rss_mb']:.0f} MB ({time.perf_counter() - t0:.0f} s); "
              f"load {os.getloadavg()[0]:.1f}")
    if not rows:
        return
    print(f"report of the {args.duration:g} s flight (html+rerun): median wall "
          f"{statistics.median(r['wall'] for r in rows):.1f} s, CPU "
          f"{statistics.median(r['cpu'] for r in rows):.1f} s, peak RSS "
          f"{max(r['rss_mb'] for r in rows):.0f} MB (max of {args.runs}); goal < 45 s; load "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
