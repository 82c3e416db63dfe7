"""What a report shows, independent of how it is drawn: metric rows, contacts, missing parts.

:class:`TrialReport` is what the HTML, comparison, Rerun and campaign writers all read;
:func:`ductam_logs.reports.metrics_bridge.assemble` makes it (metrics, paper check, rows). When
the metrics layer fails on a trial the report still renders and says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ductam_logs.metrics.alignment import AlignmentReport
from ductam_logs.metrics.summary import TrialMetrics
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Task, Trial
from ductam_logs.reports.figures import Interval

__all__ = [
    "EXPECTED_STREAMS",
    "MetricRow",
    "TrialReport",
    "missing_streams",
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

@dataclass(frozen=True)
class MetricRow:
    """One line of the metrics table.

    Attributes:
        name: metric name as in the metric catalog (``mean_abs_pitch_deg``); a claim row: the
            claim's quantity.
        value: the measured value (float), a short text, or None when it does not apply.
        unit: unit of ``value`` (the catalog's; the claim's for a claim row).
        paper: the paper's value with unit where a claim applies (``"0.69 deg"``), else ``""``.
        verdict: ``"pass"`` / ``"fail"`` for a checked claim, ``"known gap"`` for a failure
            claims.toml's ``model_gap`` records (simulated trials), ``""`` otherwise.
        note: why the value is missing, or the claim and its tolerance.
        is_claim: a row of the paper-claims table (else a metric, which may still show the
            paper's value and the verdict of the claim on it).
        label / group: the catalog's label and group of the metric (``""`` for claim rows).
    """

    name: str
    value: float | str | None
    unit: str = ""
    paper: str = ""
    verdict: str = ""
    note: str = ""
    is_claim: bool = False
    label: str = ""
    group: str = ""


@dataclass(frozen=True, eq=False)
class TrialReport:
    """A trial and everything its report shows besides the raw streams.

    Attributes:
        trial: the trial as reported (after the metrics layer's time alignment when it ran).
        rows: the metrics table.
        contacts: contact intervals (trial clock, s) to shade on the plots.
        notes: sentences about what could not be computed (metrics failed, claims unknown).
        metrics_json: the metrics JSON of the trial (:func:`~ductam_logs.metrics.catalog.
            metrics_json`; for CSV/Parquet/index and the paper check), or {}.
        metrics: the typed results (None when the metrics layer failed on the trial).
    """

    trial: Trial
    rows: tuple[MetricRow, ...] = ()
    contacts: tuple[Interval, ...] = ()
    notes: tuple[str, ...] = ()
    metrics_json: Mapping[str, Any] = field(default_factory=dict)
    metrics: TrialMetrics | None = None

    @property
    def alignment(self) -> AlignmentReport | None:
        """How the sources' clocks were aligned onto the flight log (None without metrics)."""
        return self.metrics.alignment if self.metrics is not None else None

    @property
    def verdicts(self) -> tuple[int, int]:
        """(passed, failed) counts of the claims checked on this trial."""
        claims = [r for r in self.rows if r.is_claim]
        return (sum(r.verdict == "pass" for r in claims),
                sum(r.verdict == "fail" for r in claims))

    @property
    def known_gaps(self) -> int:
        """Claims on this trial that failed as their ``model_gap`` records (not counted as
        failed by :attr:`verdicts`)."""
        return sum(r.verdict == "known gap" for r in self.rows if r.is_claim)


def missing_streams(trial: Trial) -> tuple[StreamKind, ...]:
    """Streams the trial's task needs that are absent or hold no finite sample."""
    out = []
    for kind in EXPECTED_STREAMS.get(trial.meta.task, EXPECTED_STREAMS[Task.UNKNOWN]):
        frame = trial.frame(kind)
        if frame is None or frame.empty or not frame.drop(columns="t").notna().to_numpy().any():
            out.append(kind)
    return tuple(out)
