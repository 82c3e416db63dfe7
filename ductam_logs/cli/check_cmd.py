"""``ductam-report check [TRIAL_OR_DIR...] [--runs N] [--json] [--jobs N]``: the paper's claims."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ductam_logs.cli.allow_root import add_allow_root

EXAMPLES = """\
examples:
  ductam-report check                    # every experiment, seeds 0-2: check all claims
  ductam-report check --runs 5 --jobs 2  # seeds 0-4: mean and 95 % interval of each claim
  ductam-report check trials/            # check real trials (every trial.toml below trials/)
  ductam-report check cart-duct/ cart-quad/ --json

Claims are data (ductam_logs/metrics/claims.toml), each of one class:
  exact        the paper's own arithmetic, recomputed from its measurements
  setup        an input of the experiment echoed (the payload in trial.toml [setup])
  calibrated   a model parameter was fitted to this number (docs/sim_calibration.md): a pass
               says the fit is up to date, not that the paper is reproduced
  predicted    a number the model was not fitted to, judged out of sample
  qualitative  an ordering or an outcome (duct below quad, the quad fails)
Only predicted and qualitative passes count as reproduced in the headline. Bands are
value +- 2 x hypot(paper uncertainty, model spread), both stated per claim.
With paths, a trial's task, mode and set-up values come from its trial.toml; claims without a
matching trial are 'not evaluated' (not a failure).

A calibrated claim with a model_gap in claims.toml is one the simulator, flown fairly, cannot
reach (the sweep is in docs/sim_calibration.md): on simulated trials its failure is listed as
a known model gap and does not fail the check; its pass does (the record is stale).

exit codes: 0 every evaluated claim passed, known model gaps aside; 1 a claim failed (any
class: a failed calibrated claim means params.py no longer matches its fit) or a gap record is
stale; 2 bad input.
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
    add_allow_root(p)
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


_CLASS_TITLES = {
    "predicted": "predicted (out of sample: the model was not fitted to these)",
    "qualitative": "qualitative (orderings and outcomes)",
    "calibrated": "calibrated (a model parameter was fitted to these; not a reproduction)",
    "setup": "set-up values (inputs echoed)",
    "exact": "exact (the paper's own arithmetic)",
}


def _band(r: Any) -> str:
    c = r.claim
    if c.kind.value == "exact":
        return "exact digits"
    lo, hi = c.tolerance.band(c.value)
    if math.isinf(lo):
        return f"<= {hi:.4g}"
    if math.isinf(hi):
        return f">= {lo:.4g}"
    return f"[{lo:.4g}, {hi:.4g}]"


def _table(report: Any) -> str:
    from ductam_logs.metrics.claims import ClaimClass

    header = ("claim", "paper", "measured", "band", "verdict")
    groups: list[tuple[str, list[tuple[str, ...]]]] = []
    for cls in (ClaimClass.PREDICTED, ClaimClass.QUALITATIVE, ClaimClass.CALIBRATED,
                ClaimClass.SETUP, ClaimClass.EXACT):
        rows: list[tuple[str, ...]] = []
        for r in report.results:
            c = r.claim
            if c.claim_class is not cls:
                continue
            measured = _fmt(r.measured, c.unit)
            if r.interval is not None:
                measured += f" [{r.interval[0]:.4g}, {r.interval[1]:.4g}]"
            rows.append((c.id, _fmt(c.value, c.unit), measured, _band(r), r.verdict))
        if rows:
            groups.append((cls.value, rows))
    every = [header] + [row for _, rows in groups for row in rows]
    widths = [max(len(row[i]) for row in every) for i in range(5)]

    def line(row: tuple[str, ...]) -> str:
        return "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()

    counts = report.by_class()
    lines = [line(header), "  ".join("-" * w for w in widths)]
    for cls_name, rows in groups:
        n = counts[ClaimClass(cls_name)]
        n_gaps = sum(1 for r in report.results
                     if r.known_gap and r.claim.claim_class.value == cls_name)
        lines.append(f"# {_CLASS_TITLES[cls_name]}: {n.passed} passed, {n.failed} failed"
                     + (f" ({n_gaps} known model gaps)" if n_gaps else "")
                     + (f", {n.not_evaluated} not evaluated" if n.not_evaluated else ""))
        lines.extend(line(row) for row in rows)
    details = [f"  {r.claim.id}: {r.detail}"
               + (f" (known model gap: {r.claim.model_gap})" if r.known_gap else "")
               for r in report.results if r.passed is False]
    out = "\n".join(lines)
    cal = counts[ClaimClass.CALIBRATED]
    out += (f"\n\nreproduced: {report.reproduced} of {report.out_of_sample} predicted and "
            f"qualitative claims; calibration up to date on {cal.passed} of "
            f"{cal.passed + cal.failed} fitted claims; "
            f"{report.passed} passed, {report.failed} failed, "
            f"{report.not_evaluated} not evaluated in all")
    if report.known_gaps:
        gap_ids = [r.claim.id for r in report.results if r.known_gap]
        out += (f"\nknown model gaps: {report.known_gaps} of the failures are calibrated claims "
                f"the simulator, flown fairly, cannot reach ({', '.join(gap_ids)}; claims.toml "
                "model_gap, docs/sim_calibration.md): reported, not blocking")
    if report.stale_gaps:
        stale = [r.claim.id for r in report.results if r.stale_gap]
        out += (f"\nstale gap records: {', '.join(stale)} passed although claims.toml says "
                "the simulator cannot reach them: update their model_gap (this fails the check)")
    fitted = [f"  {r.claim.id}: {r.claim.parameter}" for r in report.results
              if r.claim.parameter]
    if fitted:
        out += "\nfitted parameters of the calibrated claims (docs/sim_calibration.md):\n" \
            + "\n".join(fitted)
    if details:
        out += "\nfailures:\n" + "\n".join(details)
    return out


def _setup_values(trial: Any) -> dict[str, float]:
    """The numeric ``[setup]`` values of the trial's trial.toml (TrialMeta.extra)."""
    out: dict[str, float] = {}
    for key, value in trial.meta.extra.items():
        try:
            out[str(key)] = float(value)
        except (TypeError, ValueError):
            continue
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
            trial = ductam_logs.load(path, allow_roots=args.allow_root)
            m = compute_metrics(trial)
            mode = trial.meta.mode.value if trial.meta.mode.value != "unknown" else m.mode.value
            obs.extend(observations_from_metrics(m.to_json_dict(), trial.meta.task.value, mode,
                                                 setup=_setup_values(trial),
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
    return 1 if report.blocking else 0
