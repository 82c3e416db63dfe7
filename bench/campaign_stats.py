"""Campaign statistics benchmark: groups, comparisons, parameters, tables and figures of 200 trials.

The trials are synthesized outcomes (no logs are parsed: the statistics only read the per-trial
metric rows): 6 tasks x 2 modes x 2 pilots, paired by a ``pair`` tag, every numeric catalog
metric drawn from a normal distribution, 40 PX4-like parameters of which 3 vary, and 2 failed
trials. In interleaved runs (same load for both) it times

* stats: :func:`ductam_logs.reports.campaign_report.write_campaign_stats` with ``--group-by
  task,mode,pilot`` and one ``--compare``: what this work adds to a campaign
  (groups.csv, comparisons.csv, parameters.csv, results.md/.tex, 10 PDF + SVG figures);
* reference: what the campaign's aggregate step already did before it, ``metrics.csv`` /
  ``.parquet`` and the index page of the same 200 trials;

and prints the medians and the load average. Goal: stats < 5 s.

Usage::

    /work/main/.venv/bin/python bench/campaign_stats.py [--runs 5] [--trials 200]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from _timing import interleaved_medians  # bench/ is the script's directory

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TASKS = ("figure8", "force-rig", "cart", "door", "drawer", "crate")


def _outcomes(n: int) -> list[object]:
    from ductam_logs.campaign import TrialOutcome
    from ductam_logs.metrics.catalog import Kind, scalars

    rng = np.random.default_rng(1)
    numeric = [d.name for d in scalars() if d.kind in (Kind.NUMBER, Kind.COUNT)]
    out: list[object] = []
    for i in range(n):
        task, mode = TASKS[(i // 2) % len(TASKS)], ("duct", "quad")[i % 2]
        pair = i // 2
        metrics = {name: float(rng.normal(1.0 + 0.2 * (mode == "quad"), 0.1))
                   for name in numeric}
        params = {f"P_{k:02d}": str(k) for k in range(40)}
        params.update({"MPC_XY_VEL_MAX": str(10 + i % 3), "MC_PITCH_P": str(6.5 + (i % 2)),
                       "SYS_FW": "1.15" if i < n // 2 else "1.16"})
        ok = i not in (5, 17)
        out.append(TrialOutcome(
            key=f"t{i:03d}", path=f"/lab/t{i:03d}", ok=ok, name=f"t{i:03d}", task=task,
            mode=mode, error="" if ok else "synthetic failure", duration_s=60.0,
            metrics=metrics if ok else {}, outputs=(f"t{i:03d}.html",),
            tags={"pair": str(pair), "pilot": ("anna", "ben")[(i // 4) % 2]},
            parameters=params if ok else {}))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--trials", type=int, default=200)
    args = ap.parse_args()

    from ductam_logs.reports.campaign_report import write_campaign_stats
    from ductam_logs.reports.index import write_index, write_metric_tables

    entries = _outcomes(args.trials)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)

        def stats() -> None:
            write_campaign_stats(out, entries, ("task", "mode", "pilot"),  # type: ignore[arg-type]
                                 (("cart/duct/pilot=anna", "cart/duct/pilot=ben"),))

        def reference() -> None:
            write_metric_tables(out, entries)  # type: ignore[arg-type]
            write_index(out, entries, [])  # type: ignore[arg-type]

        ours, ref = interleaved_medians(stats, reference, args.runs)
        figures = len(list((out / "figures").iterdir()))

        from ductam_logs.reports.campaign_figures import write_metric_figures
        from ductam_logs.reports.campaign_report import stats_table
        from ductam_logs.reports.campaign_stats import group_table
        from ductam_logs.reports.campaign_tables import KEY_METRICS

        grouped = group_table(stats_table(entries), ("task", "mode", "pilot"))  # type: ignore[arg-type]

        def figs() -> None:
            write_metric_figures(out, grouped, KEY_METRICS)

        fig_s, _ = interleaved_medians(figs, lambda: None, args.runs)
    load = os.getloadavg()
    print(f"{args.trials} trials, {args.runs} runs, load avg {load[0]:.1f} {load[1]:.1f} "
          f"{load[2]:.1f}")
    print(f"statistics + tables + {figures} figure files (write_campaign_stats): "
          f"median {ours:.2f} s (goal < 5 s)")
    print(f"  of which the figures alone: median {fig_s:.2f} s; statistics, CSV files and "
          f"tables: {ours - fig_s:.2f} s")
    print(f"reference, metrics.csv/.parquet + index without statistics: median {ref:.2f} s")


if __name__ == "__main__":
    main()
