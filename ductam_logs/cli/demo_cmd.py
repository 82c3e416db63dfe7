"""``ductam-report demo [--out DIR] [--jobs N]``: the whole tool on the embedded simulator.

Simulates every experiment of the paper in both modes, writes each run in every format (ULog,
Vicon CSV, ROS 2 MCAP, rig CSV, manifest), ingests the files back, computes the metrics, runs the
paper check and renders the reports, the recordings and the index (a campaign over the
simulated trials). Prints where to open them.
"""

from __future__ import annotations

import argparse
import os
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

EXAMPLES = """\
examples:
  ductam-report demo                      # into ./ductam-demo
  ductam-report demo --out /tmp/demo --jobs 2
  ductam-report demo --format html        # skip the Rerun recordings

Then open DIR/reports/index.html in a browser (works offline), and a recording with
'rerun DIR/reports/<trial>.rrd'. The simulated trials are in DIR/trials (real-format files:
try 'ductam-report inspect DIR/trials/figure8-duct-s0').

exit codes: 0 every paper claim reproduced; 1 some claim failed (see the index's Paper check);
2 bad options.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "demo", help="simulate every paper experiment and report it all (the main demo)",
        description="Simulate every experiment of the paper in duct and quad mode, write all "
                    "log formats, read them back, compute metrics, check the paper's claims and "
                    "write the reports, recordings and an index page.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("ductam-demo"), metavar="DIR",
                   help="output directory (default ./ductam-demo): trials/ and reports/")
    p.add_argument("--jobs", "-j", type=int, default=os.cpu_count() or 1, metavar="N",
                   help="worker processes (default: all cores)")
    p.add_argument("--format", dest="formats", default="html,rerun", metavar="LIST",
                   help="report outputs: html, rerun (default: html,rerun)")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    p.set_defaults(func=run)


def simulate_and_write(scenario: str, mode: str, seed: int, out_dir: str,
                       variant: str | None = None) -> str:
    """Simulate one run and write its trial directory; returns the directory (picklable)."""
    from ductam_logs.sim import simulate
    from ductam_logs.sim.writers import write_trial

    overrides: dict[str, Any] = {"variant": variant} if variant else {}
    result = simulate(scenario, mode, seed, **overrides)
    name = f"{scenario}-{variant + '-' if variant else ''}{mode}-s{seed}"
    return str(write_trial(result, Path(out_dir) / name))


def _runs(seed: int) -> list[tuple[str, str, int, str | None]]:
    """(scenario, mode, seed, variant) of every experiment the simulator implements."""
    from ductam_logs.errors import SimError
    from ductam_logs.sim import MODES, SCENARIOS
    from ductam_logs.sim.scenarios import get_scenario

    runs = []
    for scenario in SCENARIOS:
        try:
            spec = get_scenario(scenario)
        except SimError:
            continue
        variants: Sequence[str | None] = tuple(getattr(spec, "variants", ()) or (None,))
        for variant in variants:
            for mode in MODES:
                runs.append((scenario, mode, seed, variant))
    return runs


def _simulate_all(trials_dir: Path, jobs: int, seed: int, bar: Any) -> list[str]:
    """Every experiment, via :mod:`ductam_logs.experiments` when present, else run here."""
    try:
        from ductam_logs import experiments  # type: ignore[attr-defined,unused-ignore]
    except ImportError:
        experiments = None
    writer = getattr(experiments, "write_all", None) if experiments is not None else None
    if writer is not None:
        dirs = writer(trials_dir, jobs=jobs, seed=seed)
        for d in dirs:
            bar.step(Path(d).name, "simulated")
        return [str(d) for d in dirs]
    from ductam_logs.reports.campaign import run_parallel

    runs = _runs(seed)
    bar.total = len(runs)
    out = []
    calls = [(simulate_and_write, (s, m, sd, str(trials_dir), v)) for s, m, sd, v in runs]
    for i, result in run_parallel(calls, jobs, None):
        scenario, mode, _, variant = runs[i]
        label = f"{scenario}{'/' + variant if variant else ''} {mode}"
        if isinstance(result, BaseException):
            bar.step(label, f"simulation failed: {result}")
        else:
            out.append(result)
            bar.step(label, "simulated")
    return out


def run(args: argparse.Namespace) -> int:
    from ductam_logs.cli.report_cmd import parse_formats
    from ductam_logs.errors import UsageError
    from ductam_logs.reports.campaign import CampaignOptions, discover, run_campaign
    from ductam_logs.reports.progress import Progress

    formats = parse_formats(args.formats)
    if args.jobs < 1:
        raise UsageError("--jobs", f"must be at least 1, got {args.jobs}")
    quiet, verbose = bool(getattr(args, "quiet", False)), bool(getattr(args, "verbose", False))
    started = time.perf_counter()
    out: Path = args.out
    trials_dir, reports_dir = out / "trials", out / "reports"
    if trials_dir.exists():
        shutil.rmtree(trials_dir)        # a fresh simulation each time (seeded: same files)
    trials_dir.mkdir(parents=True)
    sim_bar = Progress(0, "simulate", quiet=quiet, verbose=verbose)
    sim_bar.message(f"simulating the paper's experiments into {trials_dir} ...")
    dirs = _simulate_all(trials_dir, args.jobs, args.seed, sim_bar)
    sim_bar.close()
    total = len(discover(trials_dir))
    bar = Progress(total, "report", quiet=quiet, verbose=verbose)
    bar.message(f"reporting {total} trials into {reports_dir} ...")
    result = run_campaign(trials_dir, CampaignOptions(reports_dir, formats, jobs=args.jobs), bar)
    seconds = time.perf_counter() - started
    print(f"demo: {len(dirs)} simulated trials, {len(result.outcomes) - result.errors} reported, "
          f"{result.errors} failed, in {seconds:.1f} s")
    print(f"paper check: {result.check_passed} claims passed, {result.check_failed} failed "
          f"(details: {reports_dir / 'check.json'})")
    print(f"open: {result.index.resolve()}")
    if "rerun" in formats:
        example = next((o for o in result.outcomes if o.ok and o.task == "figure8"), None)
        if example is not None:
            print(f"recording: rerun {(reports_dir / (example.key + '.rrd')).resolve()}")
    return 1 if (result.check_failed or result.errors) else 0
