"""The one place the reports layer calls the metrics layer (metrics -> reports, never back).

:func:`report_for` aligns the trial's sources (so that every plot shows one clock), computes the
metrics on the aligned trial, checks the paper claims that apply to the trial (when the claims
module is available) and turns it all into a :class:`~ductam_logs.reports.content.TrialReport`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ductam_logs.errors import DuctamError
from ductam_logs.model.trial import Trial
from ductam_logs.reports.content import MetricRow, TrialReport, contacts_from_metrics, unit_of

__all__ = ["AlignmentRow", "alignment_rows", "metric_rows", "report_for"]

#: JSON entries shown in their own tables (or not at all), not as metric rows.
_NOT_ROWS = {"alignment", "null_reasons", "notes", "contacts", "contacts_force_sensor",
             "contacts_estimate", "contacts_object", "tracking_laps", "fans", "rigs",
             "mode_segments"}


@dataclass(frozen=True)
class AlignmentRow:
    """One source's clock alignment: estimated offset (s), correlation peak, applied or why not."""

    source: str
    role: str
    offset_s: float | None
    peak: float | None
    applied: bool
    reason: str


def alignment_rows(doc: Mapping[str, Any]) -> list[AlignmentRow]:
    """The per-source alignment entries of a metrics JSON dict."""
    al = doc.get("alignment")
    if not isinstance(al, Mapping):
        return []
    out = []
    for s in al.get("sources") or []:
        if isinstance(s, Mapping):
            off, peak = s.get("offset_s"), s.get("peak")
            out.append(AlignmentRow(str(s.get("source", "")), str(s.get("role", "")),
                                    float(off) if isinstance(off, int | float) else None,
                                    float(peak) if isinstance(peak, int | float) else None,
                                    bool(s.get("applied")), str(s.get("reason") or "")))
    return out


def metric_rows(doc: Mapping[str, Any]) -> list[MetricRow]:
    """Scalar metrics of a metrics JSON dict as rows; null values carry their reason."""
    reasons = doc.get("null_reasons") or {}
    rows = []
    for name, value in doc.items():
        if name in _NOT_ROWS or isinstance(value, Mapping | list | tuple):
            continue
        if value is None:
            rows.append(MetricRow(name, None, unit_of(name), note=str(reasons.get(name, ""))))
        elif isinstance(value, bool):
            rows.append(MetricRow(name, "yes" if value else "no"))
        elif isinstance(value, int | float):
            v = float(value)
            rows.append(MetricRow(name, v if math.isfinite(v) else None, unit_of(name)))
        else:
            rows.append(MetricRow(name, str(value)))
    return rows


def _claim_rows(trial: Trial, metrics: Any, rows: Sequence[MetricRow]) -> list[MetricRow]:
    """Rows with the paper's value and verdict where a claim applies (claims module optional)."""
    try:
        from ductam_logs.metrics import claims as claims_mod  # type: ignore[attr-defined,unused-ignore]
    except ImportError:
        return list(rows)
    evaluate = getattr(claims_mod, "evaluate_trial", None)
    if evaluate is None:
        return list(rows)
    try:
        results = evaluate(trial, metrics)
    except DuctamError:
        return list(rows)
    by_metric: dict[str, list[Any]] = {}
    extra: list[MetricRow] = []
    for res in results:
        name = str(getattr(res, "metric", "") or "")
        by_metric.setdefault(name, []).append(res)
    out = []
    for row in rows:
        found = by_metric.pop(row.name, [])
        if not found:
            out.append(row)
            continue
        for res in found:
            out.append(replace(row, paper=_paper_text(res), verdict=_verdict(res),
                               note=_claim_note(res)))
    for leftover in by_metric.values():
        for res in leftover:
            measured = getattr(res, "measured", None)
            extra.append(MetricRow(str(getattr(res, "id", "claim")),
                                   float(measured) if isinstance(measured, int | float) else None,
                                   str(getattr(res, "unit", "")), _paper_text(res),
                                   _verdict(res), _claim_note(res)))
    return out + extra


def _paper_text(res: Any) -> str:
    paper = getattr(res, "paper", None)
    unit = str(getattr(res, "unit", "") or "")
    if isinstance(paper, int | float):
        return f"{paper:g} {unit}".strip()
    return "" if paper is None else str(paper)


def _verdict(res: Any) -> str:
    ok = getattr(res, "passed", getattr(res, "pass_", None))
    if ok is None:
        return ""
    return "pass" if ok else "fail"


def _claim_note(res: Any) -> str:
    cid = str(getattr(res, "id", "") or "")
    tol = str(getattr(res, "tolerance", "") or "")
    return ", ".join(x for x in (f"claim {cid}" if cid else "", tol) if x)


def report_for(trial: Trial) -> TrialReport:
    """Metrics and claim verdicts of ``trial`` as a report; failures become notes."""
    try:
        from ductam_logs.metrics.alignment import align_trial
        from ductam_logs.metrics.summary import MetricOptions, compute_metrics
    except ImportError as err:
        return TrialReport(trial, notes=(f"metrics layer not available: {err}",))
    try:
        aligned = align_trial(trial)
        metrics = replace(compute_metrics(aligned.trial, options=MetricOptions(align=False)),
                          alignment=aligned.report)
        doc: dict[str, Any] = metrics.to_json_dict()
    except DuctamError as err:
        return TrialReport(trial, notes=(f"metrics failed: {err}",))
    rows = _claim_rows(aligned.trial, metrics, metric_rows(doc))
    notes = tuple(str(n) for n in doc.get("notes") or ())
    if aligned.report.reason:
        notes += (f"time alignment: {aligned.report.reason}",)
    return TrialReport(aligned.trial, rows=tuple(rows), contacts=contacts_from_metrics(doc),
                       notes=notes, metrics_json=doc)
