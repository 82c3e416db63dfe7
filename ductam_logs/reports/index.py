"""The campaign's outputs over all trials: the index page, the metric tables and ``check.json``.

Pure rendering of what it is given: the caller (:mod:`ductam_logs.campaign`, which discovers,
loads and measures the trials) passes one :class:`IndexEntry` per trial (its ``TrialOutcome``
satisfies the protocol) and the paper check (:class:`~ductam_logs.metrics.check.CheckReport`),
and gets the files written atomically (temporary file, then ``os.replace``) into ``out_dir``:

* ``index.html``: a sortable table of every trial with key metrics, verdicts and links;
* ``metrics.csv`` and ``metrics.parquet``: one row per trial, every scalar metric a column
  ``m.<name>``;
* ``check.json``: every paper claim evaluated over all the trials.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from ductam_logs.atomic import write_atomic, write_text_atomic
from ductam_logs.metrics.catalog import MetricDef, View, table_row, viewed
from ductam_logs.reports.escape import esc
from ductam_logs.reports.html import format_value
from ductam_logs.reports.metrics_bridge import claim_rows_from_results
from ductam_logs.reports.page import SORT_SCRIPT, page, table

if TYPE_CHECKING:
    import pandas as pd

    from ductam_logs.metrics.check import CheckReport
    from ductam_logs.reports.campaign_stats import CampaignStats

__all__ = [
    "INDEX_METRICS",
    "IndexEntry",
    "MetricTables",
    "index_row",
    "metric_row",
    "metric_table",
    "write_check_json",
    "write_index",
    "write_metric_tables",
]

#: Metrics shown as columns of the index page (the catalog's ``View.INDEX``); every scalar
#: metric goes to the CSV / Parquet tables (:func:`~ductam_logs.metrics.catalog.table_row`).
INDEX_METRICS: tuple[MetricDef, ...] = viewed(View.INDEX)


class IndexEntry(Protocol):
    """One trial as the index shows it (read-only).

    Attributes:
        key: unique, file-name-safe id; path: the trial's input path.
        ok: loaded and reported; ``error`` says why not otherwise.
        name / task / mode: from the trial's metadata ("" when unknown).
        duration_s: trial length on its clock, s (None when unknown).
        passed / failed: paper claims checked on this trial (``failed`` without the known
            model gaps); known_gaps: claims that failed as their ``model_gap`` records.
        metrics: the metric columns of the trial (``catalog.table_row``; None: does not apply).
        outputs: output file names (relative to the output directory).
        missing: stream kinds the task needs that the trial lacks.
        verdict: ``error``, ``fail``, ``pass`` or ``-``.
    """

    @property
    def key(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def ok(self) -> bool: ...
    @property
    def name(self) -> str: ...
    @property
    def task(self) -> str: ...
    @property
    def mode(self) -> str: ...
    @property
    def error(self) -> str: ...
    @property
    def duration_s(self) -> float | None: ...
    @property
    def passed(self) -> int: ...
    @property
    def failed(self) -> int: ...
    @property
    def known_gaps(self) -> int: ...
    @property
    def metrics(self) -> Mapping[str, float | str | None]: ...
    @property
    def outputs(self) -> tuple[str, ...]: ...
    @property
    def missing(self) -> tuple[str, ...]: ...
    @property
    def verdict(self) -> str: ...


@dataclass(frozen=True)
class MetricTables:
    """The metric table files written by :func:`write_metric_tables`."""

    csv: Path
    parquet: Path


# --------------------------------------------------------------------------- metric tables
@functools.cache
def _metric_names() -> tuple[str, ...]:
    """The metric columns of every table row (:func:`~ductam_logs.metrics.catalog.table_row`,
    catalog order)."""
    return tuple(table_row({}))


def metric_row(o: IndexEntry) -> dict[str, Any]:
    """The row of one trial in :func:`metric_table` (column name -> value)."""
    row: dict[str, Any] = {"key": o.key, "trial": o.name, "path": o.path, "task": o.task,
                           "mode": o.mode, "status": "ok" if o.ok else "error",
                           "error": o.error, "verdict": o.verdict,
                           "duration_s": o.duration_s, "claims_passed": o.passed,
                           "claims_failed": o.failed, "claims_known_gaps": o.known_gaps}
    for n in _metric_names():
        row[f"m.{n}"] = o.metrics.get(n)
    return row


def metric_table(entries: Sequence[IndexEntry],
                 rows: Sequence[Mapping[str, Any]] | None = None) -> pd.DataFrame:
    """One row per trial (in the given order): identity, status, verdict, then ``m.<metric>``
    for every column of :func:`~ductam_logs.metrics.catalog.table_row` (catalog order; the same
    columns whatever the trials hold).

    ``rows``: :func:`metric_row` of each entry, in the same order, when the caller made them
    already (the campaign does as each trial finishes).

    A metric column is float64 when every present value is numeric, else a string column.
    """
    import pandas as pd

    if rows is None:
        rows = [metric_row(o) for o in entries]
    elif len(rows) != len(entries):
        raise ValueError(f"{len(rows)} rows for {len(entries)} entries")
    frame = pd.DataFrame(list(rows))
    for col in frame.columns:
        if col.startswith("m."):
            numeric = pd.to_numeric(frame[col], errors="coerce")
            if numeric.notna().sum() == frame[col].notna().sum():
                frame[col] = numeric.astype("float64")
            else:
                frame[col] = frame[col].astype("string")
    return frame


def write_metric_tables(out_dir: Path, entries: Sequence[IndexEntry],
                        frame: pd.DataFrame | None = None) -> MetricTables:
    """``out_dir/metrics.csv`` and ``out_dir/metrics.parquet`` of :func:`metric_table` (of
    ``entries``, or ``frame`` when the caller built it already)."""
    if frame is None:
        frame = metric_table(entries)
    csv_path = write_text_atomic(out_dir / "metrics.csv", frame.to_csv(index=False))

    def parquet(tmp: Path) -> None:
        frame.to_parquet(tmp, index=False)

    return MetricTables(csv_path, write_atomic(out_dir / "metrics.parquet", parquet))


def write_check_json(out_dir: Path, check: CheckReport) -> Path:
    """``out_dir/check.json``: the paper check (``claims``, ``passed``, ``failed``, ...)."""
    return write_text_atomic(out_dir / "check.json", json.dumps(check.to_json_dict(), indent=1))


# --------------------------------------------------------------------------- index page
def _fmt(value: float | str | None, scale: float = 1.0) -> tuple[str, str]:
    """(display text, sort key) of an index cell."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '<span class="na">-</span>', ""
    if isinstance(value, str):
        return esc(value), esc(value)
    v = value * scale
    text = f"{v:.3g}" if abs(v) < 1e3 else f"{v:.0f}"
    if text.startswith("-") and float(text) == 0:
        text = text[1:]                          # no "-0"
    return esc(text), esc(repr(v))


def index_row(o: IndexEntry) -> str:
    """The row of one trial in the index page's table (``<tr>...</tr>``)."""
    html_out = next((x for x in o.outputs if x.endswith(".html")), None)
    rrd_out = next((x for x in o.outputs if x.endswith(".rrd")), None)
    name = esc(o.name or o.key)
    link = f'<a href="{esc(html_out)}">{name}</a>' if html_out else name
    if rrd_out:
        link += f' <a class="badge" href="{esc(rrd_out)}">.rrd</a>'
    cells = [f'<td data-sort="{esc(o.key)}">{link}</td>',
             f'<td class="nowrap">{esc(o.task or "-")}</td>',
             f'<td><span class="badge {esc(o.mode)}">{esc(o.mode or "-")}</span></td>']
    text, key = _fmt(o.duration_s)
    cells.append(f'<td class="num" data-sort="{key}">{text}</td>')
    for d in INDEX_METRICS:
        text, key = _fmt(o.metrics.get(d.name), d.index_scale)
        cells.append(f'<td class="num" data-sort="{key}">{text}</td>')
    gaps = (f'<br><span class="na nowrap" title="claims that failed on this trial as their '
            f'model_gap records (docs/sim_calibration.md)">+{o.known_gaps} known gap'
            f'{"s" if o.known_gaps > 1 else ""}</span>' if o.known_gaps else "")
    cells.append(f'<td class="num">{o.passed}/{o.failed}{gaps}</td>')
    verdict = o.verdict
    if verdict == "pass" and o.metrics.get("task_outcome") in ("not done", "aborted"):
        verdict = "claims pass, task " + str(o.metrics.get("task_outcome"))
    css = verdict if verdict in ("pass", "fail", "error") else "na"
    cells.append(f'<td><span class="{esc(css)}">'
                 f"{esc(verdict)}</span></td>")
    detail = o.error or ("missing: " + ", ".join(o.missing) if o.missing else "")
    # the notes keep a readable width (words wrap; a long path breaks anywhere)
    cells.append(f'<td class="notes"><span class="{"error" if o.error else "na"}">'
                 f"{esc(detail)}</span></td>")
    return "<tr>" + "".join(cells) + "</tr>"


def write_index(out_dir: Path, entries: Sequence[IndexEntry], comparisons: Sequence[Path],
                title: str = "DuctAM campaign", check: CheckReport | None = None,
                stats: CampaignStats | None = None,
                rows: Sequence[str] | None = None) -> Path:
    """The index page: a sortable table of every trial with links and verdicts; with
    ``stats``, the groups, comparisons and parameter differences too.

    ``rows``: :func:`index_row` of each entry, in the same order, when the caller made them
    already (the campaign does as each trial finishes); the table lists them by key.
    """
    if rows is None:
        rows = [index_row(o) for o in entries]
    elif len(rows) != len(entries):
        raise ValueError(f"{len(rows)} rows for {len(entries)} entries")
    rows = [row for _, row in sorted(zip((o.key for o in entries), rows, strict=True),
                                     key=lambda pair: pair[0])]
    header = ["trial", "task", "mode", "duration (s)", *[d.index_header for d in INDEX_METRICS],
              "claims pass/fail", "verdict", "notes"]
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    grid = (f'<table class="sortable" id="trials"><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>")
    ok = sum(o.ok for o in entries)
    failed = sum(o.failed for o in entries)
    passed = sum(o.passed for o in entries)
    gaps = sum(o.known_gaps for o in entries)
    comp = ""
    if comparisons:
        comp = "<h2>Comparisons</h2><ul>" + "".join(
            f'<li><a href="{esc(p.name)}">{esc(p.stem)}</a></li>' for p in comparisons) + "</ul>"
    summary = table(["trials", "reported", "errors", "trial claims passed", "trial claims failed",
                     "known model gaps"],
                    [[esc(len(entries)), esc(ok), esc(len(entries) - ok), esc(passed),
                      esc(failed), esc(gaps)]], numeric=(0, 1, 2, 3, 4, 5), table_id="summary")
    body = (f"<h1>{esc(title)}</h1><p class=\"sub\">{len(entries)} trials &middot; click a "
            "column to sort &middot; metrics also in <a href=\"metrics.csv\">metrics.csv</a>, "
            "<a href=\"metrics.parquet\">metrics.parquet</a> and <a href=\"check.json\">"
            f"check.json</a></p>{summary}{_COUNTS}<h2>Trials</h2>{grid}{comp}"
            f"{_stats_sections(stats)}{_check_section(check)}")
    return write_text_atomic(out_dir / "index.html", page(title, body, scripts=[SORT_SCRIPT],
                                                          local_images=stats is not None))


_COUNTS = ("<p class=\"sub\">Trial claims passed / failed count every paper claim checked on "
           "each trial, once per trial that matches it; the Paper check below counts each "
           "claim once, over all its runs (a claim checked on no trial is not evaluated), so "
           "the two totals differ. A known model gap is a calibrated claim that fails as its "
           "model_gap records (docs/sim_calibration.md): counted apart, not as failed. A claim "
           "passing does not mean the task was done: the task "
           "column is the trial's own outcome (object moved or turned, rig force reached, lap "
           "completed; aborted when the log records an abort or kill).</p>")


def _check_section(check: CheckReport | None) -> str:
    if check is None:
        return ""
    body = []
    for r, row in zip(check.results, claim_rows_from_results(check.results), strict=True):
        verdict = ('<span class="fail">FAIL (known model gap)</span>' if r.known_gap else
                   {True: '<span class="pass">PASS</span>',
                    False: '<span class="fail">FAIL</span>',
                    None: '<span class="na">not evaluated</span>'}[r.passed])
        body.append([esc(r.claim.id), esc(r.claim.section), esc(r.claim.quantity),
                     esc(row.paper), format_value(row.value), esc(r.runs), verdict,
                     f'<span class="na">{esc(row.note)}</span>'])
    gaps = (f" ({check.known_gaps} of them known model gaps: calibrated claims the "
            "simulator, flown fairly, cannot reach; docs/sim_calibration.md)"
            if check.known_gaps else "")
    return (f"<h2>Paper check</h2><p>{check.passed} passed, {check.failed} failed{gaps}, "
            f"{check.not_evaluated} not evaluated (no matching trial). Over these trials only "
            "(the demo: one run per experiment); <code>ductam-report check</code> averages 3 "
            "seeds per experiment, so its numbers differ a little.</p>"
            + table(["claim", "section", "quantity", "paper", "measured", "runs", "verdict",
                     "note"], body, numeric=(4, 5), table_id="check"))


# --------------------------------------------------------------------------- statistics
def _num(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '<span class="na">-</span>'
    return esc(f"{float(value):{fmt}}")


def _groups_section(stats: CampaignStats) -> str:
    from ductam_logs.metrics.catalog import metric
    from ductam_logs.reports.campaign_tables import KEY_METRICS
    from ductam_logs.reports.stats import CI_METHOD

    g = stats.groups
    out = []
    for grouping in stats.groupings:
        rows_g = g[g["grouping"] == ",".join(grouping)]
        shown = [d for d in KEY_METRICS if (rows_g[rows_g["metric"] == d.name]["n"] > 0).any()]
        body = []
        for name in sorted(set(rows_g["group"])):
            mine = rows_g[rows_g["group"] == name]
            first = mine.iloc[0]
            cells = [esc(name), esc(int(first["trials"])), esc(int(first["failed"]))]
            for d in shown:
                hit = mine[mine["metric"] == d.name]
                r = hit.iloc[0] if not hit.empty else None
                if r is None or int(r["n"]) == 0:
                    cells.append('<span class="na">-</span>')
                    continue
                spread = ("" if int(r["n"]) < 2 else f" &plusmn; {_num(r['std'], d.fmt)}")
                text = f"{_num(r['mean'], d.fmt)}{spread} (n={int(r['n'])})"
                if r["ci95_t_low"] == r["ci95_t_low"] and r["ci95_t_low"] is not None:
                    text += (f'<br><span class="na">[{_num(r["ci95_t_low"], d.fmt)}, '
                             f'{_num(r["ci95_t_high"], d.fmt)}]</span>')
                elif r["note"]:
                    text += f'<br><span class="na">{esc(r["note"])}</span>'
                cells.append(text)
            body.append(cells)
        header = ["group", "trials", "failed",
                  *[f"{metric(d.name).label} ({d.unit})" if d.unit else d.label for d in shown]]
        out.append(f"<h3>By {esc(' x '.join(grouping))}</h3>"
                   + table(header, body, numeric=tuple(range(1, len(header))),
                           table_id="groups-" + "-".join(grouping)))
    return (f"<h2>Groups</h2><p>{esc(stats.note)} Mean &plusmn; std (n), {esc(CI_METHOD)} "
            'below; every numeric metric in <a href="groups.csv">groups.csv</a>, the paper '
            'table in <a href="tables/results.md">tables/results.md</a> / '
            '<a href="tables/results.tex">.tex</a>, figures in figures/.</p>' + "".join(out))


def _comparisons_section(stats: CampaignStats) -> str:
    from ductam_logs.metrics.catalog import metric
    from ductam_logs.reports.campaign_tables import KEY_METRICS

    c = stats.comparisons
    keys = {d.name for d in KEY_METRICS}
    rows = []
    for _, r in c[c["metric"].isin(keys)].iterrows():
        d = metric(str(r["metric"]))
        diff = _num(r["difference"], d.fmt)
        if r["diff_ci95_t_low"] == r["diff_ci95_t_low"] and r["diff_ci95_t_low"] is not None:
            diff += (f' <span class="na">[{_num(r["diff_ci95_t_low"], d.fmt)}, '
                     f'{_num(r["diff_ci95_t_high"], d.fmt)}]</span>')
        rows.append([esc(f"{r['a']} vs {r['b']}"), esc(d.label), esc(d.unit),
                     f"{int(r['n_a'])} / {int(r['n_b'])}", _num(r["mean_a"], d.fmt),
                     _num(r["mean_b"], d.fmt), diff, _num(r["hedges_g"], ".2f"),
                     esc(r["test"]), _num(r["p_value"], ".3g"),
                     f'<span class="na">{esc(r["note"] or "")}</span>'])
    warn = "".join(f'<p class="error">{esc(w)}</p>' for w in stats.warnings)
    if not rows:
        return (f"<h2>Group comparisons</h2>{warn}<p class=\"na\">No two groups to compare "
                "(no task flown in both modes, no --compare).</p>")
    return ("<h2>Group comparisons</h2><p>Difference a &minus; b [95 % t interval], Hedges' g "
            "(pooled std), Welch's t test, or the paired t test when the trials carry matching "
            '<code>pair</code> tags; every numeric metric in <a href="comparisons.csv">'
            f"comparisons.csv</a>.</p>{warn}"
            + table(["groups", "metric", "unit", "n a / b", "mean a", "mean b",
                     "difference a - b", "Hedges' g", "test", "p", "note"], rows,
                    numeric=(3, 4, 5, 6, 7, 9), table_id="comparisons"))


def _parameters_section(stats: CampaignStats) -> str:
    p = stats.parameters
    if stats.with_parameters == 0:
        return ('<h2>Parameters</h2><p class="na" id="parameters">No parameters in these '
                "logs.</p>")
    if p.empty:
        return ('<h2>Parameters</h2><p class="na" id="parameters">Every parameter has the same '
                f"value in the {stats.with_parameters} trials that log parameters.</p>")
    rows = []
    for name, sub in p.groupby("parameter", sort=True):
        per_group = []
        for group, gsub in sub.groupby("group", sort=True):
            values = sorted(set(gsub["value"]))
            per_group.append(f"{esc(group)}: {esc(', '.join(values))}")
        rows.append([esc(name), "<br>".join(per_group)])
    return ("<h2>Parameters</h2><p>Flight-controller parameters whose values differ between "
            'trials (per group; per trial in <a href="parameters.csv">parameters.csv</a>).</p>'
            + table(["parameter", "values by group"], rows, table_id="parameters"))


def _figure_links(stem: str) -> str:
    return " ".join(f'<a href="figures/{esc(stem)}.{fmt}">.{fmt}</a>' for fmt in ("pdf", "svg"))


def _figures_section(stats: CampaignStats) -> str:
    """The overlays of the repeated trials (duct vs quad side by side where a task has both
    modes, else the group's own: :mod:`.campaign_overlays`), links to every figure file."""
    shown = sorted(stats.overlays, key=lambda o: o.stem)
    figs = "".join(
        f'<figure id="{esc(o.stem)}"><img src="figures/{esc(o.stem)}.svg" alt="{esc(o.title)}"'
        f' loading="lazy"><figcaption>{esc(o.title)}: {esc(o.caption)} {_figure_links(o.stem)}'
        "</figcaption></figure>" for o in shown)
    metrics = sorted({f.stem for f in stats.files if f.parent.name == "figures"
                      and not f.stem.startswith("overlay-")})
    boxes = ("<p>Key metrics by group (box plots with every trial): " + "; ".join(
        f"{esc(m)} {_figure_links(m)}" for m in metrics) + ".</p>") if metrics else ""
    if not shown and not boxes:
        return ""
    intro = ("<p>The repeated trials of each task x mode group overlaid (the paper's Fig. 4-6 "
             "style), duct and quad side by side where a task was flown in both modes (each "
             "group whole); PDF with embedded TrueType fonts, SVG with text as text.</p>"
             if shown else '<p class="na">No overlays: no reported trial has a trace.</p>')
    return f"<h2>Figures</h2>{intro}{figs}{boxes}"


def _stats_sections(stats: CampaignStats | None) -> str:
    if stats is None:
        return ""
    return (_groups_section(stats) + _figures_section(stats) + _comparisons_section(stats)
            + _parameters_section(stats))
