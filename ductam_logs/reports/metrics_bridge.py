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

__all__ = [
    "AlignmentRow",
    "TrialLabels",
    "alignment_rows",
    "annotate_metric_rows",
    "claim_rows_from_results",
    "labels_for",
    "metric_rows",
    "observations_for",
    "report_for",
]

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


@dataclass(frozen=True)
class TrialLabels:
    """What the paper check needs to know about a trial besides its metrics.

    Attributes:
        scenario: the task (``figure8``, ``force-rig``, ``cart``, ...).
        mode: ``duct`` / ``quad`` / ``mixed`` / ``unknown``.
        variant: the force rig (``scale`` / ``stand``) for rig trials, else None.
        seed: the simulator seed (from a ``-sN`` name suffix), None for a real trial.
        setup: set-up values from the manifest's extra fields (e.g. ``payload_kg``).
    """

    scenario: str
    mode: str
    variant: str | None = None
    seed: int | None = None
    setup: tuple[tuple[str, float], ...] = ()


def labels_for(trial: Trial) -> TrialLabels:
    """Scenario, mode, rig variant, seed and set-up values of a trial (for the paper check).

    The variant and set-up values come from the manifest's extra fields (``variant``,
    ``payload_kg``, ...) when given; otherwise the metrics layer labels rigs by their source.
    """
    import re

    extra = dict(trial.meta.extra)
    variant = extra.get("variant") or extra.get("rig")
    m = re.search(r"-s(\d+)$", trial.meta.name) or re.search(r"seed (\d+)", trial.meta.notes)
    setup = []
    for key, value in extra.items():
        try:
            setup.append((key, float(value)))
        except ValueError:
            continue
    return TrialLabels(trial.meta.task.value, trial.meta.mode.value, variant,
                       int(m.group(1)) if m else None, tuple(setup))


def observations_for(values: Mapping[str, Any], labels: TrialLabels, trial_name: str,
                     setup: Mapping[str, float] | None = None) -> list[Any]:
    """The metrics layer's check observations of one trial (one per rig for rig trials)."""
    from ductam_logs.metrics.check import observations_from_metrics

    return list(observations_from_metrics(
        values, labels.scenario, labels.mode, seed=labels.seed,
        setup={**dict(labels.setup), **dict(setup or {})}, trial=trial_name,
        variant=labels.variant))


def claim_rows_from_results(results: Sequence[Any]) -> list[MetricRow]:
    """Rows of the paper-claims table from the metrics layer's ``ClaimResult`` objects."""
    rows = []
    for r in results:
        c = r.claim
        tolerance = "" if c.kind.value == "exact" else c.tolerance.describe(c.value)
        note = f"claim {c.id}" + (f", tolerance {tolerance}" if tolerance else "")
        if r.passed is not True and r.detail:
            note += f"; {r.detail}"
        measured = r.measured if r.measured is None or math.isfinite(r.measured) else None
        rows.append(MetricRow(c.quantity, measured, c.unit, f"{c.value:g} {c.unit}".strip(),
                              {True: "pass", False: "fail", None: ""}[r.passed], note,
                              is_claim=True))
    return rows


def annotate_metric_rows(rows: Sequence[MetricRow], results: Sequence[Any]) -> list[MetricRow]:
    """Metric rows with the paper's value (in the metric's own unit) and the claim's verdict
    beside each metric a reproduced claim is measured on."""
    by_metric: dict[str, Any] = {}
    for r in results:
        metric = str(r.claim.metric or "")
        if metric and ":" not in metric and r.claim.factor and metric not in by_metric:
            by_metric[metric] = r
    out = []
    for row in rows:
        r = by_metric.get(row.name)
        if r is None:
            out.append(row)
            continue
        paper = r.claim.value / r.claim.factor
        out.append(replace(row, paper=f"{paper:g} {row.unit}".strip(),
                           verdict={True: "pass", False: "fail", None: ""}[r.passed],
                           note=row.note or f"claim {r.claim.id}"))
    return out


def _claim_results(trial: Trial, doc: Mapping[str, Any]) -> tuple[list[Any], str]:
    """The reproduced claims of this trial's scenario and mode, evaluated on it alone."""
    try:
        from ductam_logs.metrics.check import evaluate_claims
        from ductam_logs.metrics.claims import ClaimKind, load_claims
    except ImportError:
        return [], "paper claims not available"
    lab = labels_for(trial)
    obs = observations_for(doc, lab, trial.meta.name)
    variants = {o.variant for o in obs}
    claims = [c for c in load_claims() if c.kind is ClaimKind.REPRODUCED
              and c.scenario == lab.scenario and c.mode == lab.mode
              and (c.variant is None or c.variant in variants)
              and not str(c.metric or "").startswith("derived:")]
    if not claims:
        return [], ""
    return [r for r in evaluate_claims(obs, claims).results if r.runs or r.passed is not None], ""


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
    results, why = _claim_results(aligned.trial, doc)
    rows = claim_rows_from_results(results) + annotate_metric_rows(metric_rows(doc), results)
    notes = tuple(str(n) for n in doc.get("notes") or ()) + ((why,) if why else ())
    if aligned.report.reason:
        notes += (f"time alignment: {aligned.report.reason}",)
    return TrialReport(aligned.trial, rows=tuple(rows), contacts=contacts_from_metrics(doc),
                       notes=notes, metrics_json=doc)
