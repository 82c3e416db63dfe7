"""Raw loop buffers -> per-run :class:`~ductam_logs.sim.result.SimResult` objects.

What goes where (sim clock, s; trial-model streams, see ``model/schema.py``):

* ``truth`` (a Trial, source ``truth``, ``LoggingRates.truth_hz``): vehicle ``position``
  (CoM, velocity), ``attitude``, ``angular_velocity``, ``acceleration`` (true specific force,
  body FLU), the ``reference`` actually flown (after guidance), ``events`` (mode, contact, log,
  abort), and per object its ``position`` / ``attitude`` and ``force`` = the force the VEHICLE
  exerts on the object (world axes, N; torque columns NaN). ``meta.extra`` records the mocap
  latency, the physics rate, the seed, the clocks and the scenario's tracking window
  (``tracking_start_s`` / ``tracking_end_s``, when it has one).
* ``recording.fcu`` (source ``fcu``, topic = the PX4 topic name): estimator ``position``
  (vehicle_local_position), ``attitude`` (vehicle_attitude), gyro ``angular_velocity``
  (vehicle_angular_velocity), ``reference`` (trajectory_setpoint), ``attitude_reference``
  (vehicle_attitude_setpoint; thrust_x = duct thrust command, thrust_z = collective / 4 T_max),
  ``actuators`` (actuator_outputs, normalized), ``rpm`` (esc_status), ``acceleration``
  (sensor_combined) and ``events`` (mode switches: kind "mode", text "quad"/"duct"; logged
  messages kind "log" at mode switches, contacts and aborts).
* ``recording.mocap`` (source ``mocap``): Vicon frames from ``clocks.vicon_frame1_s`` on, 100 Hz,
  capture times; ``position`` (velocity NaN) and ``attitude`` per subject: the vehicle as
  ``"DuctAM"``, objects by name. The estimator received each frame ``mocap_latency_s`` later.
* ``recording.imu`` (source ``imu``): ``acceleration`` and ``angular_velocity`` at
  ``SensorParams.imu_rate_hz``.
* ``recording.rig`` (source ``rig``): ``force`` of each force-sensing object from
  ``clocks.rig_start_s`` on, ``LoggingRates.rig_hz``.
"""

from __future__ import annotations

from collections.abc import Iterator
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from ductam_logs.model.frames import attitude_columns
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import (
    VEHICLE,
    Clock,
    SourceInfo,
    Stream,
    Trial,
    TrialMeta,
)
from ductam_logs.sim import so3
from ductam_logs.sim.disturbances import Purpose, run_rng
from ductam_logs.sim.result import ContactTruth, SimClocks, SimRecording, SimResult
from ductam_logs.sim.runner import ABORT_TAIL_S, RawBatch
from ductam_logs.sim.scenarios.base import ObjectTrack, RunRecord, contact_intervals

FloatArray = npt.NDArray[np.float64]

__all__ = ["VEHICLE_SUBJECT", "iter_results", "make_clocks", "run_record"]

#: Mocap subject name of the vehicle.
VEHICLE_SUBJECT = "DuctAM"

_EPOCH_2026_NS = 1_767_225_600 * 10**9  # 2026-01-01T00:00:00Z


def make_clocks(seed: int, params_dt: float, mocap_decim: int, rig_decim: int) -> SimClocks:
    """Seeded realistic clocks: PX4 booted 20-90 s before t = 0; Vicon recording started
    0.2-1.5 s into the run (on a frame); the ROS wall clock somewhere in 2026; the rig logger
    started 0.1-0.8 s into the run (on a sample)."""
    rng = run_rng(seed, Purpose.CLOCKS)
    boot_us = int(rng.uniform(20.0, 90.0) * 1e6)
    mocap_period = mocap_decim * params_dt
    vicon_frames = int(rng.integers(int(0.2 / mocap_period), int(1.5 / mocap_period)))
    wall = _EPOCH_2026_NS + int(rng.uniform(0.0, 330.0 * 86400.0) * 1e9)
    rig_period = rig_decim * params_dt
    rig_samples = int(rng.integers(max(1, int(0.1 / rig_period)), max(2, int(0.8 / rig_period))))
    return SimClocks(ulog_boot_us_at_t0=boot_us, vicon_frame1_s=vicon_frames * mocap_period,
                     mcap_wall_ns_at_t0=wall, rig_start_s=rig_samples * rig_period)


def _cut(t: FloatArray, t_end: float, t_start: float = -np.inf) -> npt.NDArray[np.bool_]:
    return (t <= t_end + 1e-9) & (t >= t_start - 1e-9)


def _pose_streams(kind_src: str, body: str, t: FloatArray, p: FloatArray, rot: FloatArray | None,
                  q: FloatArray | None, v: FloatArray | None, topic_pos: str = "",
                  topic_att: str = "") -> list[Stream]:
    quat = so3.quat_from_rot(rot) if rot is not None else q
    assert quat is not None
    eul = so3.euler_zyx(rot if rot is not None else so3.rot_from_quat(quat))
    pos_cols: dict[str, FloatArray] = {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}
    if v is not None:
        pos_cols.update(vx=v[:, 0], vy=v[:, 1], vz=v[:, 2])
    clock = Clock(f"{kind_src}_sim_s")
    return [
        Stream(StreamKind.POSITION, body, make_frame(StreamKind.POSITION, t, pos_cols),
               kind_src, topic_pos, clock),
        Stream(StreamKind.ATTITUDE, body, make_frame(StreamKind.ATTITUDE, t,
                                                     attitude_columns(quat, eul)),
               kind_src, topic_att, clock),
    ]


def _events_frame(rows: list[tuple[float, str, str, str]]) -> Stream:
    rows = sorted(rows, key=lambda r: r[0])
    t = np.array([r[0] for r in rows], dtype=np.float64)
    return Stream(StreamKind.EVENTS, VEHICLE, make_frame(StreamKind.EVENTS, t, {
        "kind": np.array([r[1] for r in rows], dtype=object),
        "level": np.array([r[2] for r in rows], dtype=object),
        "text": np.array([r[3] for r in rows], dtype=object)}), "events", "", Clock("sim_s"))


def run_record(raw: RawBatch, i: int) -> RunRecord:
    """The physics of run ``i`` (truth rate), for outcomes and summaries."""
    ab = float(raw.aborted_at_s[i])
    t_end = ab + ABORT_TAIL_S if np.isfinite(ab) else np.inf
    t, d = raw.channels["truth"].run(i)
    keep = _cut(t, t_end)
    t, d = t[keep], d[keep]
    r = raw.channels["truth_ref"].run(i)[1][keep]
    rot = d[:, 6:15].reshape(-1, 3, 3)
    objects = []
    contacts: list[ContactTruth] = []
    for j, name in enumerate(raw.object_names):
        od = raw.channels[f"obj{j}"].run(i)[1][keep]
        track = ObjectTrack(name=name, t=t, p=od[:, 0:3], q=od[:, 3:7], force_w=od[:, 7:10],
                            in_contact=od[:, 13] > 0.5)
        objects.append(track)
        contacts.extend(contact_intervals(name, t, track.in_contact, track.force_w))
    rig = None
    keys = [k for k in raw.channels if k.startswith("rig")]
    if keys:  # the first force sensor (full recordings only)
        rt, rd = raw.channels[keys[0]].run(i)
        rkeep = _cut(rt, t_end)
        rig = np.concatenate([rt[rkeep, None], rd[rkeep]], axis=1)
    return RunRecord(
        scenario=raw.spec.name, mode=raw.mode, seed=raw.seeds[i], t=t, p=d[:, 0:3],
        v=d[:, 3:6], rot=rot, euler=so3.euler_zyx(rot), ref_p=r[:, 0:3], duct=r[:, 11] > 0.5,
        objects=tuple(objects), contacts=tuple(sorted(contacts, key=lambda c: c.start_s)),
        rig=rig, aborted_at_s=ab if np.isfinite(ab) else None, abort_reason=raw.abort_reason)


def _event_rows(raw: RawBatch, i: int, rec: RunRecord, t_end: float,
                for_fcu: bool) -> list[tuple[float, str, str, str]]:
    rows: list[tuple[float, str, str, str]] = []
    for t0, m in raw.schedule:
        if t0 <= t_end:
            rows.append((float(t0), "mode", "info", m.value))
            rows.append((float(t0), "log", "info", f"DuctAM mode: {m.value}"))
    for c in rec.contacts:
        if for_fcu:
            rows.append((c.start_s, "log", "info", f"contact detected: {c.body}"))
            rows.append((c.end_s, "log", "info", f"contact lost: {c.body}"))
        else:
            rows.append((c.start_s, "contact", "info", f"contact start: {c.body}"))
            rows.append((c.end_s, "contact", "info", f"contact end: {c.body}"))
    for tm, mask, text, level in raw.messages:
        if mask[i] and tm <= t_end:
            rows.append((tm, "log", level, text))
    if rec.aborted_at_s is not None:
        rows.append((rec.aborted_at_s, "log", "error", f"abort: {raw.abort_reason}"))
    return rows


def _result(raw: RawBatch, i: int) -> SimResult:
    params = raw.params
    seed = raw.seeds[i]
    rec = run_record(raw, i)
    t_end = rec.aborted_at_s + ABORT_TAIL_S if rec.aborted_at_s is not None else np.inf
    mocap_decim = params.decimation(params.sensors.mocap_rate_hz)
    clocks = make_clocks(seed, params.dt, mocap_decim, params.decimation(params.logging.rig_hz))
    ch = raw.channels

    # ------------------------------------------------------------------ truth
    t, d = ch["truth"].run(i)
    keep = _cut(t, t_end)
    t, d = t[keep], d[keep]
    truth_src = "truth"
    clock = Clock("truth_sim_s")
    streams = _pose_streams(truth_src, VEHICLE, t, d[:, 0:3], rec.rot, None, d[:, 3:6])
    streams.append(Stream(StreamKind.ANGULAR_VELOCITY, VEHICLE, make_frame(
        StreamKind.ANGULAR_VELOCITY, t, {"wx": d[:, 15], "wy": d[:, 16], "wz": d[:, 17]}),
        truth_src, "", clock))
    streams.append(Stream(StreamKind.ACCELERATION, VEHICLE, make_frame(
        StreamKind.ACCELERATION, t, {"ax": d[:, 18], "ay": d[:, 19], "az": d[:, 20]}),
        truth_src, "", clock))
    r = ch["truth_ref"].run(i)[1][keep]
    streams.append(_reference_stream(truth_src, t, r, ""))
    for track in rec.objects:
        streams.extend(_pose_streams(truth_src, track.name, track.t, track.p, None,
                                     track.q, None))
        streams.append(Stream(StreamKind.FORCE, track.name, make_frame(StreamKind.FORCE, t, {
            "fx": -track.force_w[:, 0], "fy": -track.force_w[:, 1],
            "fz": -track.force_w[:, 2]}), truth_src, "contact", clock))
    ev = _events_frame(_event_rows(raw, i, rec, t_end, for_fcu=False))
    streams.append(Stream(ev.kind, ev.body, ev.data, truth_src, "", clock))
    window = raw.spec.tracking_window_s
    extra = MappingProxyType({
        **({"tracking_start_s": repr(window[0]), "tracking_end_s": repr(window[1])}
           if window is not None else {}),
        "seed": str(seed), "physics_hz": repr(params.physics_hz),
        "mocap_latency_s": repr(params.sensors.mocap_latency_s),
        "mocap_delay_comp_s": repr(params.sensors.mocap_delay_comp_s),
        "ulog_boot_us_at_t0": str(clocks.ulog_boot_us_at_t0),
        "vicon_frame1_s": repr(clocks.vicon_frame1_s),
        "mcap_wall_ns_at_t0": str(clocks.mcap_wall_ns_at_t0),
        "rig_start_s": repr(clocks.rig_start_s),
    })
    meta = TrialMeta(name=f"{raw.spec.name}-{raw.mode.value}-s{seed}", task=raw.spec.task,
                     mode=raw.mode, objects=raw.object_names,
                     notes=f"simulated by ductam_logs.sim ({raw.spec.name})", extra=extra)
    truth = Trial(meta=meta, sources=(SourceInfo(id=truth_src, path="", format="sim",
                                                 role="truth", clock=clock),),
                  streams=tuple(streams))

    if raw.level.value != "full":
        recording = SimRecording(fcu=(), mocap=(), imu=(), vehicle_subject=VEHICLE_SUBJECT)
    else:
        recording = _recording(raw, i, rec, t_end, clocks)
    return SimResult(scenario=raw.spec.name, task=raw.spec.task, mode=raw.mode, seed=seed,
                     truth=truth, recording=recording, clocks=clocks,
                     outcome=raw.spec.outcome(rec))


def _reference_stream(src: str, t: FloatArray, r: FloatArray, topic: str) -> Stream:
    return Stream(StreamKind.REFERENCE, VEHICLE, make_frame(StreamKind.REFERENCE, t, {
        "x": r[:, 0], "y": r[:, 1], "z": r[:, 2], "vx": r[:, 3], "vy": r[:, 4], "vz": r[:, 5],
        "ax": r[:, 6], "ay": r[:, 7], "az": r[:, 8], "yaw": r[:, 9], "yaw_rate": r[:, 10]}),
        src, topic, Clock(f"{src}_sim_s"))


def _recording(raw: RawBatch, i: int, rec: RunRecord, t_end: float,
               clocks: SimClocks) -> SimRecording:
    ch = raw.channels
    fcu: list[Stream] = []
    src = "fcu"
    clock = Clock("fcu_sim_s")

    def get(name: str, t0: float = -np.inf) -> tuple[FloatArray, FloatArray]:
        t, d = ch[name].run(i)
        keep = _cut(t, t_end, t0)
        return t[keep], d[keep]

    t, d = get("est_pos")
    fcu.append(_pose_streams(src, VEHICLE, t, d[:, 0:3], np.tile(np.eye(3), (t.size, 1, 1)),
                             None, d[:, 3:6], topic_pos="vehicle_local_position")[0])
    t, d = get("est_att")
    fcu.append(_pose_streams(src, VEHICLE, t, np.zeros((t.size, 3)), d.reshape(-1, 3, 3), None,
                             None, topic_att="vehicle_attitude")[1])
    t, d = get("gyro")
    fcu.append(Stream(StreamKind.ANGULAR_VELOCITY, VEHICLE, make_frame(
        StreamKind.ANGULAR_VELOCITY, t, {"wx": d[:, 0], "wy": d[:, 1], "wz": d[:, 2]}),
        src, "vehicle_angular_velocity", clock))
    t, d = get("ref")
    fcu.append(_reference_stream(src, t, d, "trajectory_setpoint"))
    t, d = get("att_sp")
    rot_r = d[:, 0:9].reshape(-1, 3, 3)
    q = so3.quat_from_rot(rot_r) if t.size else np.zeros((0, 4))
    e = so3.euler_zyx(rot_r) if t.size else np.zeros((0, 3))
    fcu.append(Stream(StreamKind.ATTITUDE_REFERENCE, VEHICLE, make_frame(
        StreamKind.ATTITUDE_REFERENCE, t, {
            **attitude_columns(q, e), "thrust_x": d[:, 9], "thrust_y": np.zeros(t.size),
            "thrust_z": d[:, 10]}), src, "vehicle_attitude_setpoint", clock))
    t, d = get("act")
    fcu.append(Stream(StreamKind.ACTUATORS, VEHICLE, make_frame(
        StreamKind.ACTUATORS, t, {f"u{j + 1}": d[:, j] for j in range(6)}), src,
        "actuator_outputs", clock))
    t, d = get("rpm")
    fcu.append(Stream(StreamKind.RPM, VEHICLE, make_frame(
        StreamKind.RPM, t, {f"rpm{j + 1}": d[:, j] for j in range(6)}), src, "esc_status",
        clock))
    t, d = get("fcu_acc")
    fcu.append(Stream(StreamKind.ACCELERATION, VEHICLE, make_frame(
        StreamKind.ACCELERATION, t, {"ax": d[:, 0], "ay": d[:, 1], "az": d[:, 2]}), src,
        "sensor_combined", clock))
    ev = _events_frame(_event_rows(raw, i, rec, t_end, for_fcu=True))
    fcu.append(Stream(ev.kind, ev.body, ev.data, src, "", clock))

    # mocap: frames from vicon_frame1_s on, attitude noise added here (recording only)
    rng = run_rng(raw.seeds[i], Purpose.RECORD)
    sens = raw.params.sensors
    mocap: list[Stream] = []
    t, d = get("mocap", clocks.vicon_frame1_s)
    rot_m = so3.mul_rot(d[:, 3:12].reshape(-1, 3, 3),
                        so3.expm_so3(sens.mocap_att_noise_rad * rng.standard_normal((t.size, 3))))
    mocap.extend(_pose_streams("mocap", VEHICLE_SUBJECT, t, d[:, 0:3], rot_m, None, None))
    for j, name in enumerate(raw.object_names):
        if not raw.tracked[j]:
            continue
        t, d = get(f"obj{j}_mocap", clocks.vicon_frame1_s)
        p = d[:, 0:3] + sens.mocap_pos_noise_m * rng.standard_normal((t.size, 3))
        rot_o = so3.mul_rot(so3.rot_from_quat(d[:, 3:7]), so3.expm_so3(
            sens.mocap_att_noise_rad * rng.standard_normal((t.size, 3))))
        mocap.extend(_pose_streams("mocap", name, t, p, rot_o, None, None))
    t, d = get("imu")
    imu = (
        Stream(StreamKind.ACCELERATION, VEHICLE, make_frame(StreamKind.ACCELERATION, t, {
            "ax": d[:, 0], "ay": d[:, 1], "az": d[:, 2]}), "imu", "imu", Clock("imu_sim_s")),
        Stream(StreamKind.ANGULAR_VELOCITY, VEHICLE, make_frame(
            StreamKind.ANGULAR_VELOCITY, t, {"wx": d[:, 3], "wy": d[:, 4], "wz": d[:, 5]}),
            "imu", "imu", Clock("imu_sim_s")),
    )
    rig: list[Stream] = []
    for name in raw.rig_names:
        j = raw.object_names.index(name)
        t, d = get(f"rig{j}", clocks.rig_start_s)
        rig.append(Stream(StreamKind.FORCE, name, make_frame(StreamKind.FORCE, t, {
            c: d[:, k] for k, c in enumerate(("fx", "fy", "fz", "tx", "ty", "tz"))}),
            "rig", "force", Clock("rig_sim_s")))
    return SimRecording(fcu=tuple(fcu), mocap=tuple(mocap), imu=imu, rig=tuple(rig),
                        vehicle_subject=VEHICLE_SUBJECT)


def iter_results(raw: RawBatch) -> Iterator[SimResult]:
    """One :class:`SimResult` per run of ``raw``, in seed order."""
    for i in range(len(raw.seeds)):
        yield _result(raw, i)
