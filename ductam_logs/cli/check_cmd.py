"""``ductam-report check [TRIAL_OR_DIR...] [--runs N] [--json] [--jobs N]``: the paper's claims."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

EXAMPLES = """\
examples:
  ductam-report check                    # every experiment, seeds 0-2: check all claims
  ductam-report check --runs 5 --jobs 2  # seeds 0-4: mean and 95 % interval of each claim
  ductam-report check trials/            # check real trials (every trial.toml below trials/)
  ductam-report check cart-duct/ cart-quad/ --json

Claims are data (ductam_logs/metrics/claims.toml): exact ones are recomputed from the paper's
own measurements; reproduced ones are measured on trials against a stated tolerance; comparison
ones compare the modes (duct below quad). With paths, a trial's task and mode come from its
manifest; claims without a matching trial are 'not evaluated' (not a failure).

exit codes: 0 every evaluated claim passed; 1 a claim failed; 2 bad input.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "check", help="check the paper's claims on simulated or real trials",
        description="Evaluate every claim of the paper: with no paths, simulate every "
                    "experiment of Sec. IV in both modes (seeded) and check; with paths, check "
                    "those trials.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="*", metavar="TRIAL_OR_DIR",
                   help="trial directories / trial.toml / log files, or directories holding them")
    p.add_argument("--runs", type=int, default=3, metavar="N",
                   help="simulated seeds per experiment (default 3: a single figure-8 run's "
                        "xy RMSE varies by about 1 cm between seeds, so claims are checked on "
                        "the mean); mean and 95 %% interval")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--jobs", type=int, default=0, metavar="N",
                   help="worker processes (default: number of CPUs)")
    p.add_argument("--out", type=Path, default=None,
                   help="keep the simulated trials in this directory (default: temporary)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _trial_paths(paths: list[str]) -> list[Path]:
    from ductam_logs.errors import UsageError
    from ductam_logs.model.manifest import MANIFEST_NAME

    found: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if not p.exists():
            raise UsageError(raw, "no such file or directory")
        if p.is_dir() and not (p / MANIFEST_NAME).is_file() and not (p / "metadata.yaml").is_file():
            inner = sorted(m.parent for m in p.rglob(MANIFEST_NAME))
            if not inner:
                raise UsageError(raw, f"directory holds no {MANIFEST_NAME}")
            found.extend(inner)
        else:
            found.append(p)
    return found


def _fmt(v: float | None, unit: str) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v:.4g} {unit}" if unit not in ("ratio", "%") else f"{v:.3g} {unit}"


def _table(report: Any) -> str:
    rows = [("claim", "paper", "measured", "tolerance", "verdict")]
    for r in report.results:
        c = r.claim
        measured = _fmt(r.measured, c.unit)
        if r.interval is not None:
            measured += f" [{r.interval[0]:.4g}, {r.interval[1]:.4g}]"
        tol = "exact digits" if c.kind.value == "exact" else c.tolerance.describe(c.value)
        rows.append((c.id, _fmt(c.value, c.unit), measured, tol, r.verdict))
    widths = [max(len(row[i]) for row in rows) for i in range(5)]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    details = [f"  {r.claim.id}: {r.detail}" for r in report.results if r.passed is False]
    out = "\n".join(lines)
    out += (f"\n\n{report.passed} passed, {report.failed} failed, "
            f"{report.not_evaluated} not evaluated")
    if details:
        out += "\nfailures:\n" + "\n".join(details)
    return out


def run(args: argparse.Namespace) -> int:
    import os

    import ductam_logs
    from ductam_logs.errors import UsageError
    from ductam_logs.metrics.check import evaluate_claims, observations_from_metrics
    from ductam_logs.metrics.summary import compute_metrics

    if args.runs < 1:
        raise UsageError("--runs", f"must be >= 1, got {args.runs}")
    jobs = args.jobs if args.jobs > 0 else (os.cpu_count() or 1)
    obs: list[Any] = []
    errors: list[str] = []
    if args.paths:
        for path in _trial_paths(args.paths):
            trial = ductam_logs.load(path)
            m = compute_metrics(trial)
            mode = trial.meta.mode.value if trial.meta.mode.value != "unknown" else m.mode.value
            obs.extend(observations_from_metrics(m.to_json_dict(), trial.meta.task.value, mode,
                                                 trial=trial.meta.name))
    else:
        from ductam_logs.experiments import observations, run_experiments

        seeds = range(args.seed, args.seed + args.runs)
        results = run_experiments(seeds=seeds, directory=args.out, jobs=jobs,
                                  keep=args.out is not None)
        errors = [f"{r.experiment.name} seed {r.seed}: {r.error}" for r in results if not r.ok]
        obs.extend(observations(results))
    report = evaluate_claims(obs)
    if args.json:
        doc = report.to_json_dict()
        doc["errors"] = errors
        print(json.dumps(doc, indent=1, allow_nan=False))
    else:
        print(_table(report))
        for e in errors:
            print(f"warning: {e}", file=sys.stderr)
    return 1 if report.failed else 0
