"""The one place the reports layer calls the metrics layer (metrics -> reports, never back).

It computes a trial's metrics and the verdicts of the paper claims that apply to it, and turns
them into a :class:`~ductam_logs.reports.content.TrialReport`.
"""

from __future__ import annotations

from typing import Any

from ductam_logs.errors import DuctamError
from ductam_logs.model.trial import Trial
from ductam_logs.reports.content import (
    TrialReport,
    contacts_from_metrics,
    rows_from_metrics,
)

__all__ = ["report_for"]


def report_for(trial: Trial) -> TrialReport:
    """Metrics and claim verdicts of ``trial`` as a report; failures become notes."""
    try:
        from ductam_logs.metrics import summary  # type: ignore[attr-defined,unused-ignore]
    except ImportError as err:
        return TrialReport(trial, notes=(f"metrics layer not available: {err}",))
    try:
        result = summary.compute_metrics(trial)
        doc: dict[str, Any] = result.to_json_dict()
    except DuctamError as err:
        return TrialReport(trial, notes=(f"metrics failed: {err}",))
    metrics = doc.get("metrics", doc)
    return TrialReport(trial, rows=tuple(rows_from_metrics(metrics)),
                       contacts=contacts_from_metrics(metrics), metrics_json=doc)
