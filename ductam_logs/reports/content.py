"""What a report shows, independent of how it is drawn: metric rows, contacts, missing parts.

:func:`assemble` runs the metrics layer (and the paper check for the trial's claims) on a trial
and turns the results into :class:`TrialReport`, which the HTML, comparison, Rerun and campaign
writers all read. When the metrics layer fails on a trial the report still renders and says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Task, Trial
from ductam_logs.reports.figures import Interval

__all__ = [
    "EXPECTED_STREAMS",
    "MetricRow",
    "TrialReport",
    "assemble",
    "contacts_from_metrics",
    "missing_streams",
    "unit_of",
]

#: Streams each task's report needs for its figures and metrics.
EXPECTED_STREAMS: Mapping[Task, tuple[StreamKind, ...]] = {
    Task.FIGURE8: (StreamKind.POSITION, StreamKind.ATTITUDE, StreamKind.REFERENCE, StreamKind.RPM),
    Task.FORCE_RIG: (StreamKind.FORCE, StreamKind.ATTITUDE, StreamKind.RPM),
    Task.CART: (StreamKind.POSITION, StreamKind.ATTITUDE, StreamKind.RPM),
    Task.DOOR: (StreamKind.POSITION, StreamKind.ATTITUDE, StreamKind.RPM),
    Task.DRAWER: (StreamKind.POSITION, StreamKind.ATTITUDE, StreamKind.RPM),
    Task.CRATE: (StreamKind.POSITION, StreamKind.ATTITUDE, StreamKind.RPM),
    Task.UNKNOWN: (StreamKind.POSITION, StreamKind.ATTITUDE),
}

_UNITS = (
    ("_m_s", "m/s"), ("_deg_s", "deg/s"), ("_m", "m"), ("_cm", "cm"), ("_deg", "deg"),
    ("_rad", "rad"), ("_s", "s"), ("_g", "g-f"), ("_n", "N"), ("_rpm", "rpm"), ("_pct", "%"),
    ("_percent", "%"), ("_kg", "kg"), ("_hz", "Hz"), ("rpm_mean", "rpm"), ("rpm_peak", "rpm"),
)


def unit_of(name: str) -> str:
    """The unit a metric name's suffix states (``tracking_rmse_xy_m`` -> ``m``), or ``""``."""
    low = name.lower()
    for suffix, unit in _UNITS:
        if low.endswith(suffix):
            return unit
    return ""


@dataclass(frozen=True)
class MetricRow:
    """One line of the metrics table.

    Attributes:
        name: metric name as in the metrics JSON (``mean_abs_pitch_deg``).
        value: the measured value (float), a short text, or None when it does not apply.
        unit: unit of ``value`` (from the name's suffix).
        paper: the paper's value with unit where a claim applies (``"0.69 deg"``), else ``""``.
        verdict: ``"pass"`` / ``"fail"`` for a checked claim, ``""`` otherwise.
        note: why the value is missing, or the claim and its tolerance.
        is_claim: a row of the paper-claims table (else a metric, which may still show the
            paper's value and the verdict of the claim on it).
    """

    name: str
    value: float | str | None
    unit: str = ""
    paper: str = ""
    verdict: str = ""
    note: str = ""
    is_claim: bool = False


@dataclass(frozen=True, eq=False)
class TrialReport:
    """A trial and everything its report shows besides the raw streams.

    Attributes:
        trial: the trial as reported (after the metrics layer's time alignment when it ran).
        rows: the metrics table.
        contacts: contact intervals (trial clock, s) to shade on the plots.
        notes: sentences about what could not be computed (metrics failed, claims unknown).
        metrics_json: the metrics layer's JSON dict of the trial (for CSV/Parquet/index), or {}.
    """

    trial: Trial
    rows: tuple[MetricRow, ...] = ()
    contacts: tuple[Interval, ...] = ()
    notes: tuple[str, ...] = ()
    metrics_json: Mapping[str, Any] = field(default_factory=dict)

    @property
    def verdicts(self) -> tuple[int, int]:
        """(passed, failed) counts of the claims checked on this trial."""
        claims = [r for r in self.rows if r.is_claim]
        return (sum(r.verdict == "pass" for r in claims),
                sum(r.verdict == "fail" for r in claims))


def missing_streams(trial: Trial) -> tuple[StreamKind, ...]:
    """Streams the trial's task needs that are absent or hold no finite sample."""
    out = []
    for kind in EXPECTED_STREAMS.get(trial.meta.task, EXPECTED_STREAMS[Task.UNKNOWN]):
        frame = trial.frame(kind)
        if frame is None or frame.empty or not frame.drop(columns="t").notna().to_numpy().any():
            out.append(kind)
    return tuple(out)


def contacts_from_metrics(metrics: Mapping[str, Any]) -> tuple[Interval, ...]:
    """Contact intervals from the metrics JSON's ``contacts`` list (``start_s``, ``end_s``)."""
    out = []
    items = metrics.get("contacts") or []
    if isinstance(items, Sequence) and not isinstance(items, str):
        for item in items:
            if isinstance(item, Mapping):
                a, b = item.get("start_s"), item.get("end_s")
                if isinstance(a, int | float) and isinstance(b, int | float):
                    out.append(Interval(float(a), float(b), str(item.get("body", ""))))
    return tuple(out)


def assemble(trial: Trial) -> TrialReport:
    """Run the metrics layer on ``trial`` and build its :class:`TrialReport`.

    Never raises for bad data: a metrics failure becomes a note and an empty metrics table.
    """
    from ductam_logs.reports import metrics_bridge

    return metrics_bridge.report_for(trial)
