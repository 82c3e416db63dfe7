"""The fixed-step simulation loop, vectorized over runs in ONE state array.

:func:`run_raw` integrates ``n = len(seeds)`` runs of one scenario together: every state is an
``(n, ...)`` array, every step is plain numpy on those arrays, no Python loop over runs inside
a step. Per physics step (dt = 1 / ``physics_hz``):

1. modes from the scenario's schedule; the setpoint row of the precomputed reference table;
   the scenario's guidance may edit it (per run);
2. the estimator fuses the Vicon residuals that are due (latency), the attitude estimate and
   gyro are formed (:mod:`~ductam_logs.sim.estimator`, :mod:`~ductam_logs.sim.sensors`);
3. the controller (Sec. III) -> actuator commands; the actuators (lag, saturation, noise) ->
   thrusts -> propulsion wrench (Eq. 1, 3, 4);
4. every :class:`~ductam_logs.sim.interaction.Interaction` gets the true state and returns its
   wrench; gusts are added; the rigid body is advanced (Eq. 5-6);
5. the IMU samples the new state, the estimator predicts; at Vicon frames the mocap samples;
6. the instruments' streams are recorded at their own rates (``LoggingRates``); the abort rule
   is checked every 10 steps. An aborted run goes on being integrated (its recordings end
   ``ABORT_TAIL_S`` after the abort); the loop stops early once every run has stopped and
   that tail is recorded.

The raw buffers (:class:`RawBatch`) are turned into per-run :class:`~ductam_logs.sim.result.
SimResult` objects by :mod:`ductam_logs.sim.build`. Each recorded sample of a stream is taken
after the step that ends at its time ``t = (k + 1) dt``; stream ``s`` records at steps with
``(k + 1) % decimation == 0``.

Determinism: all randomness comes from per-run generators (:mod:`~ductam_logs.sim.disturbances`)
and every per-row computation is elementwise, so run ``i`` of a batch is bit-identical to the
same seed simulated alone (tested).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import SimError
from ductam_logs.model.trial import Mode
from ductam_logs.sim import so3
from ductam_logs.sim.actuators import Actuators
from ductam_logs.sim.controller import Controller, ControlOutput, Setpoint
from ductam_logs.sim.disturbances import GaussMarkov, NoiseBank, Purpose
from ductam_logs.sim.dynamics import (
    RigidBodyStepper,
    body_wrench,
    hover_state,
    torque_scale,
)
from ductam_logs.sim.estimator import Estimator
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.params import SimParams
from ductam_logs.sim.scenarios.base import (
    AbortInput,
    ForceSensor,
    GuidanceInput,
    ScenarioContext,
    ScenarioSpec,
)
from ductam_logs.sim.sensors import ImuSample, imu_sample, mocap_position
from ductam_logs.sim.trajectories import RefTable

FloatArray = npt.NDArray[np.float64]

__all__ = ["ABORT_TAIL_S", "Channel", "RawBatch", "RecordLevel", "run_raw"]

#: Recordings of an aborted run go on this long after the abort (the pilot's reaction), s.
ABORT_TAIL_S = 0.5


class RecordLevel(StrEnum):
    """What the loop records: everything the instruments see, or only the truth (batches)."""

    FULL = "full"
    TRUTH = "truth"


@dataclass
class Channel:
    """One recorded stream of all runs: samples at steps with (k + 1) % decim == 0.

    ``data`` is (samples, n, width) (one contiguous block per sample, so recording a sample
    of 1000 runs is one contiguous write); ``t`` (samples,) the sample times, s.
    """

    decim: int
    width: int
    n: int
    steps: int
    slip_every: int = 0
    data: FloatArray = field(init=False)
    t: FloatArray = field(init=False)
    count: int = 0
    _next: int = field(init=False)

    def __post_init__(self) -> None:
        samples = self.steps // self.decim
        self.data = np.empty((samples, self.n, self.width))
        self.t = np.full(samples, np.nan)
        self._next = self.decim

    def due(self, k: int) -> bool:
        if self.slip_every <= 0:
            return (k + 1) % self.decim == 0
        return k + 1 == self._next

    def schedule(self) -> list[bool]:
        """``due(k)`` for every step k of a fresh channel (one list look-up per step in the
        loop instead of a method call), the same steps as :meth:`put` walks through."""
        if self.slip_every <= 0:
            return [(k + 1) % self.decim == 0 for k in range(self.steps)]
        due = [False] * self.steps
        nxt, count = self.decim, 0
        while nxt <= self.steps:
            due[nxt - 1] = True
            count += 1
            nxt += self.decim + (1 if count % self.slip_every == 0 else 0)
        return due

    def put(self, t: float, value: FloatArray) -> None:
        self.slot(t)[...] = value.reshape(self.n, self.width)

    def slot(self, t: float) -> FloatArray:
        """Record a sample at ``t``: the (n, width) block to fill (a view into ``data``)."""
        out = self.data[self.count]
        self.t[self.count] = t
        self.count += 1
        if self.slip_every > 0:  # one step later every slip_every-th write
            self._next += self.decim + (1 if self.count % self.slip_every == 0 else 0)
        return out

    def run(self, i: int) -> tuple[FloatArray, FloatArray]:
        """(t (samples,), data (samples, width)) of run ``i``, the samples recorded so far."""
        return self.t[: self.count], self.data[: self.count, i, :]


@dataclass(eq=False)
class RawBatch:
    """Everything the loop recorded for one batch (see :mod:`ductam_logs.sim.build`).

    Attributes:
        spec, mode, seeds, params: what was run.
        channels: named :class:`Channel` objects (names in ``_channel_layout``).
        object_names / tracked: the interactions' names and whether mocap tracks them.
        rig_names: names of the interactions that are force sensors.
        schedule: the mode schedule used.
        aborted_at_s: (n,) abort time or NaN; abort_reason: text.
        messages: guidance log messages (t, mask (n,), text, level).
        steps_run: physics steps actually integrated.
    """

    spec: ScenarioSpec
    mode: Mode
    seeds: tuple[int, ...]
    params: SimParams
    channels: dict[str, Channel]
    object_names: tuple[str, ...]
    tracked: tuple[bool, ...]
    rig_names: tuple[str, ...]
    schedule: tuple[tuple[float, Mode], ...]
    aborted_at_s: FloatArray
    abort_reason: str
    messages: list[tuple[float, npt.NDArray[np.bool_], str, str]]
    steps_run: int
    level: RecordLevel


def _schedule_table(schedule: Sequence[tuple[float, Mode]], steps: int,
                    dt: float) -> npt.NDArray[np.bool_]:
    duct = np.zeros(steps, dtype=bool)
    t = np.arange(steps) * dt
    for t0, m in schedule:
        if m not in (Mode.DUCT, Mode.QUAD):
            raise SimError("mode_schedule", f"mode {m!r} is not duct or quad")
        duct[t >= t0 - 1e-12] = m is Mode.DUCT
    return duct


def run_raw(spec: ScenarioSpec, mode: Mode, seeds: Sequence[int], params: SimParams,
            level: RecordLevel = RecordLevel.FULL, duration_s: float | None = None) -> RawBatch:
    """Simulate ``len(seeds)`` runs of ``spec`` in ``mode`` together; return the raw buffers."""
    seeds_t = tuple(int(s) for s in seeds)
    n = len(seeds_t)
    if n == 0:
        raise SimError("seeds", "need at least one seed")
    dt = params.dt
    dur = spec.duration_s if duration_s is None else float(duration_s)
    steps = round(dur / dt)
    if steps <= 0:
        raise SimError("duration_s", f"must be > 0, got {dur!r}")
    body, act, ctl_p, sens, dist, logr = (params.body, params.actuators, params.controller,
                                          params.sensors, params.disturbances, params.logging)
    ctx = ScenarioContext(n=n, seeds=seeds_t, mode=mode, params=params)

    # --- reference, modes, objects
    t_steps = np.arange(steps, dtype=np.float64) * dt
    ref = spec.trajectory.sample(t_steps)
    schedule = tuple(spec.mode_schedule(mode, params))
    duct_table = _schedule_table(schedule, steps, dt)
    objects: tuple[Interaction, ...] = tuple(spec.interactions(ctx))
    tracked = tuple(bool(getattr(o, "tracked", True)) for o in objects)
    rigs = tuple(i for i, o in enumerate(objects) if isinstance(o, ForceSensor))
    guidance = spec.guidance(ctx) if spec.guidance is not None else None

    # --- state
    state = hover_state(n, spec.initial_position_m, spec.initial_yaw_rad)
    hover_each = body.mass_kg * body.gravity_m_s2 / 4.0
    actuators = Actuators.at_rest(n, act, dt, hover_each)
    controller = Controller(n, body, act, ctl_p, dt)
    rigid_body = RigidBodyStepper(n, dt, body)
    wrench_scale = torque_scale(body)
    drag_n = np.full((n, 3), body.linear_drag_n_per_m_s)
    mass_n = np.full((n, 3), body.mass_kg)
    mocap_decim = params.decimation(sens.mocap_rate_hz)
    mocap_dt = mocap_decim * dt
    latency_steps = max(0, round(sens.mocap_latency_s / dt))
    assumed_steps = max(0, round(sens.mocap_delay_comp_s / dt))
    estimator = Estimator(state.p, state.v, body.gravity_m_s2, sens.est_pos_gain,
                          sens.est_vel_gain, mocap_dt,
                          history_steps=max(latency_steps, assumed_steps))

    # --- randomness (per run generators; see disturbances.py). IMU noise at the IMU rate;
    # disturbances updated at 100 Hz (held in between); gyro bias / EKF error at 50 Hz.
    fast = NoiseBank(seeds_t, Purpose.FAST, 6, block=1024)
    imu_decim = params.decimation(sens.imu_rate_hz)
    imu_xi = np.zeros((n, 6))
    dist_bank = NoiseBank(seeds_t, Purpose.DISTURBANCE, 12, block=512)
    slow = NoiseBank(seeds_t, Purpose.SLOW, 6, block=512)
    mocap_noise = NoiseBank(seeds_t, Purpose.MOCAP, 3, block=512)
    slow_decim = params.decimation(50.0)
    dist_decim = params.decimation(100.0)
    ddt = dist_decim * dt
    init = dist_bank.draw()
    thrust_noise = GaussMarkov(act.thrust_noise_rel, act.thrust_noise_tau_s, ddt, init[:, :6])
    gust_f = GaussMarkov(np.array([1.0, 1.0, 0.5]) * dist.gust_force_std_n,
                         dist.gust_force_tau_s, ddt, init[:, 6:9])
    gust_t = GaussMarkov(dist.gust_torque_std_n_m, dist.gust_torque_tau_s, ddt, init[:, 9:12])
    init_slow = slow.draw()
    gyro_bias = GaussMarkov(sens.gyro_bias_std_rad_s, sens.gyro_bias_tau_s, slow_decim * dt,
                            init_slow[:, :3])
    att_err = GaussMarkov(sens.att_error_std_rad, sens.att_error_tau_s, slow_decim * dt,
                          init_slow[:, 3:6])

    # --- recording channels
    full = level is RecordLevel.FULL
    ch: dict[str, Channel] = {}

    def add(name: str, rate_or_decim: float | int, width: int, decim: bool = False,
            slip_every: int = 0) -> None:
        d = int(rate_or_decim) if decim else params.decimation(float(rate_or_decim))
        ch[name] = Channel(decim=d, width=width, n=n, steps=steps, slip_every=slip_every)

    truth_hz = logr.truth_hz if full else logr.summary_hz
    add("truth", truth_hz, 21)       # p3 v3 R9 w3 specific force (body) 3
    add("truth_ref", truth_hz, 12)   # p3 v3 a3 yaw yaw_rate duct-flag
    for i in range(len(objects)):
        add(f"obj{i}", truth_hz, 14)  # p3 q4 force_w3 torque_b3 contact1
    if full:
        add("est_att", logr.attitude_hz, 9)
        add("est_pos", logr.local_position_hz, 6)
        add("ref", logr.trajectory_setpoint_hz, 11)
        add("att_sp", logr.attitude_setpoint_hz, 11)  # R_r 9, thrust_x, thrust_z
        add("gyro", logr.angular_velocity_hz, 3)
        # the logger's writes of actuator_outputs are not locked to the outer loop that sets
        # the duct command (LoggerParams.actuator_outputs_slip_every)
        add("act", logr.actuator_outputs_hz, 6, slip_every=logr.actuator_outputs_slip_every)
        add("rpm", logr.esc_status_hz, 6)
        add("fcu_acc", logr.acceleration_hz, 3)
        add("imu", sens.imu_rate_hz, 6)
        add("mocap", mocap_decim, 12, decim=True)  # measured p3 + true R9
        for i in range(len(objects)):
            if tracked[i]:
                add(f"obj{i}_mocap", mocap_decim, 7, decim=True)
        for i in rigs:
            add(f"rig{i}", logr.rig_hz, 6)

    # --- loop
    aborted = np.full(n, np.nan)
    abort_reason = ""
    alive = np.ones(n, dtype=bool)
    messages: list[tuple[float, npt.NDArray[np.bool_], str, str]] = []
    in_contact = np.zeros(n, dtype=bool)
    contact_force = np.zeros((n, 3))
    obj_rows: list[FloatArray] = [np.zeros((n, 14)) for _ in objects]
    imu = imu_sample(state.rot, np.tile([0.0, 0.0, body.gravity_m_s2], (n, 1)), state.w,
                     gyro_bias.x, np.zeros((n, 6)), sens)
    err_m = Estimator.error_matrix(att_err.x)
    sp = Setpoint(p=np.zeros((n, 3)), v=np.zeros((n, 3)), a=np.zeros((n, 3)), yaw=np.zeros(n),
                  yaw_rate=np.zeros(n), duct_force_n=np.full(n, np.nan))
    # Without a guidance the setpoint of step k is the reference row k itself, one (1, ...)
    # row that broadcasts over the runs (read-only views: the same values as a per-run copy),
    # and the two streams that only hold the setpoint and the mode are filled in bulk after
    # the loop (_record_reference). A guidance edits its per-run copy, recorded every step.
    ref_rows = (ref.p[:, None, :], ref.v[:, None, :], ref.a[:, None, :], ref.yaw[:, None],
                ref.yaw_rate[:, None])
    for rows in ref_rows:
        rows.flags.writeable = False
    gust_force = gust_f.x
    gust_torque = gust_t.x
    thrust_gain = 1.0 + thrust_noise.x
    accel_noise = sens.accel_noise_m_s2 * imu_xi[:, :3]
    gyro_noise = sens.gyro_noise_rad_s * imu_xi[:, 3:6]
    t_max_total = 4.0 * act.rotor_max_thrust_n
    duct_all = np.ones(n, dtype=bool)
    duct_none = np.zeros(n, dtype=bool)
    steps_run = steps
    duct_steps = duct_table.tolist()
    # which streams record at step k: one list look-up per stream and step
    due = {name: c.schedule() for name, c in ch.items()}
    truth_due = due["truth"]
    obj_due = [due[f"obj{i}"] for i in range(len(objects))]
    mocap_steps = [(k + 1) % mocap_decim == 0 for k in range(steps)]
    record_fcu = _FcuRecorder(ch, due, n, t_max_total, dt, guided=guidance is not None) \
        if full else None
    for k in range(steps):
        t = k * dt
        duct = duct_all if duct_steps[k] else duct_none
        if guidance is None:
            sp.p, sp.v, sp.a = ref_rows[0][k], ref_rows[1][k], ref_rows[2][k]
            sp.yaw, sp.yaw_rate = ref_rows[3][k], ref_rows[4][k]
        else:
            sp.p[:] = ref.p[k]
            sp.v[:] = ref.v[k]
            sp.a[:] = ref.a[k]
            sp.yaw[:] = ref.yaw[k]
            sp.yaw_rate[:] = ref.yaw_rate[k]
            sp.duct_force_n[:] = np.nan  # (only a guidance writes the force setpoint)
        estimator.deliver(k)
        rot_hat = Estimator.attitude(state.rot, err_m)
        if guidance is not None:
            duct = duct.copy()
            g = GuidanceInput(t=t, step=k, setpoint=sp, duct=duct, p_est=estimator.p,
                              v_est=estimator.v, rot_est=rot_hat, truth=state,
                              in_contact=in_contact, contact_force_w=contact_force)
            guidance.update(g)
            messages.extend(g.messages)
        out = controller.step(sp, estimator.p, estimator.v, rot_hat, imu.gyro_b, duct)
        if k % dist_decim == 0 and k > 0:
            xd = dist_bank.draw()
            thrust_gain = 1.0 + thrust_noise.step(xd[:, :6])
            gust_force = gust_f.step(xd[:, 6:9])
            gust_torque = gust_t.step(xd[:, 9:12])
        thrust = actuators.step_gain(out.command, thrust_gain)
        wrench = body_wrench(thrust, body, wrench_scale)
        f_ext = gust_force
        tau_ext = wrench.torque_b + gust_torque
        if objects:
            f_ext = gust_force.copy()
            in_contact = np.zeros(n, dtype=bool)
            for i, obj in enumerate(objects):
                w_obj = obj.step(t, dt, state)
                f_ext += w_obj.force_w
                tau_ext += w_obj.torque_b
                in_contact |= w_obj.in_contact
                row = obj_rows[i]
                row[:, 7:10] = w_obj.force_w
                row[:, 10:13] = w_obj.torque_b
                row[:, 13] = w_obj.in_contact
            contact_force = f_ext - gust_force
        # specific_force_world written out with (n, 3) constants: (R F_b + F_ext - c_d v) / m
        specific_w = ((so3.matvec(state.rot, wrench.force_b) + f_ext) - drag_n * state.v) \
            / mass_n
        rigid_body.step(state, specific_w, tau_ext, renormalize=k % 20 == 19)
        # sensors and estimator
        if (k + 1) % slow_decim == 0:
            xs = slow.draw()
            gyro_bias.step(xs[:, :3])
            err_m = Estimator.error_matrix(att_err.step(xs[:, 3:6]))
        if k % imu_decim == 0:  # IMU noise drawn at the IMU rate, held in between
            imu_xi = fast.draw()
            accel_noise = sens.accel_noise_m_s2 * imu_xi[:, :3]
            gyro_noise = sens.gyro_noise_rad_s * imu_xi[:, 3:6]
        # imu_sample written out, the noise terms held with the draw
        force_b = so3.mat_t_vec(state.rot, specific_w)  # specific force, body
        imu = ImuSample(accel_b=force_b + accel_noise, gyro_b=(state.w + gyro_bias.x) + gyro_noise)
        estimator.predict(imu.accel_b, rot_hat, dt)
        mocap_due = mocap_steps[k]
        if mocap_due:
            z = mocap_position(state.p, mocap_noise.draw(), sens)
            estimator.capture(z, k + 1 + latency_steps, k + 1 + latency_steps - assumed_steps)
        # recording
        tk = (k + 1) * dt
        for i, obj in enumerate(objects):
            if obj_due[i][k] or (full and tracked[i] and mocap_due):
                pos, quat = obj.pose()
                obj_rows[i][:, 0:3] = pos
                obj_rows[i][:, 3:7] = quat
        if truth_due[k]:
            slot = ch["truth"].slot(tk)  # p3 v3 R9 w3 specific force (body) 3
            slot[:, 0:3] = state.p
            slot[:, 3:6] = state.v
            slot[:, 6:15] = state.rot.reshape(n, 9)
            slot[:, 15:18] = state.w
            slot[:, 18:21] = force_b
            if guidance is not None:
                _setpoint_row(ch["truth_ref"].slot(tk), sp, duct)
            for i in range(len(objects)):
                ch[f"obj{i}"].put(tk, obj_rows[i])
        if record_fcu is not None:
            record_fcu(k, tk, estimator, rot_hat, sp, out, imu, actuators)
            if mocap_due:
                slot = ch["mocap"].slot(tk)  # measured p3 + true R9
                slot[:, 0:3] = z
                slot[:, 3:12] = state.rot.reshape(n, 9)
                for i in range(len(objects)):
                    if tracked[i]:
                        ch[f"obj{i}_mocap"].put(tk, obj_rows[i][:, 0:7])
            for i in rigs:
                if due[f"rig{i}"][k]:
                    sensor = objects[i]
                    assert isinstance(sensor, ForceSensor)
                    ch[f"rig{i}"].put(tk, sensor.force_reading())
        if (k + 1) % 10 == 0:
            if alive.any():
                bad, why = spec.abort(AbortInput(t=tk, state=state))
                new = bad & alive
                if new.any():
                    aborted[new] = tk
                    alive &= ~new
                    abort_reason = why
            # every run stopped and its recording tail is complete: a lone run and the same
            # seed inside a batch then record the same samples (the actuator outputs are
            # stamped at their step's start, so the tail's last one is written a step after
            # the tail ends: one step more)
            elif tk >= float(np.max(aborted)) + ABORT_TAIL_S + dt:
                steps_run = k + 1
                break
    if guidance is None:
        names = ("truth_ref", "ref") if full else ("truth_ref",)
        for name in names:
            _record_reference(ch[name], due[name][:steps_run], ref, duct_table, dt)
    return RawBatch(spec=spec, mode=mode, seeds=seeds_t, params=params, channels=ch,
                    object_names=tuple(o.name for o in objects), tracked=tracked,
                    rig_names=tuple(objects[i].name for i in rigs), schedule=schedule,
                    aborted_at_s=aborted, abort_reason=abort_reason, messages=messages,
                    steps_run=steps_run, level=level)


def _setpoint_row(slot: FloatArray, sp: Setpoint, duct: npt.NDArray[np.bool_] | None) -> None:
    """Write a setpoint sample: p3 v3 a3 yaw yaw_rate, then the duct flag (1.0 / 0.0) if
    ``duct`` is given (``truth_ref``; ``ref`` has no flag)."""
    slot[:, 0:3] = sp.p
    slot[:, 3:6] = sp.v
    slot[:, 6:9] = sp.a
    slot[:, 9] = sp.yaw
    slot[:, 10] = sp.yaw_rate
    if duct is not None:
        slot[:, 11] = duct


def _record_reference(c: Channel, due: list[bool], ref: RefTable,
                      duct_table: npt.NDArray[np.bool_], dt: float) -> None:
    """Fill a setpoint stream (``truth_ref`` with the duct flag, or ``ref``) in one go for a
    loop without guidance, whose setpoint of step k is the reference row k: the samples of
    the steps ``k`` where ``due[k]`` (those the loop ran), stamped ``(k + 1) dt`` as the loop
    stamps them."""
    ks = np.flatnonzero(np.asarray(due, dtype=bool))
    m = ks.size
    c.t[:m] = (ks + 1).astype(np.float64) * dt
    c.data[:m, :, 0:3] = ref.p[ks][:, None, :]
    c.data[:m, :, 3:6] = ref.v[ks][:, None, :]
    c.data[:m, :, 6:9] = ref.a[ks][:, None, :]
    c.data[:m, :, 9] = ref.yaw[ks][:, None]
    c.data[:m, :, 10] = ref.yaw_rate[ks][:, None]
    if c.width > 11:
        c.data[:m, :, 11] = duct_table[ks][:, None]
    c.count = m


class _FcuRecorder:
    """The flight controller's streams (ULog topics) at their own steps (``due`` lists)."""

    def __init__(self, ch: dict[str, Channel], due: dict[str, list[bool]], n: int,
                 t_max_total: float, dt: float, guided: bool) -> None:
        self._ch, self._n, self._t_max, self._dt, self._guided = ch, n, t_max_total, dt, guided
        self._due = tuple(due[name] for name in _FCU_STREAMS)
        self._chs = tuple(ch[name] for name in _FCU_STREAMS)

    def __call__(self, k: int, tk: float, est: Estimator, rot_hat: FloatArray, sp: Setpoint,
                 out: ControlOutput, imu: ImuSample, actuators: Actuators) -> None:
        n = self._n
        d_att, d_pos, d_ref, d_sp, d_gyro, d_act, d_rpm, d_acc, d_imu = self._due
        c_att, c_pos, c_ref, c_sp, c_gyro, c_act, c_rpm, c_acc, c_imu = self._chs
        if d_att[k]:
            c_att.put(tk, rot_hat)
        if d_pos[k]:
            slot = c_pos.slot(tk)
            slot[:, 0:3] = est.p
            slot[:, 3:6] = est.v
        if d_ref[k] and self._guided:  # (without a guidance: _record_reference)
            _setpoint_row(c_ref.slot(tk), sp, None)
        if d_sp[k]:
            slot = c_sp.slot(tk)  # R_r 9, duct command, thrust / max
            slot[:, 0:9] = out.rot_r.reshape(n, 9)
            slot[:, 9] = out.duct_frac
            slot[:, 10] = out.thrust_n / self._t_max
        if d_gyro[k]:
            c_gyro.put(tk, imu.gyro_b)
        if d_act[k]:  # stamped when sent to the ESCs (the step's start), as PX4 stamps it
            c_act.put(tk - self._dt, out.command)
        if d_rpm[k]:
            c_rpm.put(tk, actuators.rpm)
        if d_acc[k]:
            c_acc.put(tk, imu.accel_b)
        if d_imu[k]:
            slot = c_imu.slot(tk)
            slot[:, 0:3] = imu.accel_b
            slot[:, 3:6] = imu.gyro_b


_FCU_STREAMS = ("est_att", "est_pos", "ref", "att_sp", "gyro", "act", "rpm", "fcu_acc", "imu")
