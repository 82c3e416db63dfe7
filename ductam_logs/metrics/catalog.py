"""The metric catalog: one :class:`MetricDef` per entry of a trial's metrics.

:class:`~ductam_logs.metrics.summary.TrialMetrics` (the typed results) and this catalog are the
whole contract above the metrics layer. Everything that names, labels, formats or serialises a
metric reads it here: the metrics JSON (:func:`metrics_json`, ``"schema": "ductam-metrics/2"``
at the top of ``ductam-report metrics --json``), the report rows, the campaign's index columns
and CSV / Parquet columns (:func:`table_row`), the CLI table, the paper check's look-ups
(:func:`number`) and the validation of ``claims.toml``. ``docs/metrics.md`` lists the catalog
(a test fails when they drift).

A metric that does not apply to a trial is ``null`` in JSON with its reason in
``null_reasons[name]``; the getters return :class:`~ductam_logs.metrics.base.NotApplicable`
for it, and a result that does not apply makes every metric of its group not apply.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import Any, Protocol, TypeVar

import numpy as np

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.alignment import AlignmentReport
from ductam_logs.metrics.attitude import AttitudeResult
from ductam_logs.metrics.base import NotApplicable, Window
from ductam_logs.metrics.contact import ContactResult
from ductam_logs.metrics.contact_force import ContactForces
from ductam_logs.metrics.force_rig import RigForces
from ductam_logs.metrics.modes import ModeSegmentation
from ductam_logs.metrics.outcomes import ObjectMotion, Outcomes, ReleaseStability
from ductam_logs.metrics.provenance import Provenance, vehicle_assumptions, vehicle_json
from ductam_logs.metrics.rpm import RpmProfiles
from ductam_logs.metrics.task import TaskOutcome
from ductam_logs.metrics.tracking import TrackingResult
from ductam_logs.model.trial import Mode, Trial

__all__ = [
    "CATALOG",
    "GROUP_INPUT",
    "SCHEMA",
    "Group",
    "Kind",
    "MetricDef",
    "MetricSource",
    "View",
    "by_name",
    "markdown",
    "metric",
    "metrics_json",
    "number",
    "provenance_json",
    "reason",
    "scalar",
    "scalars",
    "table_row",
    "viewed",
]

#: Schema id of the metrics JSON (a breaking change of the names or shapes bumps it).
SCHEMA = "ductam-metrics/2"


class Kind(StrEnum):
    """The JSON shape of a metric's value."""

    NUMBER = "number"        #: a float in ``unit``
    COUNT = "count"          #: an integer
    TEXT = "text"            #: a short string
    RECORDS = "records"      #: a list of objects (contacts, laps, fans, rigs, segments)
    OBJECT = "object"        #: one object (the alignment report)
    TEXTS = "texts"          #: a list of sentences (notes)

    @property
    def scalar(self) -> bool:
        return self in (Kind.NUMBER, Kind.COUNT, Kind.TEXT)


class Group(StrEnum):
    """Which part of the metrics a metric belongs to (report grouping)."""

    WINDOW = "window"
    ALIGNMENT = "alignment"
    TRACKING = "tracking"
    ATTITUDE = "attitude"
    MODES = "modes"
    CONTACTS = "contacts"
    OUTCOMES = "outcomes"
    RPM = "rpm"
    RIG = "force rig"
    TRIAL = "trial"


class View(StrEnum):
    """Summaries that show a metric besides the full tables."""

    CLI = "cli"              #: the text output of ``ductam-report metrics``
    INDEX = "index"          #: a column of the campaign's index page


class MetricSource(Protocol):
    """What the getters read (:class:`~ductam_logs.metrics.summary.TrialMetrics`)."""

    @property
    def window(self) -> Window: ...
    @property
    def alignment(self) -> AlignmentReport: ...
    @property
    def tracking(self) -> TrackingResult | NotApplicable: ...
    @property
    def attitude(self) -> AttitudeResult | NotApplicable: ...
    @property
    def modes(self) -> ModeSegmentation | NotApplicable: ...
    @property
    def contacts(self) -> ContactResult | NotApplicable: ...
    @property
    def contacts_force_sensor(self) -> ContactResult | NotApplicable: ...
    @property
    def contacts_estimate(self) -> ContactResult | NotApplicable: ...
    @property
    def contacts_object(self) -> ContactResult | NotApplicable: ...
    @property
    def rpm(self) -> RpmProfiles | NotApplicable: ...
    @property
    def rigs(self) -> tuple[RigForces, ...] | NotApplicable: ...
    @property
    def outcomes(self) -> Outcomes: ...
    @property
    def contact_forces(self) -> ContactForces | NotApplicable: ...
    @property
    def issues(self) -> int: ...
    @property
    def notes(self) -> tuple[str, ...]: ...
    @property
    def outcome(self) -> TaskOutcome: ...
    @property
    def provenance(self) -> Mapping[str, Provenance]: ...
    @property
    def aligned(self) -> Trial: ...


Getter = Callable[[MetricSource], Any]


@dataclass(frozen=True)
class MetricDef:
    """One metric.

    Attributes:
        name: JSON name (``tracking_rmse_xy_m``); also the ``m.<name>`` table column.
        kind: JSON shape of the value.
        group: part of the metrics it belongs to (report grouping).
        unit: unit of the value (``""`` for counts, texts and structured values).
        label: short human label (``xy RMSE``).
        description: what the value is, with frame and window.
        computed: which function computes it (module.function), and how.
        get: the value (or :class:`NotApplicable`) from a trial's results.
        fmt: format spec of the value in ``unit`` for text output (``.4f``).
        paper: where the paper reports it (``Sec. IV-B, Eq. (17)``), ``""`` if it does not.
        views: summaries that show it.
        index_unit / index_scale: the unit and factor of the index page's column (xy RMSE in
            cm there); ``""`` / 1.0: ``unit`` as is.
        input: which recorded input (``TrialMetrics.provenance`` key) the value comes from;
            ``""``: the group's (:data:`GROUP_INPUT`).
        needs: vehicle settings (``VehicleParams`` fields) the value depends on besides the
            input's; each one the manifest does not state is listed as an assumption.
    """

    name: str
    kind: Kind
    group: Group
    unit: str
    label: str
    description: str
    computed: str
    get: Getter = field(repr=False, compare=False)
    fmt: str = ".4g"
    paper: str = ""
    views: frozenset[View] = frozenset()
    index_unit: str = ""
    index_scale: float = 1.0
    input: str = ""
    needs: tuple[str, ...] = ()

    @property
    def source_input(self) -> str:
        """The provenance key of the metric's input."""
        return self.input or GROUP_INPUT[self.group]

    def text(self, value: float) -> str:
        """``value`` formatted with ``fmt`` and the unit (``0.0312 m``)."""
        return f"{value:{self.fmt}} {self.unit}".rstrip()

    @property
    def index_header(self) -> str:
        """Column header of the index page (``xy RMSE (cm)``)."""
        unit = self.index_unit or self.unit
        return f"{self.label} ({unit})" if unit else self.label


#: The provenance input of each group's metrics (a definition's ``input`` overrides it).
GROUP_INPUT: Mapping[Group, str] = MappingProxyType({
    Group.WINDOW: "window", Group.ALIGNMENT: "alignment", Group.TRACKING: "tracking",
    Group.ATTITUDE: "attitude", Group.MODES: "modes", Group.CONTACTS: "contacts",
    Group.OUTCOMES: "outcomes", Group.RPM: "rpm", Group.RIG: "rigs", Group.TRIAL: "trial"})


# --------------------------------------------------------------------------- getters
_P = TypeVar("_P")


def _part(pick: Callable[[MetricSource], _P | NotApplicable],
          f: Callable[[_P], Any]) -> Getter:
    """A getter of ``f(part)`` that is not applicable when the part is not."""
    def get(m: MetricSource) -> Any:
        p = pick(m)
        return p if isinstance(p, NotApplicable) else f(p)
    return get


def _some(value: Any, why: str) -> Any:
    """``value``, or not applicable for ``why`` when it is None."""
    return NotApplicable(why) if value is None else value


def _tk(f: Callable[[TrackingResult], Any]) -> Getter:
    return _part(lambda m: m.tracking, f)


def _at(f: Callable[[AttitudeResult], Any]) -> Getter:
    return _part(lambda m: m.attitude, f)


def _md(f: Callable[[ModeSegmentation], Any]) -> Getter:
    return _part(lambda m: m.modes, f)


def _rp(f: Callable[[RpmProfiles], Any]) -> Getter:
    return _part(lambda m: m.rpm, f)


def _rg(f: Callable[[tuple[RigForces, ...]], Any]) -> Getter:
    return _part(lambda m: m.rigs, f)


def _cp(f: Callable[[AttitudeResult], Any]) -> Getter:
    return _part(lambda m: m.outcomes.pitch_during_contact, f)


def _ob(f: Callable[[ObjectMotion], Any]) -> Getter:
    return _part(lambda m: m.outcomes.object, f)


def _rl(f: Callable[[ReleaseStability], Any]) -> Getter:
    return _part(lambda m: m.outcomes.release, f)


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    v = float(x)
    return v if np.isfinite(v) else None


def _contacts(pick: Callable[[MetricSource], ContactResult | NotApplicable]) -> Getter:
    return _part(pick, lambda r: [
        {"start_s": c.start_s, "end_s": c.end_s, "duration_s": c.duration_s,
         "mean_force_n": _num(c.mean_force_n), "peak_force_n": _num(c.peak_force_n)}
        for c in r.contacts])


def _alignment(m: MetricSource) -> dict[str, Any]:
    a = m.alignment
    return {
        "reference_source": a.reference_source, "reason": a.reason,
        "sources": [{"source": s.source, "role": s.role, "offset_s": _num(s.offset_s),
                     "peak": _num(s.peak), "ambiguity": _num(s.ambiguity),
                     "signals": list(s.signals), "applied": s.applied, "reason": s.reason,
                     "spatial": None if s.spatial is None else {
                         "method": s.spatial.method.value,
                         "translation_m": list(s.spatial.translation_m),
                         "yaw_deg": s.spatial.yaw_deg,
                         "rms_residual_m": s.spatial.rms_residual_m}}
                    for s in a.sources],
        "estimator_lag": _lag(a.estimator_lag)}


def _lag(lag: Any) -> dict[str, Any] | None:
    """The alignment's estimator-lag check (alignment.estimator_lag): lag_s, flagged, ..."""
    from ductam_logs.metrics.alignment import EstimatorLag

    if lag is None:
        return None
    if not isinstance(lag, EstimatorLag):
        return {"lag_s": None, "flagged": False, "reason": getattr(lag, "reason", str(lag))}
    return {"lag_s": _num(lag.lag_s), "peak": _num(lag.peak), "flagged": lag.flagged,
            "threshold_s": lag.threshold_s, "source": lag.source, "reason": None}


def _laps(tk: TrackingResult) -> Any:
    if tk.laps:
        return [{"lap": lp.index, "start_s": lp.start_s, "end_s": lp.end_s,
                 "rmse_xy_m": lp.xy.rmse_m, "rmse_3d_m": lp.error_3d.rmse_m,
                 "max_xy_m": lp.xy.max_m} for lp in tk.laps]
    return NotApplicable(tk.laps_reason) if tk.laps_reason else None


_NO_DUCT = "no finite duct rpm (rpm5, rpm6)"
_NO_ROTOR = "no finite rotor rpm (rpm1..rpm4)"


def _rotor_mean(rp: RpmProfiles) -> Any:
    return (float(np.mean([p.mean_rpm for p in rp.rotors])) if rp.rotors
            else NotApplicable(_NO_ROTOR))


def _rotor_peak(rp: RpmProfiles) -> Any:
    return float(max(p.peak_rpm for p in rp.rotors)) if rp.rotors else NotApplicable(_NO_ROTOR)


def _fans(rp: RpmProfiles) -> Any:
    return [{"channel": p.channel, "mean_rpm": p.mean_rpm, "mean_abs_rpm": p.mean_abs_rpm,
             "peak_rpm": p.peak_rpm, "contact_mean_rpm": _num(p.contact_mean_rpm),
             "sign": p.sign} for p in (*rp.ducts, *rp.rotors)]


def _outcome(m: MetricSource) -> dict[str, Any]:
    o = m.outcome
    return {"task_done": o.task_done, "aborted": o.aborted, "abort_s": _num(o.abort_s),
            "reason": o.reason}


def _pull_g(rigs: tuple[RigForces, ...]) -> Any:
    r = _pull(rigs)
    return r.max_pull_g if r.max_pull_n > 0 else NotApplicable(
        "the rig measured no pull (fx never below 0 N): a push-only rig (scale)")


def _pull_n(rigs: tuple[RigForces, ...]) -> Any:
    r = _pull(rigs)
    return r.max_pull_n if r.max_pull_n > 0 else NotApplicable(
        "the rig measured no pull (fx never below 0 N): a push-only rig (scale)")


def _pull_or(rigs: tuple[RigForces, ...], f: Callable[[RigForces], Any]) -> Any:
    got = _pull_n(rigs)
    return got if isinstance(got, NotApplicable) else f(_pull(rigs))


def _push(rigs: tuple[RigForces, ...]) -> RigForces:
    return max(rigs, key=lambda r: r.max_push_n)


def _pull(rigs: tuple[RigForces, ...]) -> RigForces:
    return max(rigs, key=lambda r: r.max_pull_n)


def _rig_records(rigs: tuple[RigForces, ...]) -> Any:
    return [{"source": r.source, "max_push_force_g": r.max_push_g,
             "max_pull_force_g": r.max_pull_g,
             "equivalent_pitch_push_deg": r.push_tilt.pitch_deg,
             "equivalent_pitch_pull_deg": r.pull_tilt.pitch_deg, "samples": r.samples}
            for r in rigs]


# --------------------------------------------------------------------------- the catalog
_N, _C, _T, _R = Kind.NUMBER, Kind.COUNT, Kind.TEXT, Kind.RECORDS
_CLI, _IDX = frozenset({View.CLI}), frozenset({View.CLI, View.INDEX})
_TRK, _ATT, _CON, _OUT = Group.TRACKING, Group.ATTITUDE, Group.CONTACTS, Group.OUTCOMES
_F8, _RIG = "Sec. IV-B (figure-8)", "Sec. IV-C, Fig. 5 (force rigs)"
_TRACK = "tracking.tracking_error: reference interpolated at the measured times, window"
_ATTITUDE = "attitude.attitude_stats: the attitude stream's own samples in the window"
_PITCH_C = "outcomes.task_outcomes: vehicle pitch over the contact intervals"
_OBJ = "outcomes.object_motion: the tracked object's pose (manifest 'objects')"
_REL = "outcomes.release_stability: the second after the last contact ends"
_RPM = "rpm.rpm_profiles: the rpm stream in the window"
_RIGF = "force_rig.rig_forces: the rig's fx (> 0 push) in the window; the largest over rigs"
_TILT = "force_rig.equivalent_tilt: atan(F / (m g)) of the largest force"
_THRUST = "force_rig.equivalent_tilt: sqrt(F^2 + (m g)^2) of the largest force"
_MG = ("mass_kg", "gravity_m_s2")


_CF = "contact_force.contact_forces: the measured force stream over the contact intervals"
_TARE = "0.5 s window ending 0.05 s"


def _cf(f: Callable[[ContactForces], Any]) -> Getter:
    return _part(lambda m: m.contact_forces, f)


def _d(name: str, kind: Kind, group: Group, unit: str, label: str, description: str,
       computed: str, get: Getter, **more: Any) -> MetricDef:
    return MetricDef(name, kind, group, unit, label, description, computed, get, **more)


#: Every metric, in the order of the metrics JSON.
CATALOG: tuple[MetricDef, ...] = (
    _d("window_start_s", _N, Group.WINDOW, "s", "window start",
       "start of the window the metrics use (trial clock); null: open", "summary.compute_metrics",
       lambda m: _some(m.window.start_s, "open window")),
    _d("window_end_s", _N, Group.WINDOW, "s", "window end",
       "end of the window the metrics use (trial clock); null: open", "summary.compute_metrics",
       lambda m: _some(m.window.end_s, "open window")),
    _d("alignment", Kind.OBJECT, Group.ALIGNMENT, "", "clock alignment",
       "per source: offset_s, peak, ambiguity, signals, applied, reason, spatial",
       "alignment.align_trial: NCC of height and speed (or |F|) against the flight log",
       _alignment),
    _d("tracking_rmse_xy_m", _N, _TRK, "m", "xy RMSE",
       "RMS of the horizontal position error", _TRACK, _tk(lambda t: t.xy.rmse_m), fmt=".4f",
       paper=_F8, views=_IDX, index_unit="cm", index_scale=100.0),
    _d("tracking_rmse_3d_m", _N, _TRK, "m", "3D RMSE", "RMS of the 3D position error",
       _TRACK, _tk(lambda t: t.error_3d.rmse_m)),
    _d("tracking_rmse_z_m", _N, _TRK, "m", "z RMSE", "RMS of the height error", _TRACK,
       _tk(lambda t: t.z.rmse_m)),
    _d("tracking_mean_xy_m", _N, _TRK, "m", "xy mean error",
       "mean horizontal position error", _TRACK, _tk(lambda t: t.xy.mean_m)),
    _d("tracking_max_xy_m", _N, _TRK, "m", "xy max error",
       "largest horizontal position error", _TRACK, _tk(lambda t: t.xy.max_m)),
    _d("tracking_max_3d_m", _N, _TRK, "m", "3D max error", "largest 3D position error",
       _TRACK, _tk(lambda t: t.error_3d.max_m)),
    _d("tracking_samples", _C, _TRK, "", "tracking samples",
       "position samples with a reference (the RMSE's n)", _TRACK, _tk(lambda t: t.samples)),
    _d("tracking_position_source", _T, _TRK, "", "tracking position source",
       "source id of the vehicle position used", "summary.compute_metrics: stream choice",
       _tk(lambda t: t.position_source)),
    _d("tracking_laps", _R, _TRK, "", "laps",
       "per lap (returns to the start heading the same way): lap, start_s, end_s, rmse_xy_m, "
       "rmse_3d_m, max_xy_m", "tracking.tracking_error: laps", _tk(_laps)),
    _d("mean_abs_pitch_deg", _N, _ATT, "deg", "mean |pitch|",
       "plain mean of |pitch| over the samples in the window", _ATTITUDE,
       _at(lambda a: a.mean_abs_pitch_deg), fmt=".3f", paper=f"{_F8}, Eq. (17)", views=_IDX),
    _d("mean_abs_roll_deg", _N, _ATT, "deg", "mean |roll|",
       "plain mean of |roll| over the samples in the window", _ATTITUDE,
       _at(lambda a: a.mean_abs_roll_deg)),
    _d("max_abs_pitch_deg", _N, _ATT, "deg", "max |pitch|", "largest |pitch| in the window",
       _ATTITUDE, _at(lambda a: a.max_abs_pitch_deg), fmt=".2f",
       paper="Sec. IV-D1 (cart), IV-E (crate)", views=_IDX),
    _d("min_pitch_deg", _N, _ATT, "deg", "min pitch", "smallest (most nose-up) pitch",
       _ATTITUDE, _at(lambda a: a.min_pitch_deg), paper="Sec. IV-D3 (drawer)"),
    _d("max_pitch_deg", _N, _ATT, "deg", "max pitch", "largest pitch", _ATTITUDE,
       _at(lambda a: a.max_pitch_deg)),
    _d("attitude_samples", _C, _ATT, "", "attitude samples",
       "attitude samples in the window (Eq. (17)'s n)", _ATTITUDE, _at(lambda a: a.samples)),
    _d("mode_segments", _R, Group.MODES, "", "mode segments",
       "mode, start_s, end_s of each flight-mode segment",
       "modes.mode_segments: ductam_mode events, else duct rpm, else duct commands",
       _md(lambda s: [{"mode": g.mode.value, "start_s": g.start_s, "end_s": g.end_s}
                      for g in s.segments])),
    _d("mode_source", _T, Group.MODES, "", "mode source",
       "what the segments come from (events, rpm, commands)", "modes.mode_segments",
       _md(lambda s: s.source.value)),
    _d("duct_mode_s", _N, Group.MODES, "s", "time in duct mode",
       "total duration of the duct-mode segments", "modes.ModeSegmentation.duration",
       _md(lambda s: s.duration(Mode.DUCT))),
    _d("quad_mode_s", _N, Group.MODES, "s", "time in quad mode",
       "total duration of the quad-mode segments", "modes.ModeSegmentation.duration",
       _md(lambda s: s.duration(Mode.QUAD))),
    _d("contacts", _R, _CON, "", "contacts",
       "start_s, end_s, duration_s, mean_force_n, peak_force_n of each contact",
       "summary.compute_metrics: force sensor, else the log's contact messages, else force "
       "estimate, else object motion",
       _contacts(lambda m: m.contacts)),
    _d("contact_method", _T, _CON, "", "contact method",
       "which method found the contacts (force_sensor, log_events, external_force, "
       "object_motion)",
       "summary.compute_metrics", _part(lambda m: m.contacts, lambda c: c.method.value)),
    _d("contacts_force_sensor", _R, _CON, "", "contacts (force sensor)",
       "contacts from a measured force (hysteresis on |F|)", "contact.contacts_from_force",
       _contacts(lambda m: m.contacts_force_sensor), input="contacts_force_sensor"),
    _d("contacts_estimate", _R, _CON, "", "contacts (force estimate)",
       "contacts from the external-force estimate m a - (R F_b + m g)",
       "contact.contacts_from_external_force", _contacts(lambda m: m.contacts_estimate),
       input="contacts_estimate"),
    _d("contacts_object", _R, _CON, "", "contacts (object motion)",
       "contacts from a tracked object moving near the vehicle",
       "contact.contacts_from_object_motion", _contacts(lambda m: m.contacts_object),
       input="contacts_object"),
    _d("contact_duration_s", _N, _OUT, "s", "longest contact",
       "duration of the longest contact", "outcomes.task_outcomes",
       lambda m: m.outcomes.contact_duration_s, fmt=".2f",
       paper="Sec. IV-D1 (cart), IV-E (crate)", views=_IDX),
    _d("contact_total_s", _N, _OUT, "s", "contact (total)", "summed duration of all contacts",
       "outcomes.task_outcomes", lambda m: m.outcomes.contact_total_s),
    _d("time_to_contact_s", _N, _OUT, "s", "first contact at",
       "start of the first contact from the trial's t = 0", "outcomes.task_outcomes",
       lambda m: m.outcomes.time_to_contact_s, fmt=".2f", paper="Sec. IV-D2 (door)",
       views=_CLI),
    _d("approach_time_s", _N, _OUT, "s", "approach time",
       "first contact from the reference's start of motion", "outcomes.task_outcomes",
       lambda m: m.outcomes.approach_time_s, paper="Sec. IV-E (crate)"),
    _d("yaw_change_deg", _N, _OUT, "deg", "yaw change in contact",
       "vehicle yaw change over the contacts", "outcomes.task_outcomes",
       lambda m: m.outcomes.yaw_change_deg, fmt=".1f", paper="Sec. IV-D2 (door)",
       views=_CLI),
    _d("contact_mean_abs_pitch_deg", _N, _OUT, "deg", "mean |pitch| in contact",
       "mean |pitch| over the contact intervals", _PITCH_C,
       _cp(lambda a: a.mean_abs_pitch_deg), paper="Sec. IV-D1 (cart)"),
    _d("contact_max_abs_pitch_deg", _N, _OUT, "deg", "max |pitch| in contact",
       "largest |pitch| over the contact intervals", _PITCH_C,
       _cp(lambda a: a.max_abs_pitch_deg)),
    _d("contact_mean_pitch_deg", _N, _OUT, "deg", "mean pitch in contact",
       "signed mean pitch over the contact intervals", _PITCH_C,
       _cp(lambda a: a.mean_pitch_deg)),
    _d("object", _T, _OUT, "", "object", "the tracked object's body name", _OBJ,
       _ob(lambda o: o.body), input="object"),
    _d("object_displacement_m", _N, _OUT, "m", "object displacement",
       "horizontal displacement of the object over the window", _OBJ,
       _ob(lambda o: o.displacement_m), fmt=".3f", paper="Sec. IV-D1 (cart), IV-D3 (drawer)",
       views=_CLI, input="object"),
    _d("object_rotation_deg", _N, _OUT, "deg", "object rotation",
       "yaw rotation of the object over the window", _OBJ, _ob(lambda o: o.rotation_deg),
       paper="Sec. IV-E (crate)", input="object"),
    _d("object_travel_time_s", _N, _OUT, "s", "object travel time",
       "first contact until 97 % of the final displacement", _OBJ,
       _ob(lambda o: o.travel_time_s), paper="Sec. IV-D3 (drawer)", input="object"),
    _d("object_turn_time_s", _N, _OUT, "s", "object turn time",
       "first contact until 97 % of the final rotation (door shut)", _OBJ,
       _ob(lambda o: o.turn_time_s), paper="Sec. IV-D2 (door)", input="object"),
    _d("release_s", _N, _OUT, "s", "release at", "end of the last contact (trial clock)",
       _REL, _rl(lambda r: r.release_s)),
    _d("release_peak_pitch_deg", _N, _OUT, "deg", "peak |pitch| after release",
       "largest |pitch| in the second after release", _REL,
       _rl(lambda r: r.peak_abs_pitch_deg), paper="Sec. IV-E (crate)"),
    _d("release_position_deviation_m", _N, _OUT, "m", "position deviation after release",
       "largest position deviation in the second after release", _REL,
       _rl(lambda r: r.position_deviation_m)),
    _d("settling_time_s", _N, _OUT, "s", "settling time",
       "release until |pitch| stays below 3 deg", _REL, _rl(lambda r: r.settling_time_s)),
    _d("outcome", Kind.OBJECT, _OUT, "", "outcome",
       "task_done (true / false / null), aborted, abort_s, reason: from the trial's own data "
       "(object moved / turned, rig force reached, lap completed; the log's abort)",
       "task.task_outcome", _outcome, input="outcome"),
    _d("task_outcome", _T, _OUT, "", "task outcome",
       "done / not done / aborted / unknown (the outcome's short form)", "task.task_outcome",
       lambda m: m.outcome.label, views=_IDX, input="outcome"),
    _d("duct_rpm_mean", _N, Group.RPM, "rpm", "duct speed mean",
       "mean |rpm| of both ducts (the speed they ran at; the direction is duct_sign)", _RPM,
       _rp(lambda r: _some(r.duct_mean_rpm, _NO_DUCT)), fmt=".0f", views=_CLI),
    _d("duct_rpm_peak", _N, Group.RPM, "rpm", "duct rpm peak",
       "push task: largest rpm during contact; pull task: most negative rpm during contact; "
       "else (or without contact) the signed value of the largest |duct rpm|", _RPM,
       _rp(lambda r: _some(r.duct_peak_rpm, _NO_DUCT)), fmt=".0f", views=_IDX),
    _d("duct_rpm_contact_mean", _N, Group.RPM, "rpm", "duct rpm in contact",
       "signed mean duct rpm over the contacts", _RPM,
       _rp(lambda r: _some(r.duct_contact_mean_rpm,
                           _NO_DUCT if r.duct_mean_rpm is None else "no contact detected")),
       paper="Sec. IV-D3 (drawer)"),
    _d("duct_sign", _T, Group.RPM, "", "duct direction",
       "push / pull (>= 80 % of the duct samples beyond idle turn that way), push+pull, idle; "
       "over the contacts, else the window", _RPM,
       _rp(lambda r: _some(r.duct_sign, _NO_DUCT)), needs=("max_duct_rpm",)),
    _d("rotor_rpm_mean", _N, Group.RPM, "rpm", "rotor rpm mean",
       "mean rpm over the four rotors", _RPM, _rp(_rotor_mean)),
    _d("rotor_rpm_peak", _N, Group.RPM, "rpm", "rotor rpm peak",
       "largest rpm of the four rotors", _RPM, _rp(_rotor_peak)),
    _d("fans", _R, Group.RPM, "", "fans",
       "per fan: channel, mean_rpm, mean_abs_rpm, peak_rpm, contact_mean_rpm, sign", _RPM,
       _rp(_fans), needs=("max_duct_rpm", "max_rotor_rpm")),
    _d("max_push_force_g", _N, Group.RIG, "g-f", "max push", "largest push force", _RIGF,
       _rg(lambda r: _push(r).max_push_g), fmt=".1f", paper=_RIG, views=_IDX),
    _d("max_pull_force_g", _N, Group.RIG, "g-f", "max pull",
       "largest pull force (positive); null when the rig measured none", _RIGF, _rg(_pull_g),
       fmt=".1f",
       paper=_RIG, views=_IDX),
    _d("max_push_force_n", _N, Group.RIG, "N", "max push (N)", "largest push force", _RIGF,
       _rg(lambda r: _push(r).max_push_n)),
    _d("max_pull_force_n", _N, Group.RIG, "N", "max pull (N)",
       "largest pull force (positive); null when the rig measured none", _RIGF, _rg(_pull_n)),
    _d("equivalent_pitch_push_deg", _N, Group.RIG, "deg", "quad pitch for push",
       "pitch a quadrotor would need for the largest push", _TILT,
       _rg(lambda r: _push(r).push_tilt.pitch_deg), fmt=".1f", paper=_RIG,
       views=_CLI, needs=_MG),
    _d("equivalent_pitch_pull_deg", _N, Group.RIG, "deg", "quad pitch for pull",
       "pitch a quadrotor would need for the largest pull", _TILT,
       _rg(lambda r: _pull_or(r, lambda p: p.pull_tilt.pitch_deg)), fmt=".1f", paper=_RIG,
       views=_CLI, needs=_MG),
    _d("equivalent_thrust_push_g", _N, Group.RIG, "g-f", "quad thrust for push",
       "total thrust a quadrotor would need for the largest push", _THRUST,
       _rg(lambda r: _push(r).push_tilt.thrust_g), needs=_MG),
    _d("equivalent_thrust_pull_g", _N, Group.RIG, "g-f", "quad thrust for pull",
       "total thrust a quadrotor would need for the largest pull", _THRUST,
       _rg(lambda r: _pull_or(r, lambda p: p.pull_tilt.thrust_g)),
       needs=_MG),
    _d("rigs", _R, Group.RIG, "", "rigs",
       "per rig source: source, max_push_force_g, max_pull_force_g, "
       "equivalent_pitch_push_deg, equivalent_pitch_pull_deg, samples", _RIGF,
       _rg(_rig_records)),
    _d("issues", _C, Group.TRIAL, "", "data-quality issues",
       "data-quality issues the parsers recorded", "len(Trial.issues)", lambda m: m.issues),
    _d("notes", Kind.TEXTS, Group.TRIAL, "", "notes",
       "sentences on choices the metrics made (window, fallbacks)", "summary.compute_metrics",
       lambda m: list(m.notes)),
    # ---- contact force (contact_force.contact_forces): impulse, tare, force tracking
    _d("contact_impulse_ns", _N, _CON, "N s", "impulse (all contacts)",
       "sum over the contacts of the integral of the tare-corrected measured |F|", _CF,
       _cf(lambda c: _some(c.total_impulse_ns, "fewer than 2 force samples in every contact"))),
    _d("force_sensor_tare_n", _N, _CON, "N", "force tare before contact",
       f"|mean F| of the measured force in the {_TARE} before the first contact", _CF,
       _cf(lambda c: _some(c.first_tare_n, f"no force sample in the {_TARE} before a contact"))),
    _d("force_tracking_rmse_n", _N, _CON, "N", "force-tracking RMSE",
       "RMS of |F - F_tare| - |F_cmd| over the contacts, against a commanded or planned force "
       "stream (topic naming a setpoint/command)", _CF,
       _cf(lambda c: _some(c.tracking_rmse_n, c.command_reason
                           or "the command does not overlap the contacts"))),
    _d("contact_forces", _R, _CON, "", "force per contact",
       "per contact: start_s, end_s, impulse_ns, tare_n, tare_xyz_n, tracking_rmse_n", _CF,
       _cf(lambda c: [{"start_s": x.start_s, "end_s": x.end_s, "impulse_ns": _num(x.impulse_ns),
                       "tare_n": _num(x.tare_n),
                       "tare_xyz_n": None if x.tare_xyz_n is None else list(x.tare_xyz_n),
                       "tracking_rmse_n": _num(x.tracking_rmse_n)} for x in c.contacts])),
)

_BY_NAME: Mapping[str, MetricDef] = MappingProxyType({d.name: d for d in CATALOG})


def by_name() -> Mapping[str, MetricDef]:
    """The catalog by metric name (read-only)."""
    return _BY_NAME


def metric(name: str) -> MetricDef:
    """The definition of ``name``.

    Raises:
        MetricsError: no metric of that name (the message lists the close ones).
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(name, list(_BY_NAME), n=3)
        raise MetricsError(name, "unknown metric" + (f"; did you mean {close}?" if close
                                                      else "")) from None


def scalars() -> tuple[MetricDef, ...]:
    """The scalar metrics (number, count, text) in catalog order: rows and table columns."""
    return tuple(d for d in CATALOG if d.kind.scalar)


def viewed(view: View) -> tuple[MetricDef, ...]:
    """The metrics ``view`` shows, in catalog order."""
    return tuple(d for d in CATALOG if view in d.views)


# --------------------------------------------------------------------------- JSON
def _json_value(value: Any) -> Any:
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return _num(float(value))
    return value


def metrics_json(m: MetricSource) -> dict[str, Any]:
    """The metrics JSON of one trial: ``schema``, every catalog entry, ``null_reasons``,
    ``vehicle`` (where the vehicle settings come from) and ``provenance``.

    A value that does not apply is ``null``, its reason in ``null_reasons[name]``.
    """
    values: dict[str, Any] = {"schema": SCHEMA}
    reasons: dict[str, str] = {}
    for d in CATALOG:
        v = d.get(m)
        if isinstance(v, NotApplicable):
            values[d.name] = None
            reasons[d.name] = v.reason
        else:
            values[d.name] = None if v is None else _json_value(v)
    values["null_reasons"] = reasons
    meta = m.aligned.meta
    values["vehicle"] = vehicle_json(meta.vehicle, meta.vehicle_stated)
    values["provenance"] = provenance_json(m, values)
    return values


def provenance_json(m: MetricSource, values: Mapping[str, Any]) -> dict[str, Any]:
    """``{name: {"streams", "source", "window", "assumptions"}}`` of every metric of ``values``
    (a metrics JSON) that has a value, from its input's recorded provenance and the vehicle
    settings it needs that the manifest does not state."""
    meta = m.aligned.meta
    out: dict[str, Any] = {}
    for d in CATALOG:
        if values.get(d.name) is None:
            continue
        p = m.provenance.get(d.source_input)
        if p is None:
            continue
        used = (*p.vehicle, *d.needs)
        out[d.name] = {"streams": list(p.streams), "source": p.source, "window": p.window,
                       "assumptions": [*p.assumptions, *vehicle_assumptions(
                           meta.vehicle, meta.vehicle_stated, used)]}
    return out


def scalar(doc: Mapping[str, Any], name: str) -> float | str | None:
    """The scalar ``name`` of a metrics JSON dict: a float (numbers and counts), a text, or
    None (null, or absent from an older document).

    Raises:
        MetricsError: ``name`` is not a scalar metric of the catalog.
    """
    d = metric(name)
    if not d.kind.scalar:
        raise MetricsError(name, f"not a scalar metric ({d.kind.value})")
    v = doc.get(name)
    if v is None:
        return None
    if d.kind is Kind.TEXT:
        return str(v)
    f = float(v)
    return f if math.isfinite(f) else None


def reason(doc: Mapping[str, Any], name: str) -> str:
    """Why ``name`` is null in a metrics JSON dict (``""`` when no reason is recorded)."""
    reasons = doc.get("null_reasons")
    return str(reasons.get(name, "")) if isinstance(reasons, Mapping) else ""


def number(doc: Mapping[str, Any], name: str) -> float | NotApplicable:
    """The numeric metric ``name`` of a metrics JSON dict, or why there is none.

    Raises:
        MetricsError: ``name`` is not a number or count of the catalog.
    """
    if metric(name).kind not in (Kind.NUMBER, Kind.COUNT):
        raise MetricsError(name, f"not a numeric metric ({metric(name).kind.value})")
    v = scalar(doc, name)
    if v is None:
        return NotApplicable(reason(doc, name) or "not computed")
    return float(v)


def table_row(doc: Mapping[str, Any]) -> dict[str, float | str | None]:
    """The metric columns of one trial in the campaign tables, in catalog order: every scalar
    (numbers as float), and ``<name>.count`` (entries, None when null) of every list."""
    out: dict[str, float | str | None] = {}
    for d in CATALOG:
        if d.kind.scalar:
            out[d.name] = scalar(doc, d.name)
        elif d.kind is Kind.RECORDS:
            v = doc.get(d.name)
            out[f"{d.name}.count"] = float(len(v)) if isinstance(v, list) else None
    return out


# --------------------------------------------------------------------------- docs
def markdown() -> str:
    """The catalog as the Markdown table of ``docs/metrics.md`` (between its ``catalog``
    markers; ``tests/test_metrics_catalog.py`` fails when the two differ)."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|") or "-"

    lines = ["| name | kind | unit | group | label | description | computed by | paper |",
             "|---|---|---|---|---|---|---|---|"]
    lines += [f"| `{d.name}` | {d.kind.value} | {cell(d.unit)} | {d.group.value} | "
              f"{cell(d.label)} | {cell(d.description)} | {cell(d.computed)} | "
              f"{cell(d.paper)} |" for d in CATALOG]
    return "\n".join(lines) + "\n"
