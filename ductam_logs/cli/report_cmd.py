"""``ductam-report report TRIAL... --out DIR [--format LIST] [--compare [--align-at EVENT]]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ductam_logs.cli.allow_root import add_allow_root
from ductam_logs.cli.vehicle_opt import add_vehicle, with_vehicle
from ductam_logs.errors import UsageError, terminal_text

EXAMPLES = """\
examples:
  ductam-report report trials/cart-duct-s0 --out reports/
  ductam-report report flight.ulg --out reports/ --format html
  ductam-report report trials/cart-duct-s0 trials/cart-quad-s0 --out reports/ --compare
  ductam-report report trials/figure8-duct-s0 --out reports/ --format rerun
      (then: rerun reports/figure8-duct-s0.rrd)

Each TRIAL is a trial directory (with trial.toml), a trial.toml, or a bare log file.
HTML reports are single self-contained files (open them offline, mail or archive them);
.rrd recordings open in the Rerun viewer (needs the extra: pip install ductam-logs[rerun]).

exit codes: 0 reports written; 1 reports written but a paper claim checked on these trials
failed; 2 bad input (a trial cannot be read, unknown format, nothing to compare).
"""

#: Output formats of ``report`` and ``campaign``.
FORMATS = ("html", "rerun")


def parse_formats(text: str) -> tuple[str, ...]:
    """``"html,rerun"`` -> ``("html", "rerun")``; UsageError naming unknown ones."""
    items = tuple(dict.fromkeys(x.strip().lower() for x in text.split(",") if x.strip()))
    bad = [x for x in items if x not in FORMATS]
    if bad or not items:
        raise UsageError("--format", f"unknown format(s) {bad or [text]}; valid: "
                         f"{', '.join(FORMATS)} (comma separated)")
    return items


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "report", help="write HTML reports and Rerun recordings of trials",
        description="Load each trial, compute its metrics and the paper claims that apply, and "
                    "write one self-contained HTML report and/or one Rerun recording (.rrd) per "
                    "trial into --out; --compare adds one page overlaying all the trials.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("trials", nargs="+", metavar="TRIAL",
                   help="trial directory, trial.toml or bare log file")
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="output directory (created); nothing is written outside it")
    p.add_argument("--format", dest="formats", default="html,rerun", metavar="LIST",
                   help="comma-separated outputs: html, rerun (default: html,rerun)")
    p.add_argument("--compare", action="store_true",
                   help="also write a comparison page of all TRIALs (two or more)")
    add_allow_root(p)
    add_vehicle(p)
    p.add_argument("--align-at", dest="align_at", default="start",
                   choices=["start", "takeoff", "lap-start", "first-contact"], metavar="EVENT",
                   help="the comparison's overlays start their clock at this event of each "
                        "trial: start, takeoff, lap-start, first-contact (default: start)")
    p.add_argument("--jobs", "-j", type=int, default=1, metavar="N",
                   help="processes per trial: with 2, its second and later sources are parsed "
                        "and its .rrd written in a forked process beside this one (for a free "
                        "second core; default: 1, all in this process); the same reports")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import ductam_logs
    from ductam_logs.reports.names import unique_stems
    from ductam_logs.reports.pipeline import report_trial, write_comparison
    from ductam_logs.reports.progress import Progress

    formats = parse_formats(args.formats)
    if args.compare and len(args.trials) < 2:
        raise UsageError("--compare", f"needs two or more trials, got {len(args.trials)}")
    if args.jobs < 1:
        raise UsageError("--jobs", f"must be at least 1, got {args.jobs}")
    quiet, verbose = bool(getattr(args, "quiet", False)), bool(getattr(args, "verbose", False))
    # bad input: exit 2, no output
    trials = [with_vehicle(ductam_logs.load(Path(p), allow_roots=args.allow_root,
                                            jobs=args.jobs), args.vehicle, p)
              for p in args.trials]
    stems = unique_stems([t.meta.name for t in trials])
    steps = len(trials) + (1 if args.compare else 0)
    bar = Progress(steps, "report", quiet=quiet, verbose=verbose)
    done = []
    written: list[Path] = []
    for trial, stem in zip(trials, stems, strict=True):
        one = report_trial(trial, args.out, stem, formats, jobs=args.jobs)
        done.append(one)
        written.extend(one.outputs)
        passed, failed = one.report.verdicts
        bar.step(trial.meta.name, f"ok ({passed} claims passed, {failed} failed)"
                 if passed or failed else "ok", "; ".join(one.report.notes))
    if args.compare:
        written.append(write_comparison(done, args.out, link="html" in formats,
                                        align_at=args.align_at))
        bar.step("comparison", "ok")
    bar.close()
    for path in written:
        print(terminal_text(path))
    failed_claims = sum(d.report.verdicts[1] for d in done)
    if failed_claims:
        print(f"{failed_claims} paper claim(s) failed; see the reports", file=sys.stderr)
        return 1
    return 0
