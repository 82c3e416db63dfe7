"""``ductam-report report TRIAL... --out DIR [--format html,rerun] [--compare]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ductam_logs.errors import UsageError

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
    p.set_defaults(func=run)


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f"{n}-{k + 1}")
    return out


def run(args: argparse.Namespace) -> int:
    import ductam_logs
    from ductam_logs.reports.content import assemble
    from ductam_logs.reports.escape import safe_name
    from ductam_logs.reports.progress import Progress

    formats = parse_formats(args.formats)
    if args.compare and len(args.trials) < 2:
        raise UsageError("--compare", f"needs two or more trials, got {len(args.trials)}")
    quiet, verbose = bool(getattr(args, "quiet", False)), bool(getattr(args, "verbose", False))
    trials = [ductam_logs.load(Path(p)) for p in args.trials]   # bad input: exit 2, no output
    stems = _unique([safe_name(t.meta.name) for t in trials])
    steps = len(trials) + (1 if args.compare else 0)
    bar = Progress(steps, "report", quiet=quiet, verbose=verbose)
    reports = []
    written: list[Path] = []
    for trial, stem in zip(trials, stems, strict=True):
        report = assemble(trial)
        reports.append(report)
        outs = []
        if "html" in formats:
            from ductam_logs.reports.html import write_trial_html

            outs.append(write_trial_html(report, args.out, f"{stem}.html"))
        if "rerun" in formats:
            from ductam_logs.reports.rerun_rec import write_recording

            outs.append(write_recording(report, args.out, f"{stem}.rrd"))
        written.extend(outs)
        passed, failed = report.verdicts
        detail = "; ".join(report.notes)
        bar.step(trial.meta.name, f"ok ({passed} claims passed, {failed} failed)"
                 if passed or failed else "ok", detail)
    if args.compare:
        from ductam_logs.reports.atomic import write_text_atomic
        from ductam_logs.reports.comparison import comparison_file_name, render_comparison_html
        from ductam_logs.reports.escape import inside

        links = [f"{s}.html" for s in stems] if "html" in formats else []
        path = inside(args.out, comparison_file_name(reports))
        written.append(write_text_atomic(path, render_comparison_html(reports, links)))
        bar.step("comparison", "ok")
    bar.close()
    for path in written:
        print(path)
    failed_claims = sum(r.verdicts[1] for r in reports)
    if failed_claims:
        print(f"{failed_claims} paper claim(s) failed; see the reports", file=sys.stderr)
        return 1
    return 0
