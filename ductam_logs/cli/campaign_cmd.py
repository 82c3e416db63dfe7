"""``ductam-report campaign DIR --out DIR [--jobs N] [--scheduler ADDRESS]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ductam_logs.cli.allow_root import add_allow_root
from ductam_logs.errors import terminal_text

EXAMPLES = """\
examples:
  ductam-report campaign lab/2026-12-14/ --out reports/
  ductam-report campaign lab/ --out reports/ --jobs 2 --format html
  ductam-report campaign lab/ --out reports/ --scheduler tcp://127.0.0.1:8786
  ductam-report campaign lab/ --out reports/ --force       # redo every trial
  ductam-report campaign lab/ --out reports/ --group-by task,mode,payload \
      --compare cart/duct/payload=3.87 cart/duct/payload=0 --export tum,csv,mcap,parquet

Finds every trial under DIR (directories with trial.toml, bare logs, ROS 2 bag directories),
reports each one (on --jobs local processes, or on a Dask cluster with --scheduler; needs the
extra: pip install ductam-logs[dask]), and writes into --out (never into DIR): index.html
(sortable table of all trials, links to each report and recording), metrics.csv and
metrics.parquet. A trial that fails is
listed with its error; the others go on. A second run redoes only the trials whose input files
changed (content hash kept in --out/.ductam-campaign.json).

Statistics (docs/campaign.md): groups.csv (per group and numeric metric: n, mean, median, std,
95 % Student t interval, min, max; groups by task x mode and by --group-by), comparisons.csv
(duct vs quad per task and every --compare A B: difference, Hedges' g, Welch t test, paired t
when the manifests' [setup] pair tags pair the trials), parameters.csv, tables/results.md and
.tex (booktabs), figures/*.pdf and .svg. Failed trials are left out and counted. --export
writes every trial with `ductam-report export` into --out/export/.

For throughput on Dask, start the scheduler and workers with this environment (why:
docs/campaign.md, "Running on many cores or a Dask cluster"):
{dask_env}

exit codes: 0 every trial reported; 1 a paper claim failed on some trial; 2 bad input (DIR
missing or without any trial, bad options) or some trial could not be read (listed in the
index).
"""


#: The environment to start ``dask worker`` (and ``dask scheduler``) with for a campaign's
#: throughput (docs/campaign.md "Running on many cores or a Dask cluster"; this command's help
#: prints it; bench/campaign_scale.py starts its cluster with it). Measured on a simulated
#: figure-8 trial (bench/dask_split.py, bench/README.md 2026-12-18 "What a Dask cluster costs"):
#:
#: * the workers' statistical profiler off: it samples the running task's stack every 10 ms
#:   (20-40 % more CPU per trial);
#: * ``MALLOC_TRIM_THRESHOLD_`` not set in the workers: Dask's nanny sets it to 65536 before it
#:   spawns a worker (to hand freed memory back to the OS), which also turns off glibc's
#:   dynamic mmap threshold, so every array over 128 KiB is mapped and unmapped anew: 5-7x the
#:   page faults, +20-45 ms of CPU per trial (5-12 %); ``None`` in the nanny's
#:   ``pre-spawn-environ`` leaves it out and keeps Dask's other variables there;
#: * the event loops' health check every 1 s instead of every 20 ms: half of an idle
#:   cluster's CPU (about 30 of 60 ms per s for a scheduler, two nannies and two workers).
DASK_WORKER_ENV: tuple[tuple[str, str], ...] = (
    ("DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED", "False"),
    ("DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON", "{'MALLOC_TRIM_THRESHOLD_': None}"),
    ("DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL", "1s"),
)


def _dask_env_lines() -> str:
    """:data:`DASK_WORKER_ENV` as shell lines (``  export NAME="VALUE"``)."""
    return "\n".join(f'  export {name}="{value}"' for name, value in DASK_WORKER_ENV)


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "campaign", help="report every trial under a directory, in parallel, with an index",
        description="Report every trial under DIR in parallel and write an index page with a "
                    "sortable table of key metrics and verdicts, plus metrics.csv / .parquet, "
                    "all into --out.",
        epilog=EXAMPLES.format(dask_env=_dask_env_lines()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("root", type=Path, metavar="DIR", help="directory searched for trials")
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="output directory: index.html, reports, metrics.csv (the input DIR is "
                        "not written to)")
    p.add_argument("--jobs", "-j", type=int, default=1, metavar="N",
                   help="local worker processes (default 1); with --scheduler, the local "
                        "processes that draw the statistics' figures")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (e.g. tcp://host:8786): the trials run on its "
                        "workers instead of --jobs local processes (start them with the "
                        "environment below)")
    p.add_argument("--format", dest="formats", default="html,rerun", metavar="LIST",
                   help="comma-separated outputs: html, rerun (default: html,rerun)")
    p.add_argument("--force", action="store_true", help="redo every trial, changed or not")
    p.add_argument("--no-compare", dest="compare", action="store_false",
                   help="do not write duct-vs-quad comparison pages")
    add_allow_root(p)
    p.add_argument("--group-by", default="task,mode", metavar="KEY,...",
                   help="grouping of the statistics besides task x mode: task, mode and/or "
                        "manifest [setup] tags (e.g. task,mode,payload)")
    p.add_argument("--compare", dest="compare_groups", nargs=2, action="append", default=[],
                   metavar=("A", "B"), help="also compare group A with group B (names as in "
                                            "groups.csv, e.g. cart/duct/pilot=anna); repeatable")
    p.add_argument("--export", default="", metavar="LIST",
                   help="also export every trial: comma-separated tum, csv, mcap, parquet "
                        "(into --out/export/)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ductam_logs.campaign import CampaignOptions, discover, run_campaign
    from ductam_logs.cli.report_cmd import parse_formats
    from ductam_logs.errors import UsageError
    from ductam_logs.reports.progress import Progress

    formats = parse_formats(args.formats)
    quiet, verbose = bool(getattr(args, "quiet", False)), bool(getattr(args, "verbose", False))
    trials = discover(args.root, exclude=[args.out])
    bar = Progress(len(trials), "campaign", quiet=quiet, verbose=verbose)
    group_by = tuple(k.strip() for k in args.group_by.split(",") if k.strip())
    if not group_by:
        raise UsageError("--group-by", "no key given (task, mode or a [setup] tag)")
    options = CampaignOptions(out_dir=args.out, formats=formats, jobs=args.jobs,
                              scheduler=args.scheduler, compare=args.compare, force=args.force,
                              allow_roots=tuple(args.allow_root),
                              group_by=group_by,
                              compare_groups=tuple((a, b) for a, b in args.compare_groups),
                              export=tuple(f for f in args.export.split(",") if f.strip()))
    result = run_campaign(args.root, options, bar, trials)
    print(f"{len(result.outcomes)} trials ({result.redone} processed, {result.reused} unchanged, "
          f"{result.errors} failed) in {result.seconds:.1f} s")
    print(f"index: {result.index}")
    if result.stats is not None:
        print(f"statistics: {result.stats.note} {args.out / 'groups.csv'}, "
              f"{args.out / 'comparisons.csv'}, {args.out / 'tables' / 'results.md'}")
    if verbose:
        print(f"metrics: {result.csv} {result.parquet}")
    if result.errors:
        for o in result.outcomes:
            if not o.ok:
                print(f"error: {terminal_text(o.path)}: {terminal_text(o.error)}",
                      file=sys.stderr)
        return 2
    return 1 if result.failed_claims else 0
