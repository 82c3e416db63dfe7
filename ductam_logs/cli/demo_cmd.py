"""``ductam-report demo [--out DIR] [--jobs N]``: the whole tool on the embedded simulator.

Simulates every experiment of the paper once (seed 0): the five flight tasks in both modes,
the two force rigs in duct mode only (12 trials). Writes each run in every format (ULog,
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
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ductam_logs.experiments import Experiment
    from ductam_logs.reports.progress import Progress

#: File that marks DIR/trials as the demo's own (so a rerun may replace it).
MARKER = ".ductam-demo"

EXAMPLES = """\
examples:
  ductam-report demo                      # into ./ductam-demo
  ductam-report demo --out /tmp/demo --jobs 2
  ductam-report demo --format html        # skip the Rerun recordings
  ductam-report demo --scenarios figure8   # just the figure-8 pair (quick)

Then open DIR/reports/index.html in a browser (works offline), and a recording with the
viewer that rerun-sdk installed next to this Python ('.venv/bin/rerun DIR/reports/<trial>.rrd':
the viewer must be version 0.41 like the SDK; plain 'rerun' only with the venv activated).
The simulated trials are in DIR/trials (real-format files: try
'ductam-report inspect DIR/trials/figure8-duct-s0').

What it runs: the figure-8, cart, door, drawer and crate in duct and quad mode and the two force
rigs (thrust stand, scale) in duct mode only, one seed each: 12 trials. The index's paper check
is over those 12 runs; 'ductam-report check' averages 3 seeds per experiment, so its numbers
differ a little.

exit codes: 0 every paper claim passed, known model gaps aside (claims.toml model_gap: fits
the simulator cannot reach, listed as such); 1 some other claim failed (see the index's Paper
check); 2 bad options.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "demo", help="simulate every paper experiment and report it all (the main demo)",
        description="Simulate every experiment of the paper (the flight tasks in duct and "
                    "quad mode, the force rigs in duct mode; 12 trials, one seed), write all "
                    "log formats, read them back, compute metrics, check the paper's claims "
                    "and write the reports, recordings and an index page.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("ductam-demo"), metavar="DIR",
                   help="output directory (default ./ductam-demo): trials/ and reports/")
    p.add_argument("--jobs", "-j", type=int, default=os.cpu_count() or 1, metavar="N",
                   help="worker processes (default: all cores)")
    p.add_argument("--format", dest="formats", default="html,rerun", metavar="LIST",
                   help="report outputs: html, rerun (default: html,rerun)")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    p.add_argument("--scenarios", default="", metavar="LIST",
                   help="only these experiments, comma separated (e.g. figure8,cart); "
                        "default: all")
    p.set_defaults(func=run)


def viewer_command(rrd: Path, python: str | None = None, cwd: Path | None = None) -> str:
    """The shell command that opens ``rrd`` in the Rerun viewer of this installation.

    rerun-sdk installs its viewer as ``rerun`` beside the Python that runs this (``.venv/bin``),
    which is on PATH only in an activated venv; the command names it by path. Paths below
    ``cwd`` are shown relative to it (``.venv/bin/rerun demo-out/reports/x.rrd``). Without a
    viewer there, the command is plain ``rerun`` with a note. ``python`` defaults to
    ``sys.executable``, ``cwd`` to the working directory.
    """
    import shlex
    import sys

    here = Path.cwd() if cwd is None else cwd
    python = python or sys.executable
    exe = Path(python).parent / "rerun"                  # not resolved: the venv's own bin

    def shown(path: Path) -> str:
        full = path if path.is_absolute() else here / path
        try:
            return shlex.quote(str(full.relative_to(here)))
        except ValueError:
            return shlex.quote(str(full))

    if not exe.is_file():
        return (f"rerun {shown(rrd)}  (no Rerun viewer beside {python}: install the extra "
                "'rerun', rerun-sdk 0.41, whose viewer matches the recording)")
    return f"{shown(exe)} {shown(rrd)}"


def simulate_and_write(scenario: str, mode: str, seed: int, out_dir: str, name: str,
                       overrides: tuple[tuple[str, Any], ...] = ()) -> str:
    """Simulate one run and write its trial directory ``out_dir/name``; returns it (picklable)."""
    from ductam_logs.sim import simulate
    from ductam_logs.sim.writers import write_trial

    result = simulate(scenario, mode, seed, **dict(overrides))
    return str(write_trial(result, Path(out_dir) / name))


def _simulate_all(trials_dir: Path, jobs: int, seed: int, experiments: Sequence[Experiment],
                  bar: Progress) -> list[str]:
    from ductam_logs.campaign import run_parallel

    bar.total = len(experiments)
    calls = [(simulate_and_write, (e.simulated, e.mode, seed, str(trials_dir),
                                   f"{e.name}-s{seed}", tuple(e.overrides)))
             for e in experiments]
    out = []
    for i, result in run_parallel(calls, jobs, None):
        label = experiments[i].name
        if isinstance(result, BaseException):
            bar.step(label, f"simulation failed: {result}")
        else:
            out.append(result)
            bar.step(label, "simulated")
    return out


def run(args: argparse.Namespace) -> int:
    from ductam_logs.campaign import CampaignOptions, discover, run_campaign
    from ductam_logs.cli.report_cmd import parse_formats
    from ductam_logs.errors import UsageError
    from ductam_logs.experiments import PAPER_EXPERIMENTS
    from ductam_logs.reports.progress import Progress

    formats = parse_formats(args.formats)
    if args.jobs < 1:
        raise UsageError("--jobs", f"must be at least 1, got {args.jobs}")
    quiet, verbose = bool(getattr(args, "quiet", False)), bool(getattr(args, "verbose", False))
    experiments = list(PAPER_EXPERIMENTS)
    if args.scenarios:
        wanted = {x.strip() for x in args.scenarios.split(",") if x.strip()}
        known = sorted({e.scenario for e in experiments})
        if not wanted <= set(known):
            raise UsageError("--scenarios", f"unknown {sorted(wanted - set(known))}; valid: "
                             f"{', '.join(known)}")
        experiments = [e for e in experiments if e.scenario in wanted]
    started = time.perf_counter()
    out: Path = args.out
    trials_dir, reports_dir = out / "trials", out / "reports"
    if trials_dir.exists():
        if not (trials_dir / MARKER).is_file():
            raise UsageError(trials_dir, "exists and was not written by the demo; choose another "
                             "--out (the demo replaces DIR/trials)")
        shutil.rmtree(trials_dir)        # a fresh simulation each time (seeded: same files)
    trials_dir.mkdir(parents=True)
    (trials_dir / MARKER).write_text("written by ductam-report demo; replaced on each run\n",
                                     encoding="utf-8")
    sim_bar = Progress(0, "simulate", quiet=quiet, verbose=verbose)
    sim_bar.message(f"simulating the paper's experiments into {trials_dir} ...")
    dirs = _simulate_all(trials_dir, args.jobs, args.seed, experiments, sim_bar)
    sim_bar.close()
    total = len(discover(trials_dir))
    bar = Progress(total, "report", quiet=quiet, verbose=verbose)
    bar.message(f"reporting {total} trials into {reports_dir} ...")
    options = CampaignOptions(reports_dir, formats, jobs=args.jobs)  # set-up: from trial.toml
    result = run_campaign(trials_dir, options, bar)
    seconds = time.perf_counter() - started
    print(f"demo: {len(dirs)} simulated trials, {len(result.outcomes) - result.errors} reported, "
          f"{result.errors} failed, in {seconds:.1f} s")
    gaps = (f", {result.check_known_gaps} of them known model gaps (docs/sim_calibration.md)"
            if result.check_known_gaps else "")
    print(f"paper check: {result.check_passed} claims passed, {result.check_failed} failed"
          f"{gaps} (details: {reports_dir / 'check.json'})")
    print(f"open: {result.index.resolve()}")
    if "rerun" in formats:
        example = next((o for o in result.outcomes if o.ok and o.task == "figure8"), None)
        if example is not None:
            print(f"recording: {viewer_command(reports_dir / (example.key + '.rrd'))}")
    return 1 if (result.check_blocking or result.errors) else 0
