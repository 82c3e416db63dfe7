"""A comparison report of two or more trials (duct mode against quad mode on one task).

One self-contained HTML page: the trials side by side (task, mode, duration), their metrics in
one table (one column per trial, the paper's value where a claim applies), and the overlaid
figures of :func:`~.figures.overlay_figures` (paths, pitch, duct speed, force). Written by
:func:`.pipeline.write_comparison` from the reports the per-trial pipeline already made.
"""

from __future__ import annotations

from collections.abc import Sequence

from ductam_logs.errors import ReportError
from ductam_logs.metrics.check import evaluate_claims
from ductam_logs.metrics.claims import ClaimKind, load_claims
from ductam_logs.reports.content import MetricRow, TrialReport
from ductam_logs.reports.escape import esc
from ductam_logs.reports.figures import overlay_figures
from ductam_logs.reports.html import figure_html, format_value
from ductam_logs.reports.metrics_bridge import (
    claim_rows_from_results,
    labels_for,
    observations_for,
)
from ductam_logs.reports.page import page, table

__all__ = ["render_comparison_html"]


def _cell(row: MetricRow | None) -> str:
    if row is None:
        return '<span class="na">-</span>'
    text = format_value(row.value)
    if row.verdict:
        text += f' <span class="{esc(row.verdict)}">{esc(row.verdict.upper())}</span>'
    return text


def _paper_comparisons(reports: Sequence[TrialReport]) -> str:
    """The paper's mode-against-mode claims (e.g. mean |pitch| duct / quad) on these trials."""
    obs = [o for r in reports if r.metrics_json
           for o in observations_for(r.metrics_json, labels_for(r.trial), r.trial.meta.name)]
    tasks = {r.trial.meta.task.value for r in reports}
    claims = [c for c in load_claims() if c.kind is ClaimKind.COMPARISON and c.scenario in tasks]
    results = [r for r in evaluate_claims(obs, claims).results if r.passed is not None]
    if not results:
        return ""
    rows = [[esc(row.name), esc(row.paper), format_value(row.value),
             f'<span class="{esc(row.verdict)}">{esc(row.verdict.upper())}</span>',
             f'<span class="na">{esc(row.note)}</span>']
            for row in claim_rows_from_results(results)]
    return ("<h3>The paper's comparisons</h3>"
            + table(["claim", "paper", "measured", "verdict", "note"], rows, numeric=(2,),
                    table_id="comparisons"))


def render_comparison_html(reports: Sequence[TrialReport],
                           links: Sequence[str | None] = (), back_link: str | None = None) -> str:
    """The comparison page; ``links`` are optional relative links to each trial's own report.

    Raises:
        ReportError: fewer than two trials.
    """
    if len(reports) < 2:
        raise ReportError("compare", f"a comparison needs two or more trials, got {len(reports)}")
    trials = [r.trial for r in reports]
    tasks = sorted({t.meta.task.value for t in trials})
    note = ""
    if len(tasks) > 1:
        note = (f'<div class="box warn">The trials are of different tasks '
                f"({esc(', '.join(tasks))}); the overlays compare unlike experiments.</div>")
    head_rows = []
    for i, r in enumerate(reports):
        a, b = r.trial.time_span()
        link = links[i] if i < len(links) else None
        name = (f'<a href="{esc(link)}">{esc(r.trial.meta.name)}</a>' if link
                else esc(r.trial.meta.name))
        passed, failed = r.verdicts
        head_rows.append([name, esc(r.trial.meta.task.value),
                          f'<span class="badge {esc(r.trial.meta.mode.value)}">'
                          f"{esc(r.trial.meta.mode.value)}</span>",
                          esc(f"{b - a:.2f}"), esc(len(r.contacts)),
                          esc(f"{passed} / {failed}")])
    summary = table(["trial", "task", "mode", "duration (s)", "contacts", "claims pass / fail"],
                    head_rows, numeric=(3, 4), table_id="trials")
    names: list[str] = []
    by_trial: list[dict[str, MetricRow]] = []
    for r in reports:
        rows = {m.name: m for m in r.rows}
        by_trial.append(rows)
        names.extend(n for n in rows if n not in names)
    def line(name: str) -> list[str]:
        first = next((d[name] for d in by_trial if name in d), None)
        unit = first.unit if first else ""
        paper = " / ".join(dict.fromkeys(d[name].paper for d in by_trial
                                         if name in d and d[name].paper))
        return [esc(name), esc(unit), esc(paper), *[_cell(d.get(name)) for d in by_trial]]

    def is_claim(name: str) -> bool:
        return any(d[name].is_claim for d in by_trial if name in d)

    def all_absent(name: str) -> bool:
        return all(d[name].value is None for d in by_trial if name in d)

    header = ["metric", "unit", "paper", *[t.meta.name for t in trials]]
    numeric = tuple(range(3, 3 + len(trials)))
    claim_names = [n for n in names if is_claim(n)]
    shown = [n for n in names if not is_claim(n) and not all_absent(n)]
    absent = [n for n in names if not is_claim(n) and all_absent(n)]
    parts = [_paper_comparisons(reports)]
    if claim_names:
        parts.append("<h3>Paper claims, per trial</h3>"
                     + table(header, [line(n) for n in claim_names], numeric=numeric,
                             table_id="claims"))
    if shown:
        parts.append("<h3>Metrics</h3>" + table(header, [line(n) for n in shown],
                                                 numeric=numeric, table_id="metrics"))
    if absent:
        parts.append(f"<details><summary>{len(absent)} metrics apply to none of these trials"
                     "</summary>" + table(header, [line(n) for n in absent], numeric=numeric)
                     + "</details>")
    metrics = "".join(parts) if names else '<p class="na">No metrics computed.</p>'
    figs = overlay_figures(trials, [r.contacts for r in reports])
    title = " vs ".join(t.meta.name for t in trials)
    back = (f'<p class="sub"><a href="{esc(back_link)}">&larr; campaign index</a></p>'
            if back_link else "")
    body = (f"{back}<h1>Comparison: {esc(title)}</h1>"
            f'<p class="sub">{len(trials)} trials, task {esc(", ".join(tasks))}</p>{note}'
            f"<h2>Trials</h2>{summary}<h2>Metrics</h2>{metrics}"
            f"<h2>Overlays</h2>{''.join(figure_html(f) for f in figs)}")
    return page(f"Comparison: {title}", body)

