"""The one place the reports layer calls the metrics layer (metrics -> reports, never back).

:func:`assemble` computes the metrics of a trial (the metrics layer aligns the sources' clocks
and hands back the aligned trial, so that every plot shows one clock), checks the paper claims
that apply to the trial and turns it all into a :class:`~ductam_logs.reports.content.TrialReport`
whose rows the metric catalog (:mod:`ductam_logs.metrics.catalog`) names, labels and groups.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ductam_logs.errors import DuctamError
from ductam_logs.metrics import catalog
from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.check import ClaimResult, Observation, evaluate_claims
from ductam_logs.metrics.check import observations_from_metrics as _observations
from ductam_logs.metrics.claims import ClaimKind, load_claims
from ductam_logs.metrics.summary import TrialMetrics, compute_metrics
from ductam_logs.model.trial import Trial
from ductam_logs.reports.content import MetricRow, TrialReport
from ductam_logs.reports.figures import Interval

__all__ = [
    "AlignmentRow",
    "EstimatorLagFlag",
    "TrialLabels",
    "alignment_rows",
    "annotate_metric_rows",
    "assemble",
    "claim_rows_from_results",
    "estimator_lag_flag",
    "labels_for",
    "metric_rows",
    "observations_for",
]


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


@dataclass(frozen=True)
class EstimatorLagFlag:
    """A flagged estimator lag (metrics JSON ``alignment.estimator_lag``): the flight log's
    position lags its IMU by ``lag_s`` (s) on ``source``'s clock, beyond ``threshold_s`` (s);
    the clock alignment absorbed it, so tracking errors read low."""

    source: str
    lag_s: float
    threshold_s: float


def estimator_lag_flag(doc: Mapping[str, Any]) -> EstimatorLagFlag | None:
    """The estimator-lag check of a metrics JSON dict when it is flagged, else None."""
    al = doc.get("alignment")
    lag = al.get("estimator_lag") if isinstance(al, Mapping) else None
    if not isinstance(lag, Mapping) or lag.get("flagged") is not True:
        return None
    value, limit = lag.get("lag_s"), lag.get("threshold_s")
    if not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return EstimatorLagFlag(str(lag.get("source") or "mocap"), float(value),
                            float(limit) if isinstance(limit, int | float) else float("nan"))


def metric_rows(doc: Mapping[str, Any]) -> list[MetricRow]:
    """The scalar metrics of the catalog as rows, from a metrics JSON dict, in catalog order;
    null values carry their reason."""
    rows = []
    for d in catalog.scalars():
        value = catalog.scalar(doc, d.name)
        unit = "" if d.kind is catalog.Kind.TEXT else d.unit
        note = catalog.reason(doc, d.name) if value is None else ""
        rows.append(MetricRow(d.name, value, unit, note=note, label=d.label,
                              group=d.group.value))
    return rows


@dataclass(frozen=True)
class TrialLabels:
    """What the paper check needs to know about a trial besides its metrics.

    Attributes:
        scenario: the task (``figure8``, ``force-rig``, ``cart``, ...).
        mode: ``duct`` / ``quad`` / ``mixed`` / ``unknown``.
        variant: the force rig (``scale`` / ``stand``) for rig trials, else None.
        seed: the simulator seed (``TrialMeta.seed``, from trial.toml), None for a real trial.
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
    extra = dict(trial.meta.extra)
    variant = extra.get("variant") or extra.get("rig")
    setup = []
    for key, value in extra.items():
        try:
            setup.append((key, float(value)))
        except ValueError:
            continue
    return TrialLabels(trial.meta.task.value, trial.meta.mode.value, variant,
                       trial.meta.seed, tuple(setup))


def observations_for(values: Mapping[str, Any], labels: TrialLabels, trial_name: str,
                     setup: Mapping[str, float] | None = None) -> list[Observation]:
    """The metrics layer's check observations of one trial (one per rig for rig trials)."""
    return list(_observations(
        values, labels.scenario, labels.mode, seed=labels.seed,
        setup={**dict(labels.setup), **dict(setup or {})}, trial=trial_name,
        variant=labels.variant))


def _verdict(result: ClaimResult) -> str:
    """``pass`` / ``fail`` / ``known gap`` (a failure claims.toml's ``model_gap`` records, on
    a simulated trial) / ``""`` (not evaluated)."""
    if result.known_gap:
        return "known gap"
    return {True: "pass", False: "fail", None: ""}[result.passed]


def claim_rows_from_results(results: Sequence[ClaimResult]) -> list[MetricRow]:
    """Rows of the paper-claims table from the metrics layer's ``ClaimResult`` objects."""
    rows = []
    for r in results:
        c = r.claim
        tolerance = "" if c.kind.value == "exact" else c.tolerance.describe(c.value)
        note = f"claim {c.id}" + (f", tolerance {tolerance}" if tolerance else "")
        if r.passed is not True and r.detail:
            note += f"; {r.detail}"
        measured = r.measured if r.measured is None or math.isfinite(r.measured) else None
        if r.known_gap:
            note += f"; known model gap: {c.model_gap}"
        rows.append(MetricRow(c.quantity, measured, c.unit, f"{c.value:g} {c.unit}".strip(),
                              _verdict(r), note, is_claim=True))
    return rows


def annotate_metric_rows(rows: Sequence[MetricRow],
                         results: Sequence[ClaimResult]) -> list[MetricRow]:
    """Metric rows with the paper's value (in the metric's own unit) and the claim's verdict
    beside each metric a reproduced claim is measured on."""
    by_metric: dict[str, ClaimResult] = {}
    for r in results:
        metric = str(r.claim.metric or "")
        if metric and ":" not in metric and r.claim.factor and metric not in by_metric:
            by_metric[metric] = r
    out = []
    for row in rows:
        hit = by_metric.get(row.name)
        if hit is None:
            out.append(row)
            continue
        paper = hit.claim.value / hit.claim.factor
        out.append(replace(row, paper=f"{paper:g} {row.unit}".strip(),
                           verdict=_verdict(hit),
                           note=row.note or f"claim {hit.claim.id}"))
    return out


def _claim_results(trial: Trial, doc: Mapping[str, Any]) -> list[ClaimResult]:
    """The reproduced claims of this trial's scenario and mode, evaluated on it alone."""
    lab = labels_for(trial)
    obs = observations_for(doc, lab, trial.meta.name)
    variants = {o.variant for o in obs}
    claims = [c for c in load_claims() if c.kind is ClaimKind.REPRODUCED
              and c.scenario == lab.scenario and c.mode == lab.mode
              and (c.variant is None or c.variant in variants)
              and not str(c.metric or "").startswith("derived:")]
    if not claims:
        return []
    return [r for r in evaluate_claims(obs, claims).results if r.runs or r.passed is not None]


def _contacts(metrics: TrialMetrics) -> tuple[Interval, ...]:
    if isinstance(metrics.contacts, NotApplicable):
        return ()
    return tuple(Interval(float(c.start_s), float(c.end_s), "")
                 for c in metrics.contacts.contacts)


def assemble(trial: Trial) -> TrialReport:
    """Metrics and claim verdicts of ``trial`` as a report; never raises for bad data (a
    metrics failure becomes a note and an empty metrics table)."""
    try:
        metrics = compute_metrics(trial)
    except DuctamError as err:
        return TrialReport(trial, notes=(f"metrics failed: {err}",))
    doc = metrics.to_json_dict()
    results = _claim_results(metrics.aligned, doc)
    rows = claim_rows_from_results(results) + annotate_metric_rows(metric_rows(doc), results)
    notes = tuple(metrics.notes)
    if metrics.alignment.reason:
        notes += (f"time alignment: {metrics.alignment.reason}",)
    return TrialReport(metrics.aligned, rows=tuple(rows), contacts=_contacts(metrics),
                       notes=notes, metrics_json=doc, metrics=metrics)
