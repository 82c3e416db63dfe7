"""A campaign's statistics outputs, written from the trials' outcomes.

:func:`write_campaign_stats` takes one :class:`StatsEntry` per trial (the campaign's
``TrialOutcome`` satisfies it) and writes into ``out_dir``:

* ``groups.csv``: per group and numeric metric n, mean, median, std, 95 % t interval, min, max
  (:mod:`.campaign_stats`; every grouping asked for: task x mode always, ``--group-by``);
* ``comparisons.csv``: duct against quad for each task flown in both modes, and every pair of
  groups asked for (``--compare A B``): difference, Hedges' g, Welch or paired t test;
* ``parameters.csv``: the flight-controller parameters that differ between trials;
* ``tables/results.md`` and ``tables/results.tex``: the results table (:mod:`.campaign_tables`);
* ``figures/<metric>.pdf`` / ``.svg``: the key metrics by group (:mod:`.campaign_figures`);
* ``figures/overlay-<task>-duct-vs-quad.pdf`` / ``.svg`` (and ``overlay-<task>-<mode>`` for a
  group whose task was flown in one mode only): the repeated trials overlaid
  (:mod:`.campaign_overlays`), from the traces the trials' workers wrote
  (``traces/<key>.npz``, :mod:`.campaign_traces`; one of each trial's ``outputs``).

Failed trials are left out of every statistic; ``note`` says how many.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from ductam_logs.atomic import write_text_atomic
from ductam_logs.reports.campaign_figures import (
    FORMATS,
    metric_figure_jobs,
    publication_style,
    render,
)
from ductam_logs.reports.campaign_overlays import plan_overlays
from ductam_logs.reports.campaign_stats import (
    CampaignStats,
    GroupedTable,
    compare_groups,
    group_stats,
    group_table,
    parameter_diff,
)
from ductam_logs.reports.campaign_tables import KEY_METRICS, write_results
from ductam_logs.reports.campaign_traces import EntryTrace, TrialTrace, entry_trace
from ductam_logs.reports.index import IndexEntry, metric_table

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["DEFAULT_GROUPING", "StatsEntry", "stats_table", "warm_up_figures",
           "write_campaign_stats"]

#: The grouping every campaign gets (the duct-vs-quad comparisons are made on it).
DEFAULT_GROUPING = ("task", "mode")


class StatsEntry(IndexEntry, Protocol):
    """A trial as the statistics read it: the index entry plus its manifest tags and its
    flight-controller parameters (name -> value as text; empty when the logs hold none)."""

    @property
    def tags(self) -> Mapping[str, str]: ...
    @property
    def parameters(self) -> Mapping[str, str]: ...


def stats_table(entries: Sequence[StatsEntry], frame: pd.DataFrame | None = None
                ) -> pd.DataFrame:
    """The per-trial metric table with one ``tag.<name>`` column per tag any trial has.

    ``frame``: :func:`~.index.metric_table` of ``entries`` when the caller has it (a copy gets
    the tag columns)."""
    frame = metric_table(entries) if frame is None else frame.copy()
    names = sorted({k for e in entries for k in e.tags})
    for n in names:
        frame[f"tag.{n}"] = [e.tags.get(n) for e in entries]
    return frame


def _duct_vs_quad(g: GroupedTable) -> list[tuple[str, str, str]]:
    have = set(g.groups)
    tasks = sorted({n.split("/")[0] for n in have})
    return [(f"{t}/duct", f"{t}/quad", "duct vs quad") for t in tasks
            if f"{t}/duct" in have and f"{t}/quad" in have]


def _traces(out_dir: Path, entries: Sequence[StatsEntry],
            found: Sequence[EntryTrace] | None = None) -> tuple[list[TrialTrace], list[str]]:
    """The reported trials' traces (their ``traces/`` output) and a warning per problem;
    ``found``: :func:`entry_trace` of each entry, in the same order, when read already."""
    if found is None:
        found = [entry_trace(out_dir, e) for e in entries]
    elif len(found) != len(entries):
        raise ValueError(f"{len(found)} traces for {len(entries)} entries")
    traces = [f.trace for f in found if f.trace is not None]
    problems = [f.problem for f in found if f.problem]
    without = sum(f.without for f in found)
    if without:
        problems.append(f"overlays: {without} reported trial{'s' if without != 1 else ''} "
                        "without a trace (no report format written) left out")
    return traces, problems


class _TwoGroups:
    """Two groups of two values for any metric: what :func:`warm_up_figures` draws."""

    groups = ("duct", "quad")

    def metric_values(self, name: str, metric: object) -> npt.NDArray[np.float64]:
        return np.array([0.0, 1.0]) if name == "duct" else np.array([0.5, 2.0])


def warm_up_figures() -> None:
    """Draw one small box-plot figure and save it as PDF and SVG in memory (no file written).

    The first figure a process draws imports matplotlib's PDF and SVG backends and fontTools'
    subsetter and reads the font file (about 0.25 s of CPU): every process
    :func:`~.campaign_figures.render` forks pays it unless the process it is forked from did
    it first (the campaign does, while its trials run). Only caches are filled: a figure drawn
    afterwards is the same bytes.
    """
    for job in metric_figure_jobs(Path("."), _TwoGroups(), KEY_METRICS[:1]):
        with publication_style():
            fig = job.draw()
            for fmt in FORMATS:
                fig.savefig(io.BytesIO(), format=fmt,
                            metadata={"CreationDate": None} if fmt == "pdf" else {"Date": None})


def write_campaign_stats(out_dir: Path, entries: Sequence[StatsEntry],
                         group_by: Sequence[str] = DEFAULT_GROUPING,
                         compare: Sequence[tuple[str, str]] = (),
                         workers: int = 1, frame: pd.DataFrame | None = None,
                         traces: Sequence[EntryTrace] | None = None) -> CampaignStats:
    """Compute the campaign's statistics and write the files listed in the module docstring;
    the figures in ``workers`` processes (:func:`~.campaign_figures.render`).

    ``frame`` (:func:`~.index.metric_table` of ``entries``) and ``traces`` (:func:`entry_trace`
    of each entry, in order): what the caller made already, as the trials finished."""
    import pandas as pd

    table = stats_table(entries, frame)
    groupings: list[tuple[str, ...]] = [DEFAULT_GROUPING]
    if tuple(group_by) not in groupings:
        groupings.append(tuple(group_by))
    grouped = [group_table(table, g) for g in groupings]
    groups = group_stats(grouped)
    pairs_frames = [compare_groups(grouped[0], _duct_vs_quad(grouped[0]))]
    warnings = []
    for a, b in compare:
        home = next((g for g in grouped if a in g.groups and b in g.groups), None)
        if home is None:
            known = sorted({n for g in grouped for n in g.groups})
            warnings.append(f"--compare {a} {b}: no grouping has both groups; groups: "
                            + ", ".join(known))
            continue
        pairs_frames.append(compare_groups(home, [(a, b, "--compare")]))
    comparisons = pd.concat(pairs_frames, ignore_index=True)
    main = grouped[-1] if len(grouped) > 1 else grouped[0]
    key_group = dict(zip(table["key"], main.names, strict=True))
    params = parameter_diff({e.key: e.parameters for e in entries if e.ok}, key_group)
    used = sum(e.ok for e in entries)
    result = CampaignStats(tuple(groupings), groups, comparisons, params, (), used,
                           len(entries) - used, tuple(warnings),
                           sum(bool(e.parameters) for e in entries if e.ok))
    files = [write_text_atomic(out_dir / "groups.csv", groups.to_csv(index=False)),
             write_text_atomic(out_dir / "comparisons.csv", comparisons.to_csv(index=False)),
             write_text_atomic(out_dir / "parameters.csv", params.to_csv(index=False))]
    tables = write_results(out_dir, groups, ",".join(main.grouping), result.note)
    files += [tables.markdown, tables.latex]
    found, problems = _traces(out_dir, entries, traces)
    overlays = plan_overlays(out_dir, found)
    boxes = metric_figure_jobs(out_dir, main, KEY_METRICS)
    # the overlays first: drawn in several processes, the longest first (an overlay has 2-6
    # axes, 0.26 s of CPU for figure-8 against 0.075 s for a box plot of one axis; drawn last
    # it kept one process busy while the other idled, bench/README.md)
    render([*(o.job for o in overlays), *boxes], workers)
    files += [f for job in (*boxes, *(o.job for o in overlays)) for f in job.files]
    return replace(result, files=tuple(files), overlays=overlays,
                   warnings=result.warnings + tuple(problems))
