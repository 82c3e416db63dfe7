"""One self-contained HTML report per trial.

Sections: summary (task, mode, duration, sources with formats and clock offsets, streams,
data-quality warnings, what is missing), the metrics table with the paper's value and verdict
where a claim applies, the interactive panels with the paper's figures first
(:mod:`.panels.paper`, each with a static SVG twin for print), and the trial's events. Every
string from a file is escaped (:func:`~.escape.esc`); images are ``data:`` URIs; a CSP forbids
any fetch, so the page opens offline and requests nothing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ductam_logs.atomic import write_text_atomic
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Trial
from ductam_logs.reports.content import MetricRow, TrialReport, missing_streams
from ductam_logs.reports.escape import esc, inside
from ductam_logs.reports.names import Output, trial_file
from ductam_logs.reports.page import page, table
from ductam_logs.reports.panels.model import PanelSet

__all__ = [
    "format_value",
    "html_file_name",
    "metrics_section",
    "render_trial_html",
    "write_trial_html",
]

#: Events shown in the events table at most (the rest are counted).
MAX_EVENTS = 400


def html_file_name(trial_name: str) -> str:
    """The report file name of a trial (safe, inside the output directory)."""
    return trial_file(trial_name, Output.HTML)


def format_value(value: float | str | None, unit: str = "") -> str:
    """A metric value as escaped text: 4 significant digits, ``n/a`` for None."""
    if value is None:
        return '<span class="na">n/a</span>'
    if isinstance(value, float):
        if not math.isfinite(value):
            return '<span class="na">n/a</span>'
        text = f"{value:.4g}" if abs(value) < 1e3 else f"{value:.0f}"
        if text in ("-0", "-0.0"):
            text = "0"
        return esc(text)
    return esc(value)


def _duration(trial: Trial) -> float:
    a, b = trial.time_span()
    return float(b - a) if math.isfinite(a) and math.isfinite(b) else float("nan")


def _rate(samples: int, t: np.ndarray) -> str:
    if samples < 2 or not math.isfinite(float(t[-1] - t[0])) or t[-1] <= t[0]:
        return ""
    return f"{(samples - 1) / float(t[-1] - t[0]):.0f}"


def _summary(trial: Trial) -> str:
    meta = trial.meta
    a, b = trial.time_span()
    rows = [
        ("Task", esc(meta.task.value)),
        ("Mode", f'<span class="badge {esc(meta.mode.value)}">{esc(meta.mode.value)}</span>'),
        ("Duration", esc(f"{_duration(trial):.2f} s") if math.isfinite(a) else "n/a"),
        ("Time span", esc(f"{a:.3f} .. {b:.3f} s (trial clock)") if math.isfinite(a) else "n/a"),
        ("Vehicle", esc(f"{meta.vehicle.mass_kg * 1000:.0f} g ("
                        + ("stated" if "mass_kg" in meta.vehicle_stated
                           else "assumed: the paper's DuctAM, not stated")
                        + f"), body {meta.vehicle_body!r}")),
    ]
    if meta.objects:
        rows.append(("Objects", esc(", ".join(meta.objects))))
    if meta.notes:
        rows.append(("Notes", esc(meta.notes)))
    for key, value in meta.extra.items():
        rows.append((esc(key), esc(value)))
    body = "".join(f"<tr><th>{k}</th><td class=\"wrap\">{v}</td></tr>" for k, v in rows)
    return f'<table class="kv">{body}</table>'


def _parameters(trial: Trial, limit: int = 300) -> str:
    """A folded section per source with parameters: the ones that differ from their logged
    default and the ones changed during the log (``""`` when no source has parameters)."""
    parts: list[str] = []
    for ps in trial.parameters:
        if not ps.count:
            continue
        changed = ps.changed_in_flight()
        nondef = ps.non_default()
        rows = [[esc(c.name), esc(f"{c.value:g}"), "changed during the log at "
                 + ("an unknown time" if c.t_s != c.t_s else f"{c.t_s:.3f} s")]
                for c in changed]
        rows += [[esc(p.name), esc(f"{p.value:g}"),
                  esc(f"differs from the {p.default_from} default {p.default:g}")]
                 for p in nondef if p.default is not None]
        head = (f"Parameters of {ps.source} ({ps.count}; "
                + (f"{len(nondef)} differ from the logged default" if ps.has_defaults
                   else "no defaults logged")
                + f"; {len(changed)} changed during the log)")
        body = (table(["parameter", "value", "what"], rows[:limit], numeric=(1,),
                      table_id=f"params-{len(parts)}")
                + (f'<p class="na">{len(rows) - limit} more rows not shown '
                   "(ductam-report inspect --json lists them all).</p>"
                   if len(rows) > limit else "")
                if rows else '<p class="na">None differs from its default or changed during '
                "the log.</p>")
        parts.append(f"<details><summary>{esc(head)}</summary>{body}</details>")
    return "".join(parts)


def _sources(trial: Trial) -> str:
    rows = []
    for s in trial.sources:
        rows.append([esc(s.id), f'<span class="wrap">{esc(s.path)}</span>', esc(s.format),
                     esc(s.role or "-"), esc(f"{s.size_bytes / 1e6:.2f} MB") if s.size_bytes
                     else "-", esc(s.clock.source_clock), esc(f"{s.clock.offset_s:+.6f}")])
    if not rows:
        return '<p class="na">No sources recorded.</p>'
    return table(["id", "path", "format", "role", "size", "clock", "offset (s)"], rows,
                 numeric=(6,), table_id="sources")


def _lag_text(report: TrialReport) -> str:
    """The flagged estimator lag as one sentence ("" when not flagged)."""
    from ductam_logs.reports.metrics_bridge import estimator_lag_flag

    lag = estimator_lag_flag(report.metrics_json)
    if lag is None:
        return ""
    return (f"Estimator lag {lag.lag_s * 1e3:+.0f} ms (limit {lag.threshold_s * 1e3:.0f} ms): "
            f"the flight log's position lags its IMU when timed on {lag.source}'s clock, "
            "so the clock alignment absorbed an estimator latency and the tracking errors "
            "above read low (alignment.estimator_lag).")


def _alignment(report: TrialReport) -> str:
    from ductam_logs.reports.metrics_bridge import alignment_rows

    rows = alignment_rows(report.metrics_json)
    lag = _lag_text(report)
    flag = f'<div class="box warn" id="estimator-lag">{esc(lag)}</div>' if lag else ""
    if not rows:
        return flag
    body = [[esc(r.source), esc(r.role), esc(f"{r.offset_s:+.4f}") if r.offset_s is not None
             else "-", esc(f"{r.peak:.3f}") if r.peak is not None else "-",
             '<span class="pass">applied</span>' if r.applied else '<span class="na">no</span>',
             f'<span class="na">{esc(r.reason)}</span>'] for r in rows]
    return ("<p>Clock alignment onto the flight log (cross-correlation of shared signals; "
            "the offsets above include it when applied):</p>"
            + table(["source", "role", "estimated offset (s)", "peak", "applied", "note"], body,
                    numeric=(2, 3), table_id="alignment") + flag)


def _streams(trial: Trial) -> str:
    rows = []
    for s in trial.streams:
        t = s.data["t"].to_numpy()
        span = f"{t[0]:.2f} .. {t[-1]:.2f}" if s.samples else "-"
        rows.append([esc(s.kind.value), esc(s.body), esc(s.source), esc(s.topic),
                     esc(s.samples),
                     "" if s.kind is StreamKind.EVENTS else esc(_rate(s.samples, t)), esc(span)])
    return table(["stream", "body", "source", "topic", "samples", "rate (Hz)", "t (s)"], rows,
                 numeric=(4, 5))


def _warnings(trial: Trial, report: TrialReport, not_drawn: Sequence[str]) -> str:
    parts = []
    missing = missing_streams(trial)
    if missing:
        parts.append('<div class="box warn" id="missing"><b>Missing streams:</b> '
                     + esc(", ".join(k.value for k in missing))
                     + f" (task {esc(trial.meta.task.value)} expects them; the parts of the "
                       "report that need them are left out).</div>")
    if not_drawn:
        parts.append('<div class="box warn"><b>Figures not drawn:</b> '
                     + esc("; ".join(not_drawn)) + "</div>")
    for note in report.notes:
        parts.append(f'<div class="box warn">{esc(note)}</div>')
    if trial.issues:
        rows = [[esc(i.kind.value), esc(i.source), esc(i.stream or "-"), esc(i.count or ""),
                 esc(f"{i.t_start_s:.3f}") if i.t_start_s is not None else "-",
                 esc(f"{i.duration_s:.3f}") if i.duration_s is not None else "-",
                 f'<span class="wrap">{esc(i.message)}</span>'] for i in trial.issues]
        parts.append(table(["issue", "source", "stream", "samples", "t (s)", "duration (s)",
                            "message"], rows, numeric=(3, 4, 5), table_id="issues"))
    else:
        parts.append('<p class="pass">No data-quality issues reported by the parsers.</p>')
    return "".join(parts)


def _provenance_text(p: Mapping[str, Any]) -> str:
    """One metric's provenance (``metrics --json`` ``provenance[METRIC]``) as plain text."""
    streams = ", ".join(str(x) for x in p.get("streams") or []) or "none recorded"
    parts = [f"streams: {streams}", f"method: {p.get('source') or 'not recorded'}"]
    if p.get("window"):
        win = str(p["window"])
        parts.append("window: " + ("the whole trial (open)" if win == "[-inf, +inf] s"
                                   else win))
    assumptions = [str(a) for a in p.get("assumptions") or []]
    parts.append("assumptions: " + ("; ".join(assumptions) if assumptions else "none"))
    return "\n".join(parts)


def _method_gist(method: str, limit: int = 70) -> str:
    """What a value with no stream of its own is derived from: the method's rule
    (``module.function: RULE`` -> ``RULE``), shortened."""
    rule = method.split(": ", 1)[-1] if ": " in method else method
    rule = rule or "not recorded"
    return rule if len(rule) <= limit else rule[: limit - 3].rstrip() + "..."


def _provenance_cell(p: Mapping[str, Any] | None) -> str:
    """A folded cell: the streams read in the summary, method, window and assumptions inside."""
    if not p:
        return ""
    streams = [str(x) for x in p.get("streams") or []]
    n_assumed = len(p.get("assumptions") or [])
    head = (streams[0] + (f" +{len(streams) - 1}" if len(streams) > 1 else "")
            if streams else "derived: " + _method_gist(str(p.get("source") or "")))
    if n_assumed:
        head += f", {n_assumed} assumption{'s' if n_assumed > 1 else ''}"
    body = "<br>".join(esc(line) for line in _provenance_text(p).split("\n"))
    return (f'<details class="prov"><summary>{esc(head)}</summary>'
            f'<span class="wrap">{body}</span></details>')


def _metric_table(rows: Sequence[MetricRow], table_id: str,
                  provenance: Mapping[str, Any] | None = None) -> str:
    prov = provenance or {}
    body = []
    for r in rows:
        css = "gap" if r.verdict == "known gap" else r.verdict
        verdict = (f'<span class="{esc(css)}">{esc(r.verdict.upper())}</span>'
                   if r.verdict else "")
        p = prov.get(r.name) if not r.is_claim else None
        name = (f'<span title="{esc(_provenance_text(p))}">{esc(r.name)}</span>' if p
                else esc(r.name))
        row = [name, format_value(r.value), esc(r.unit), esc(r.paper), verdict,
               f'<span class="na">{esc(r.note)}</span>' if r.note else ""]
        if provenance is not None:
            row.append(_provenance_cell(p))
        body.append(row)
    header = ["metric", "value", "unit", "paper", "verdict", "note"]
    if provenance is not None:
        header.append("from (streams, method, assumptions)")
    return table(header, body, numeric=(1,), table_id=table_id)


def metrics_section(rows: Sequence[MetricRow],
                    provenance: Mapping[str, Any] | None = None) -> str:
    """The metrics table (name, value, unit, paper value, verdict, note and, given the metrics
    JSON's ``provenance``, where each value came from); the metrics that do not apply to this
    trial folded away with their reasons. The paper claims are in the headline
    (:func:`_headline`), not repeated here."""
    if not rows:
        return '<p class="na">No metrics computed.</p>'
    claims = [r for r in rows if r.is_claim]
    values = [r for r in rows if not r.is_claim and r.value is not None]
    absent = [r for r in rows if not r.is_claim and r.value is None]
    parts = [f'<p class="sub">{len(claims)} paper claims in the headline above.</p>'
             if claims else "", _metric_table(values, "metrics", provenance)]
    if absent:
        parts.append(f"<details><summary>{len(absent)} metrics do not apply to this trial "
                     "(reasons)</summary>" + _metric_table(absent, "metrics-na") + "</details>")
    return "".join(parts)


def _events(trial: Trial) -> str:
    """Every source's events in one table sorted by time (:meth:`Trial.events`)."""
    data = trial.events()
    if data.empty:
        return '<p class="na">No events logged.</p>'
    total = len(data)
    rows: list[list[str]] = []
    for t, kind, level, text, source in data[["t", "kind", "level", "text", "source"]].head(
            MAX_EVENTS).itertuples(index=False):
        cls = "warn" if str(level) in ("warning", "error") else ""
        rows.append([esc(f"{t:.3f}"), esc(source), esc(kind), f'<span class="{cls}">'
                     f"{esc(level)}</span>", f'<span class="wrap">{esc(text)}</span>'])
    note = (f'<p class="na">{total - len(rows)} more events not shown.</p>'
            if total > len(rows) else "")
    return table(["t (s)", "source", "kind", "level", "message"], rows, numeric=(0,),
                 table_id="events") + note


def _vehicle_line(report: TrialReport) -> str:
    """The vehicle and where its parameters came from: the metrics JSON's ``vehicle`` (``from``
    manifest or assumed, and which settings the manifest does not state)."""
    veh = report.trial.meta.vehicle
    values = (f"{veh.mass_kg * 1000:.0f} g, rotors {veh.rotor_channels}, ducts "
              f"{veh.duct_channels}")
    info = report.metrics_json.get("vehicle")
    if not isinstance(info, Mapping):
        return f"{values}; where these come from is unknown (no metrics)"
    if info.get("from") == "manifest":
        assumed = [str(a) for a in info.get("assumed") or []]
        rest = (f"; {len(assumed)} other settings assumed (paper's DuctAM): "
                + ", ".join(assumed) if assumed else "")
        return f"{values}, from manifest{rest}"
    return (f"not stated by the log or a manifest; the metrics that need a vehicle assume "
            f"the paper's DuctAM ({values})")


def _outcome_line(report: TrialReport) -> str:
    """The task outcome (``TrialMetrics.outcome``): done / not done / aborted at T s / unknown,
    with the reason."""
    m = report.metrics
    if m is None:
        return '<p class="outcome na">Task outcome unknown: the metrics failed.</p>'
    o = m.outcome
    if o.aborted:
        when = f" at {o.abort_s:.2f} s" if o.abort_s is not None else ""
        head, cls = f"Aborted{when}", "fail"
    else:
        head, cls = {True: ("Task done", "pass"), False: ("Task not done", "fail"),
                     None: ("Task outcome unknown", "na")}[o.task_done]
    return (f'<p class="outcome" id="outcome"><b class="{cls}">{esc(head)}</b>'
            f'<span class="na"> &middot; {esc(o.reason)}</span></p>')


def _quality_badge(trial: Trial, report: TrialReport) -> str:
    missing = missing_streams(trial)
    issues = len(trial.issues)
    if not missing and not issues and not report.notes:
        return '<span class="badge ok">data: complete</span>'
    bits = []
    if missing:
        bits.append(f"{len(missing)} expected stream{'s' if len(missing) > 1 else ''} missing")
    if issues:
        bits.append(f"{issues} data-quality issue{'s' if issues > 1 else ''}")
    if report.notes:
        bits.append(f"{len(report.notes)} note{'s' if len(report.notes) > 1 else ''}")
    badge = f'<a class="badge warnb" href="#quality">data: {esc(", ".join(bits))}</a>'
    from ductam_logs.reports.metrics_bridge import estimator_lag_flag

    lag = estimator_lag_flag(report.metrics_json)
    if lag is not None:
        badge += (f'<a class="badge warnb" href="#estimator-lag" title="{esc(_lag_text(report))}">'
                  f"clock: estimator lag {lag.lag_s * 1e3:+.0f} ms</a>")
    return badge


def _no_vehicle_line(trial: Trial) -> str:
    """When no stream is the vehicle body: say so and how to choose one (``""`` otherwise)."""
    body = trial.meta.vehicle_body
    if any(s.body == body and s.samples for s in trial.streams):
        return ""
    # bodies of pose topics first, TF frames after them
    posed = sorted({s.body for s in trial.streams if s.samples and s.body
                    and s.kind.value in ("position", "attitude")},
                   key=lambda b: (all(s.topic.rsplit("/", 1)[-1] in ("tf", "tf_static")
                                      for s in trial.streams if s.body == b), b))
    if not posed:
        return (f'<p class="sub warn" id="novehicle">No stream is the vehicle ({esc(body)!s}) '
                "and none has a position or attitude: no vehicle metrics.</p>")
    shown = ", ".join(posed[:8]) + (f", ... ({len(posed)} in all)" if len(posed) > 8 else "")
    return (f'<p class="sub warn" id="novehicle">No stream is the vehicle (body '
            f"{esc(repr(body))}): no vehicle metrics. Bodies with a pose: {esc(shown)}. Choose "
            f"one with --vehicle {esc(posed[0])} (metrics, report, export) or vehicle_body = "
            f'"{esc(posed[0])}" in a trial.toml beside the log (docs/manifest.md).</p>')


def _headline(report: TrialReport) -> str:
    """Task, mode, outcome, the paper claims (measured, paper, verdict), quality, vehicle."""
    trial = report.trial
    meta = trial.meta
    passed, failed = report.verdicts
    gaps = report.known_gaps
    if passed or failed or gaps:
        cls = "fail" if failed else "pass"
        outcome = (f'<span class="{cls}">{passed} paper claim{"s" if passed != 1 else ""} '
                   f"passed, {failed} failed</span>"
                   + (f', <span class="gap">{gaps} known model gap{"s" if gaps != 1 else ""}'
                      "</span>" if gaps else ""))
    else:
        outcome = '<span class="na">no paper claim applies to this trial</span>'
    a, b = trial.time_span()
    span = esc(f"{b - a:.1f} s") if math.isfinite(a) else "n/a"
    body = "" if meta.vehicle_body == "vehicle" else f" (body {meta.vehicle_body!r})"
    facts = (f'{_outcome_line(report)}'
             f'<p class="facts"><span class="badge">task {esc(meta.task.value)}</span>'
             f'<span class="badge {esc(meta.mode.value)}">mode {esc(meta.mode.value)}</span>'
             f'<span class="badge">{span}</span>{_quality_badge(trial, report)} '
             f"&middot; {outcome}</p>"
             f'<p class="sub" id="vehicle">Vehicle{esc(body)}: {esc(_vehicle_line(report))}.</p>'
             + _no_vehicle_line(trial)
             + (f'<p class="sub warn" id="flight">No flight metrics: '
                f'{esc(report.metrics.grounded)}.</p>'
                if report.metrics is not None and report.metrics.grounded else ""))
    claims = [r for r in report.rows if r.is_claim]
    table_html = _metric_table(claims, "claims") if claims else ""
    return f'<div class="headline" id="headline">{facts}{table_html}</div>'


def _metrics(report: TrialReport) -> str:
    prov = report.metrics_json.get("provenance")
    return metrics_section(report.rows, prov if isinstance(prov, Mapping) else {})


def render_trial_html(report: TrialReport, panels: PanelSet | None = None,
                      back_link: str | None = None) -> str:
    """The complete HTML page of one trial (``panels`` built here unless given:
    :func:`~.panels.paper.trial_panels`).

    Order: headline (task, mode, outcome, claims, data quality, vehicle), the figures at full
    width (the paper's figures, then the rest of the interactive analysis panels), then the details
    (metrics, sources and clocks, streams, data quality, events), long sections folded.
    ``back_link``: a relative link shown at the top (the campaign's ``index.html``).
    """
    from ductam_logs.reports.panels.clocks import own_clocks
    from ductam_logs.reports.panels.section import figures_section

    trial = report.trial
    section = figures_section(trial, [(c.start_s, c.end_s) for c in report.contacts],
                              panels=panels, clocks=own_clocks(report.alignment))
    contacts = ""
    if report.contacts:
        contacts = table(["contact", "start (s)", "end (s)", "duration (s)"], [
            [esc(c.label or str(i + 1)), esc(f"{c.start_s:.3f}"), esc(f"{c.end_s:.3f}"),
             esc(f"{c.end_s - c.start_s:.3f}")] for i, c in enumerate(report.contacts)],
            numeric=(1, 2, 3), table_id="contacts")
    back = (f'<p class="sub"><a href="{esc(back_link)}">&larr; campaign index</a></p>'
            if back_link else "")
    events = _events(trial)
    body = (
        f"{back}<h1>{esc(trial.meta.name)}</h1>"
        f'<p class="sub">DuctAM trial report</p>{_headline(report)}'
        f'<h2 id="figures-title">Figures</h2>{section.html}'
        f"<h2>Details</h2>"
        f"<details open><summary>Metrics</summary>{_metrics(report)}{contacts}"
        "</details>"
        f"<details open><summary>Summary</summary>{_summary(trial)}</details>"
        f"<details{' open' if _lag_text(report) else ''}><summary>Sources and clock offsets "
        f"({len(trial.sources)})</summary>"
        f"{_sources(trial)}{_alignment(report)}</details>"
        f"<details><summary>Streams ({len(trial.streams)})</summary>{_streams(trial)}</details>"
        f'<details open id="quality"><summary>Data quality</summary>'
        f"{_warnings(trial, report, ())}</details>"
        f"<details><summary>Events</summary>{events}</details>"
        f"{_parameters(trial)}"
    )
    return page(f"{trial.meta.name} - DuctAM report", body, section.scripts,
                data_blocks=(section.data_block,) if section.data_block else ())


def write_trial_html(report: TrialReport, out_dir: Path, file_name: str | None = None,
                     back_link: str | None = None, panels: PanelSet | None = None) -> Path:
    """Write the report of one trial into ``out_dir`` (atomically); returns its path.
    ``panels``: the trial's panels when already built (the pipeline builds them once for the
    page and the ``.rrd``)."""
    path = inside(out_dir, file_name or html_file_name(report.trial.meta.name))
    return write_text_atomic(path, render_trial_html(report, panels, back_link=back_link))
