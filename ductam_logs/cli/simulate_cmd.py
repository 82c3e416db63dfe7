"""``ductam-report simulate SCENARIO --mode duct|quad``: simulated trials in real log formats."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ductam_logs.errors import SimError, UsageError

EXAMPLES = """\
examples:
  ductam-report simulate figure8 --mode duct --out trials/figure8-duct-s0
  ductam-report simulate cart --mode quad --seed 3 --formats ulog,csv
  ductam-report simulate door --mode duct --runs 20 --out mc/door-duct   # Monte-Carlo batch
  ductam-report simulate figure8 --mode quad --set gust_force_std_n=0.3 --set physics_hz=1000
  ductam-report simulate force-rig --mode duct --params PARAMS.toml   # a calibrated vehicle

scenarios: figure8, force-rig (thrust stand), force-rig-scale (digital scale), cart, door,
drawer, crate (paper Sec. IV).
--out DIR is the trial directory itself (trial.toml and the logs directly inside). With
--runs N the seeds SEED .. SEED+N-1 are simulated together (one state array) and DIR gets one
trial directory per run (SCENARIO-MODE-sSEED) plus summary.csv (one row per run).

exit codes: 0 written; 2 unknown scenario, mode, format or parameter (the message lists the
valid choices), or the output cannot be written.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "simulate", help="simulate a paper experiment and write real-format logs",
        description="Simulate one of the paper's experiments (vehicle, controller, objects) "
                    "and write the trial as a PX4 ULog, a Vicon CSV, a ROS 2 MCAP, the rig's "
                    "force CSV and the ground truth, with a trial.toml manifest.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", metavar="SCENARIO",
                   help="figure8 | force-rig | force-rig-scale | cart | door | drawer | crate")
    p.add_argument("--mode", required=True, metavar="MODE", help="duct | quad")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0); the same "
                   "seed gives the same files' contents")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="trial directory (default ./SCENARIO-MODE-sSEED); with --runs the "
                   "directory that receives one trial directory per run")
    p.add_argument("--formats", default="ulog,csv,mcap", metavar="LIST",
                   help="comma-separated: ulog, csv, mcap (default all)")
    p.add_argument("--runs", type=int, default=1, metavar="N",
                   help="Monte-Carlo batch of N seeds starting at --seed (default 1)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time in s (default: the scenario's)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a simulator parameter (ductam_logs/sim/params.py), "
                   "e.g. gust_force_std_n=0.3 or controller.kp_xy=2; repeatable")
    p.add_argument("--params", type=Path, default=None, metavar="PARAMS.toml",
                   help="fly the vehicle of a PARAMS.toml written by 'calibrate' (its values "
                   "replace the defaults of ductam_logs/sim/params.py; --set wins over it); "
                   "trial.toml notes record the file")
    p.set_defaults(func=run)


def _overrides(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError("--set", f"expected NAME=VALUE, got {item!r}")
        text = value.strip()
        parsed: Any = tuple(v for v in text.split(",")) if "," in text else text
        out[name.strip()] = parsed
    return out


def run(args: argparse.Namespace) -> int:
    import pandas as pd

    from ductam_logs.sim import MODES, SCENARIOS, iter_batch, simulate
    from ductam_logs.sim.writers import FORMATS, write_trial

    if args.scenario not in SCENARIOS:
        raise SimError("scenario", f"unknown scenario {args.scenario!r}; "
                       f"valid: {', '.join(SCENARIOS)}")
    if args.mode not in MODES:
        raise SimError("--mode", f"unknown mode {args.mode!r}; valid: {', '.join(MODES)}")
    if args.runs < 1:
        raise SimError("--runs", f"must be >= 1, got {args.runs}")
    overrides: dict[str, Any] = {}
    note = ""
    if args.params is not None:
        from ductam_logs.sim.params_file import load_params_file

        pf = load_params_file(args.params)
        overrides.update(pf.overrides())
        note = pf.provenance()
    overrides.update(_overrides(args.set))
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    quiet = bool(getattr(args, "quiet", False))
    formats = [f.strip() for f in str(args.formats).split(",") if f.strip()]
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise SimError("--formats", f"unknown or empty format list {args.formats!r}; "
                       f"valid: {', '.join(FORMATS)}")

    def name(seed: int) -> str:
        return f"{args.scenario}-{args.mode}-s{seed}"

    if args.runs == 1:
        out = args.out if args.out is not None else Path(name(args.seed))
        result = simulate(args.scenario, args.mode, seed=args.seed, **overrides)
        write_trial(result, out, formats, note=note)
        if not quiet:
            print(f"{out}: {result.outcome.reason}")
        return 0

    root = args.out if args.out is not None else Path(f"{args.scenario}-{args.mode}")
    seeds = range(args.seed, args.seed + args.runs)
    rows = []
    for run_ in iter_batch(args.scenario, args.mode, seeds, **overrides):
        trial_dir = root / name(run_.result.seed)
        write_trial(run_.result, trial_dir, formats, note=note)
        rows.append({"trial": trial_dir.name, **run_.summary})
        if not quiet:
            print(f"{trial_dir}: {run_.result.outcome.reason}")
    summary = pd.DataFrame(rows)
    summary_path = root / "summary.csv"
    from ductam_logs.sim.writers._files import write_text_atomic

    write_text_atomic(summary_path, summary.to_csv(index=False))
    if not quiet:
        ok = int(summary["success"].sum())
        print(f"{summary_path}: {len(rows)} runs, {ok} succeeded", file=sys.stdout)
    return 0
