"""All metrics of one trial: :func:`compute_metrics` -> :class:`TrialMetrics`.

Order: (1) time alignment of the sources onto the flight log (:mod:`.alignment`; reported, and
not applied when its quality is too low); (2) the window: the one given, else for a figure-8
trial the span during which the reference moves (takeoff and landing excluded), intersected with
the trial's own mode's segments when the log also holds the other mode (a duct-mode run that
takes off in quad mode), else the whole trial; (3) every metric, each a typed result or
:class:`~ductam_logs.metrics.base.NotApplicable` with its reason.

Stream choices (overridable through :class:`MetricOptions`):

* tracking position: the motion capture's vehicle pose (after alignment it is on the flight
  log's clock; it measures what the paper reports), else the flight log's estimate, else the
  onboard bag's; reference: the flight log's setpoint, else the bag's (mavros PositionTarget);
* attitude: the flight log's estimate (PX4's EKF, which fuses the Vicon pose and the IMU: what the
  paper's pitch plots show), else the mocap's, else the bag's;
* contacts: a measured force channel when there is one, else the external-force estimate from
  RPMs, attitude and IMU / positions, else the motion of a tracked object.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ductam_logs.metrics.alignment import AlignmentReport, AlignmentSettings, align_trial
from ductam_logs.metrics.attitude import AttitudeResult, attitude_stats
from ductam_logs.metrics.base import (
    NotApplicable,
    PositionPreference,
    SourceRole,
    Window,
    select_stream,
    source_role,
)
from ductam_logs.metrics.contact import (
    Contact,
    ContactResult,
    ContactSettings,
    ForceAxis,
    contacts_from_external_force,
    contacts_from_force,
    contacts_from_object_motion,
)
from ductam_logs.metrics.force_rig import RigForces, rig_forces
from ductam_logs.metrics.modes import ModeSegmentation, mode_segments, trial_mode
from ductam_logs.metrics.outcomes import ObjectMotion, Outcomes, ReleaseStability, task_outcomes
from ductam_logs.metrics.rpm import RpmProfiles, rpm_profiles
from ductam_logs.metrics.tracking import TrackingResult, active_reference_window, tracking_error
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Mode, Task, Trial

__all__ = ["MetricOptions", "TrialMetrics", "compute_metrics"]

_POSITION_ROLES: Mapping[PositionPreference, tuple[str, ...]] = MappingProxyType({
    PositionPreference.AUTO: (SourceRole.MOCAP.value, SourceRole.FLIGHT_LOG.value,
                              SourceRole.ONBOARD.value, "*"),
    PositionPreference.MOCAP: (SourceRole.MOCAP.value,),
    PositionPreference.FLIGHT_LOG: (SourceRole.FLIGHT_LOG.value,),
    PositionPreference.ONBOARD: (SourceRole.ONBOARD.value,),
})


@dataclass(frozen=True)
class MetricOptions:
    """Choices of :func:`compute_metrics` (defaults as in the module docstring).

    Attributes:
        align: estimate and apply clock offsets first.
        alignment: settings of the alignment.
        position: which vehicle position stream tracking uses.
        attitude_roles: source roles tried in order for the vehicle attitude.
        reference_roles: source roles tried in order for the reference.
        sensor_contact / estimate_contact: hysteresis settings of methods (a) and (b).
        estimate_axis: magnitude of the estimated force the thresholds apply to.
    """

    align: bool = True
    alignment: AlignmentSettings = field(default_factory=AlignmentSettings)
    position: PositionPreference = PositionPreference.AUTO
    attitude_roles: tuple[str, ...] = (SourceRole.FLIGHT_LOG.value, SourceRole.MOCAP.value,
                                       SourceRole.ONBOARD.value, "*")
    reference_roles: tuple[str, ...] = (SourceRole.FLIGHT_LOG.value, SourceRole.ONBOARD.value,
                                        "*")
    sensor_contact: ContactSettings = field(default_factory=ContactSettings)
    estimate_contact: ContactSettings = field(default_factory=ContactSettings)
    estimate_axis: ForceAxis = ForceAxis.HORIZONTAL


@dataclass(frozen=True, eq=False)
class TrialMetrics:
    """Every metric of one trial (values or :class:`NotApplicable` with the reason)."""

    trial: str
    task: Task
    mode: Mode
    window: Window
    alignment: AlignmentReport
    tracking: TrackingResult | NotApplicable
    attitude: AttitudeResult | NotApplicable
    modes: ModeSegmentation | NotApplicable
    contacts: ContactResult | NotApplicable
    contacts_force_sensor: ContactResult | NotApplicable
    contacts_estimate: ContactResult | NotApplicable
    contacts_object: ContactResult | NotApplicable
    rpm: RpmProfiles | NotApplicable
    rigs: tuple[RigForces, ...] | NotApplicable
    outcomes: Outcomes
    issues: int = 0
    notes: tuple[str, ...] = field(default=())

    def to_json_dict(self) -> dict[str, Any]:
        """Flat JSON names with units; ``null`` values have their reason in ``null_reasons``."""
        return _to_json(self)


# --------------------------------------------------------------------------- compute
def _origin(trial: Trial, reference_source: str | None) -> float:
    starts = [float(s.data["t"].iloc[0]) for s in trial.streams
              if s.samples and (reference_source is None or s.source == reference_source)]
    return min(starts) if starts else 0.0


def _contact_list(result: ContactResult | NotApplicable) -> tuple[Contact, ...] | NotApplicable:
    return result if isinstance(result, NotApplicable) else result.contacts


def compute_metrics(
    trial: Trial,
    window: Window | tuple[float | None, float | None] | None = None,
    options: MetricOptions | None = None,
) -> TrialMetrics:
    """Align the trial's sources, then compute every metric on ``window`` (see module doc)."""
    opt = options or MetricOptions()
    if opt.align:
        aligned = align_trial(trial, opt.alignment)
        tr, report = aligned.trial, aligned.report
    else:
        tr, report = trial, AlignmentReport(None, (), "alignment switched off")
    notes: list[str] = []
    reference = select_stream(tr, StreamKind.REFERENCE, opt.reference_roles)
    win = Window.of(window)
    if window is None and tr.meta.task is Task.FIGURE8 and not isinstance(reference,
                                                                        NotApplicable):
        win = active_reference_window(reference.data)
        notes.append(f"window: reference in motion {win.describe()}")
        segs = mode_segments(tr)
        if (tr.meta.mode in (Mode.DUCT, Mode.QUAD) and not isinstance(segs, NotApplicable)
                and tr.meta.mode in segs.modes() and len(segs.modes()) > 1):
            own = [sg for sg in segs.segments if sg.mode is tr.meta.mode]
            win = win.intersect(Window(own[0].start_s, own[-1].end_s))
            notes.append(f"window: limited to the {tr.meta.mode.value}-mode segments "
                         f"({segs.source.value}): {win.describe()}")
    position = select_stream(tr, StreamKind.POSITION, _POSITION_ROLES[opt.position])
    if (opt.position is PositionPreference.AUTO and not isinstance(position, NotApplicable)
            and position.source != report.reference_source):
        state = report.for_source(position.source)
        if state is not None and not state.applied:
            fallback = select_stream(tr, StreamKind.POSITION, (SourceRole.FLIGHT_LOG.value,))
            if not isinstance(fallback, NotApplicable):
                notes.append(f"tracking uses the flight log's position: {position.source} "
                             f"could not be aligned ({state.reason})")
                position = fallback
    # ---- tracking
    tracking: TrackingResult | NotApplicable
    if isinstance(reference, NotApplicable):
        tracking = NotApplicable(f"no reference trajectory: {reference.reason}")
    elif isinstance(position, NotApplicable):
        tracking = NotApplicable(f"no vehicle position: {position.reason}")
    else:
        tracking = tracking_error(position.data, reference.data, win,
                                  position_source=position.source,
                                  reference_source=reference.source)
    # ---- attitude
    att_stream = select_stream(tr, StreamKind.ATTITUDE, opt.attitude_roles)
    attitude: AttitudeResult | NotApplicable
    if isinstance(att_stream, NotApplicable):
        attitude = NotApplicable(f"no vehicle attitude: {att_stream.reason}")
    else:
        attitude = attitude_stats(att_stream.data, win, att_stream.source)
    modes = mode_segments(tr, win)
    # ---- contacts
    # force sensors: those whose clock is known to match the flight log's first (aligned, or
    # the flight log itself), then the rest in source order
    def _aligned(stream_source: str) -> bool:
        st = report.for_source(stream_source)
        return stream_source == report.reference_source or (st is not None and st.applied)

    force_streams = sorted((s for s in tr.find(StreamKind.FORCE) if s.samples),
                           key=lambda s: not _aligned(s.source))
    sensor: ContactResult | NotApplicable = NotApplicable("no force sensor stream")
    for fs in force_streams:
        sensor = contacts_from_force(fs, opt.sensor_contact, win)
        if not isinstance(sensor, NotApplicable):
            break
    estimate = contacts_from_external_force(tr, opt.estimate_contact, win,
                                            axis=opt.estimate_axis)
    obj_body = tr.meta.objects[0] if tr.meta.objects else None
    objc: ContactResult | NotApplicable = (
        contacts_from_object_motion(tr, obj_body, window=win) if obj_body
        else NotApplicable("the trial names no object (manifest 'objects')"))
    contacts: ContactResult | NotApplicable
    if not isinstance(sensor, NotApplicable):
        contacts = sensor
    elif not isinstance(estimate, NotApplicable):
        contacts = estimate
    elif not isinstance(objc, NotApplicable):
        contacts = objc
    else:
        contacts = NotApplicable(f"{sensor.reason}; no external-force estimate "
                                 f"({estimate.reason}); no tracked object ({objc.reason})")
    # ---- rpm
    rpm_stream = select_stream(tr, StreamKind.RPM, (SourceRole.FLIGHT_LOG.value, "*"))
    contact_list = _contact_list(contacts)
    rpm: RpmProfiles | NotApplicable = (
        NotApplicable(f"no rpm stream: {rpm_stream.reason}")
        if isinstance(rpm_stream, NotApplicable)
        else rpm_profiles(rpm_stream.data, tr.meta.vehicle,
                          () if isinstance(contact_list, NotApplicable) else contact_list, win))
    # ---- rigs
    rig_list = []
    rig_reasons = []
    for fs in force_streams:
        role = source_role(tr, fs.source)
        if role not in (SourceRole.RIG.value, "") and tr.meta.task is not Task.FORCE_RIG:
            continue
        r = rig_forces(fs.data, tr.meta.vehicle.mass_kg, win, f"{fs.source}:{fs.topic}")
        if isinstance(r, NotApplicable):
            rig_reasons.append(r.reason)
        else:
            rig_list.append(r)
    rigs: tuple[RigForces, ...] | NotApplicable = (
        tuple(rig_list) if rig_list else NotApplicable(
            "; ".join(rig_reasons) or "no force-rig stream (scale or stand log)"))
    # ---- outcomes
    veh_pos = None if isinstance(position, NotApplicable) else position.data
    obj_pos = obj_att = None
    if obj_body:
        ps = select_stream(tr, StreamKind.POSITION, ("*",), body=obj_body)
        obj_pos = None if isinstance(ps, NotApplicable) else ps.data
        at = select_stream(tr, StreamKind.ATTITUDE, ("*",), body=obj_body)
        obj_att = None if isinstance(at, NotApplicable) else at.data
    approach_start = None
    if not isinstance(reference, NotApplicable) and not isinstance(contact_list, NotApplicable) \
            and contact_list:
        first = min(c.start_s for c in contact_list)
        before = Window(None, first).clip(reference.data)
        if len(before) >= 2:
            moving = active_reference_window(before)
            if moving.start_s is not None and moving.end_s is not None \
                    and moving.end_s > moving.start_s:
                approach_start = moving.start_s
    outcomes = task_outcomes(
        contact_list, None if isinstance(att_stream, NotApplicable) else att_stream.data,
        veh_pos, obj_pos, obj_att, obj_body, win, _origin(tr, report.reference_source),
        approach_start)
    return TrialMetrics(
        trial=tr.meta.name, task=tr.meta.task, mode=trial_mode(tr, modes), window=win,
        alignment=report, tracking=tracking, attitude=attitude, modes=modes, contacts=contacts,
        contacts_force_sensor=sensor, contacts_estimate=estimate, contacts_object=objc,
        rpm=rpm, rigs=rigs, outcomes=outcomes, issues=len(tr.issues), notes=tuple(notes))


# --------------------------------------------------------------------------- JSON
def _num(x: float | None) -> float | None:
    if x is None:
        return None
    v = float(x)
    return v if np.isfinite(v) else None


class _Flat:
    def __init__(self) -> None:
        self.values: dict[str, Any] = {}
        self.reasons: dict[str, str] = {}

    def put(self, name: str, value: Any, reason: str | None = None) -> None:
        if isinstance(value, NotApplicable):
            self.values[name] = None
            self.reasons[name] = value.reason
        elif value is None:
            self.values[name] = None
            if reason:
                self.reasons[name] = reason
        else:
            if isinstance(value, bool | str):
                self.values[name] = value
            elif isinstance(value, int | np.integer):
                self.values[name] = int(value)
            elif isinstance(value, float | np.floating):
                self.values[name] = _num(float(value))
            else:
                self.values[name] = value

    def na(self, names: tuple[str, ...], reason: str) -> None:
        for n in names:
            self.put(n, NotApplicable(reason))


def _contacts_json(result: ContactResult | NotApplicable) -> Any:
    if isinstance(result, NotApplicable):
        return result
    return [{"start_s": c.start_s, "end_s": c.end_s, "duration_s": c.duration_s,
             "mean_force_n": _num(c.mean_force_n), "peak_force_n": _num(c.peak_force_n)}
            for c in result.contacts]


def _to_json(m: TrialMetrics) -> dict[str, Any]:
    f = _Flat()
    f.put("window_start_s", m.window.start_s, "open window")
    f.put("window_end_s", m.window.end_s, "open window")
    f.put("alignment", {
        "reference_source": m.alignment.reference_source,
        "reason": m.alignment.reason,
        "sources": [{"source": s.source, "role": s.role, "offset_s": _num(s.offset_s),
                     "peak": _num(s.peak), "ambiguity": _num(s.ambiguity),
                     "signals": list(s.signals), "applied": s.applied, "reason": s.reason,
                     "spatial": None if s.spatial is None else {
                         "method": s.spatial.method.value,
                         "translation_m": list(s.spatial.translation_m),
                         "yaw_deg": s.spatial.yaw_deg,
                         "rms_residual_m": s.spatial.rms_residual_m}}
                    for s in m.alignment.sources]})
    tk = m.tracking
    names: tuple[str, ...] = ("tracking_rmse_xy_m", "tracking_rmse_3d_m", "tracking_rmse_z_m",
             "tracking_mean_xy_m", "tracking_max_xy_m", "tracking_max_3d_m", "tracking_samples",
             "tracking_laps", "tracking_position_source")
    if isinstance(tk, NotApplicable):
        f.na(names, tk.reason)
    else:
        f.put("tracking_rmse_xy_m", tk.xy.rmse_m)
        f.put("tracking_rmse_3d_m", tk.error_3d.rmse_m)
        f.put("tracking_rmse_z_m", tk.z.rmse_m)
        f.put("tracking_mean_xy_m", tk.xy.mean_m)
        f.put("tracking_max_xy_m", tk.xy.max_m)
        f.put("tracking_max_3d_m", tk.error_3d.max_m)
        f.put("tracking_samples", tk.samples)
        f.put("tracking_position_source", tk.position_source)
        f.put("tracking_laps", [{"lap": lp.index, "start_s": lp.start_s, "end_s": lp.end_s,
                                 "rmse_xy_m": lp.xy.rmse_m, "rmse_3d_m": lp.error_3d.rmse_m,
                                 "max_xy_m": lp.xy.max_m} for lp in tk.laps]
              if tk.laps else None, tk.laps_reason)
    at = m.attitude
    names = ("mean_abs_pitch_deg", "mean_abs_roll_deg", "max_abs_pitch_deg", "min_pitch_deg",
             "max_pitch_deg", "attitude_samples")
    if isinstance(at, NotApplicable):
        f.na(names, at.reason)
    else:
        f.put("mean_abs_pitch_deg", at.mean_abs_pitch_deg)
        f.put("mean_abs_roll_deg", at.mean_abs_roll_deg)
        f.put("max_abs_pitch_deg", at.max_abs_pitch_deg)
        f.put("min_pitch_deg", at.min_pitch_deg)
        f.put("max_pitch_deg", at.max_pitch_deg)
        f.put("attitude_samples", at.samples)
    if isinstance(m.modes, NotApplicable):
        f.na(("mode_segments", "mode_source", "duct_mode_s", "quad_mode_s"), m.modes.reason)
    else:
        f.put("mode_segments", [{"mode": s.mode.value, "start_s": s.start_s, "end_s": s.end_s}
                                for s in m.modes.segments])
        f.put("mode_source", m.modes.source.value)
        f.put("duct_mode_s", m.modes.duration(Mode.DUCT))
        f.put("quad_mode_s", m.modes.duration(Mode.QUAD))
    f.put("contacts", _contacts_json(m.contacts))
    if isinstance(m.contacts, NotApplicable):
        f.na(("contact_method",), m.contacts.reason)
    else:
        f.put("contact_method", m.contacts.method.value)
    f.put("contacts_force_sensor", _contacts_json(m.contacts_force_sensor))
    f.put("contacts_estimate", _contacts_json(m.contacts_estimate))
    f.put("contacts_object", _contacts_json(m.contacts_object))
    oc = m.outcomes
    f.put("contact_duration_s", oc.contact_duration_s)
    f.put("contact_total_s", oc.contact_total_s)
    f.put("time_to_contact_s", oc.time_to_contact_s)
    f.put("approach_time_s", oc.approach_time_s)
    f.put("yaw_change_deg", oc.yaw_change_deg)
    if isinstance(oc.pitch_during_contact, NotApplicable):
        f.na(("contact_mean_abs_pitch_deg", "contact_max_abs_pitch_deg",
              "contact_mean_pitch_deg"), oc.pitch_during_contact.reason)
    else:
        f.put("contact_mean_abs_pitch_deg", oc.pitch_during_contact.mean_abs_pitch_deg)
        f.put("contact_max_abs_pitch_deg", oc.pitch_during_contact.max_abs_pitch_deg)
        f.put("contact_mean_pitch_deg", oc.pitch_during_contact.mean_pitch_deg)
    if isinstance(oc.object, NotApplicable):
        f.na(("object", "object_displacement_m", "object_rotation_deg",
              "object_travel_time_s", "object_turn_time_s"), oc.object.reason)
    else:
        obj: ObjectMotion = oc.object
        f.put("object", obj.body)
        f.put("object_displacement_m", obj.displacement_m)
        f.put("object_rotation_deg", obj.rotation_deg)
        f.put("object_travel_time_s", obj.travel_time_s)
        f.put("object_turn_time_s", obj.turn_time_s)
    rel = oc.release
    if isinstance(rel, NotApplicable):
        f.na(("release_s", "release_peak_pitch_deg", "release_position_deviation_m",
              "settling_time_s"), rel.reason)
    else:
        r: ReleaseStability = rel
        f.put("release_s", r.release_s)
        f.put("release_peak_pitch_deg", r.peak_abs_pitch_deg)
        f.put("release_position_deviation_m", r.position_deviation_m)
        f.put("settling_time_s", r.settling_time_s)
    rp = m.rpm
    names = ("duct_rpm_mean", "duct_rpm_peak", "duct_rpm_contact_mean", "duct_sign",
             "rotor_rpm_mean", "rotor_rpm_peak", "fans")
    if isinstance(rp, NotApplicable):
        f.na(names, rp.reason)
    else:
        why = "no finite duct rpm (rpm5, rpm6)"
        f.put("duct_rpm_mean", rp.duct_mean_rpm, why)
        f.put("duct_rpm_peak", rp.duct_peak_rpm, why)
        f.put("duct_rpm_contact_mean", rp.duct_contact_mean_rpm,
              why if rp.duct_mean_rpm is None else "no contact detected")
        f.put("duct_sign", rp.duct_sign, why)
        if rp.rotors:
            f.put("rotor_rpm_mean", float(np.mean([p.mean_rpm for p in rp.rotors])))
            f.put("rotor_rpm_peak", float(max(p.peak_rpm for p in rp.rotors)))
        else:
            f.na(("rotor_rpm_mean", "rotor_rpm_peak"), "no finite rotor rpm (rpm1..rpm4)")
        f.put("fans", [{"channel": p.channel, "mean_rpm": p.mean_rpm,
                        "mean_abs_rpm": p.mean_abs_rpm, "peak_rpm": p.peak_rpm,
                        "contact_mean_rpm": _num(p.contact_mean_rpm), "sign": p.sign}
                       for p in (*rp.ducts, *rp.rotors)])
    names = ("max_push_force_g", "max_pull_force_g", "max_push_force_n", "max_pull_force_n",
             "equivalent_pitch_push_deg", "equivalent_pitch_pull_deg",
             "equivalent_thrust_push_g", "equivalent_thrust_pull_g", "rigs")
    if isinstance(m.rigs, NotApplicable):
        f.na(names, m.rigs.reason)
    else:
        best = max(m.rigs, key=lambda r: r.max_push_n)
        pull = max(m.rigs, key=lambda r: r.max_pull_n)
        f.put("max_push_force_g", best.max_push_g)
        f.put("max_push_force_n", best.max_push_n)
        f.put("max_pull_force_g", pull.max_pull_g)
        f.put("max_pull_force_n", pull.max_pull_n)
        f.put("equivalent_pitch_push_deg", best.push_tilt.pitch_deg)
        f.put("equivalent_pitch_pull_deg", pull.pull_tilt.pitch_deg)
        f.put("equivalent_thrust_push_g", best.push_tilt.thrust_g)
        f.put("equivalent_thrust_pull_g", pull.pull_tilt.thrust_g)
        f.put("rigs", [{"source": r.source, "max_push_force_g": r.max_push_g,
                        "max_pull_force_g": r.max_pull_g,
                        "equivalent_pitch_push_deg": r.push_tilt.pitch_deg,
                        "equivalent_pitch_pull_deg": r.pull_tilt.pitch_deg,
                        "samples": r.samples}
                       for r in m.rigs])
    f.put("issues", m.issues)
    f.put("notes", list(m.notes))
    out = dict(f.values)
    out["null_reasons"] = dict(f.reasons)
    return out
