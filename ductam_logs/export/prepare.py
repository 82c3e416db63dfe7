"""What every exporter starts from: the trial on one clock and the streams it shows as poses.

The sources' clocks are aligned as the ``metrics`` command does it
(:func:`~ductam_logs.metrics.alignment.align_trial`), so an exported mocap pose and the flight
log's setpoint carry the same time for the same instant. The vehicle's pose stream is chosen as
the tracking metric chooses it (:class:`~ductam_logs.metrics.base.PositionPreference`), and the
reference as well, so that a tool reading the exports (evo) compares what the tool compared.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from ductam_logs.export.base import ExportOptions
from ductam_logs.metrics.alignment import align_trial
from ductam_logs.metrics.base import NotApplicable, SourceRole, select_stream
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = ["ClockShift", "PreparedTrial", "prepare"]

_ROLES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "auto": (SourceRole.MOCAP.value, SourceRole.FLIGHT_LOG.value, SourceRole.ONBOARD.value, "*"),
    "mocap": (SourceRole.MOCAP.value,),
    "flight_log": (SourceRole.FLIGHT_LOG.value,),
    "onboard": (SourceRole.ONBOARD.value,),
})
_REFERENCE_ROLES = (SourceRole.FLIGHT_LOG.value, SourceRole.ONBOARD.value, "*")


@dataclass(frozen=True)
class ClockShift:
    """The clock offset applied to one source by the alignment (s; 0 when not applied)."""

    source: str
    offset_s: float
    applied: bool
    reason: str


@dataclass(frozen=True, eq=False)
class PreparedTrial:
    """The trial on one clock, and which streams are its poses.

    Attributes:
        trial: the (aligned) trial.
        shifts: what the alignment did per source (empty when switched off).
        poses: per body with a position stream, the position stream shown as its pose.
        reference: the reference (setpoint) stream, or None.
        warnings: one line per thing the exporters should say.
    """

    trial: Trial
    shifts: tuple[ClockShift, ...]
    poses: tuple[Stream, ...]
    reference: Stream | None
    warnings: tuple[str, ...] = ()

    def pose_of(self, body: str) -> Stream | None:
        return next((s for s in self.poses if s.body == body), None)


def _vehicle_position(trial: Trial, options: ExportOptions, shifts: tuple[ClockShift, ...],
                      reference_source: str | None) -> tuple[Stream | None, list[str]]:
    notes: list[str] = []
    chosen = select_stream(trial, StreamKind.POSITION, _ROLES[options.position])
    if isinstance(chosen, NotApplicable):
        if options.position != "auto":
            notes.append(f"no {options.position} vehicle position: {chosen.reason}")
        return None, notes
    shift = next((s for s in shifts if s.source == chosen.source), None)
    if (options.position == "auto" and shift is not None and not shift.applied
            and chosen.source != reference_source):
        fallback = select_stream(trial, StreamKind.POSITION, (SourceRole.FLIGHT_LOG.value,))
        if not isinstance(fallback, NotApplicable):
            notes.append(f"vehicle pose from the flight log: {chosen.source} could not be "
                         f"aligned ({shift.reason})")
            return fallback, notes
    return chosen, notes


def prepare(trial: Trial, options: ExportOptions) -> PreparedTrial:
    """Align ``trial`` (unless switched off) and choose its pose and reference streams."""
    warnings: list[str] = []
    shifts: tuple[ClockShift, ...] = ()
    reference_source: str | None = None
    if options.align:
        aligned = align_trial(trial)
        trial = aligned.trial
        reference_source = aligned.report.reference_source
        shifts = tuple(ClockShift(s.source, float(s.offset_s or 0.0) if s.applied else 0.0,
                                  s.applied, s.reason or "") for s in aligned.report.sources)
        warnings.extend(f"{trial.meta.name}: clock of {s.source} not aligned ({s.reason})"
                        for s in shifts if not s.applied and s.reason)
    vehicle, notes = _vehicle_position(trial, options, shifts, reference_source)
    warnings.extend(f"{trial.meta.name}: {n}" for n in notes)
    poses: list[Stream] = [] if vehicle is None else [vehicle]
    for body in trial.bodies(StreamKind.POSITION):
        if body == trial.meta.vehicle_body:
            continue
        s = select_stream(trial, StreamKind.POSITION, _ROLES["auto"], body=body)
        if not isinstance(s, NotApplicable):
            poses.append(s)
    ref = select_stream(trial, StreamKind.REFERENCE, _REFERENCE_ROLES)
    return PreparedTrial(trial, shifts, tuple(poses),
                         None if isinstance(ref, NotApplicable) else ref, tuple(warnings))
