"""STUDY (issue 13), not used by the package: ``run_raw`` with its per-step math in one numba call.

:func:`run_raw_jit` is ``ductam_logs.sim.runner.run_raw`` for scenarios without guidance and
without objects (the figure-8, the hovers), its physics (estimator attitude, controller,
actuators, wrench, rigid body, IMU, estimator prediction) done by
:func:`simjit_kernel.core_step` on one packed (n, 82) state array; the noise draws, the
Vicon delivery / capture, the recording and the abort rule stay in Python, as in the package,
reading views of that array. Same arguments, same :class:`RawBatch` (bit for bit: checked by
bench/simjit.py ``check``). It copies the package's loop skeleton on purpose: a study of what
a compiled step costs and gains, to be thrown away or redone properly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import simjit_kernel as K

from ductam_logs.errors import SimError
from ductam_logs.model.trial import Mode
from ductam_logs.sim.disturbances import GaussMarkov, NoiseBank, Purpose
from ductam_logs.sim.dynamics import hover_state, torque_scale
from ductam_logs.sim.estimator import Estimator
from ductam_logs.sim.interaction import VehicleState
from ductam_logs.sim.params import SimParams
from ductam_logs.sim.runner import (
    ABORT_TAIL_S,
    Channel,
    RawBatch,
    RecordLevel,
    _FcuRecorder,
    _record_reference,
    _schedule_table,
)
from ductam_logs.sim.scenarios.base import AbortInput, ScenarioContext, ScenarioSpec
from ductam_logs.sim.sensors import ImuSample, imu_sample
from ductam_logs.sim.actuators import Actuators


class _Views:
    """Attribute views of the packed state for the package's recorder (ControlOutput,
    ImuSample and Actuators lookalikes)."""

    def __init__(self, **kw: object) -> None:
        self.__dict__.update(kw)


def constants(params: SimParams) -> np.ndarray:
    """The kernel's constant vector (C_* layout), computed as the package's classes do."""
    body, act, ctl = params.body, params.actuators, params.controller
    dt = params.dt
    c = np.zeros(K.C_WIDTH)
    c[K.C_KP:K.C_KP + 2] = ctl.kp_xy, ctl.kp_z
    c[K.C_KV:K.C_KV + 2] = ctl.kv_xy, ctl.kv_z
    c[K.C_LIM] = ctl.max_accel_xy_m_s2
    c[K.C_G] = body.gravity_m_s2
    c[K.C_TANT] = math.tan(ctl.max_tilt_rad)
    c[K.C_PUSH], c[K.C_PULL] = ctl.duct_gain_push, ctl.duct_gain_pull
    c[K.C_MASS] = body.mass_kg
    t_max = 4.0 * act.rotor_max_thrust_n
    c[K.C_TLO], c[K.C_THI] = ctl.min_thrust_frac * t_max, ctl.max_thrust_frac * t_max
    c[K.C_NKR:K.C_NKR + 3] = -np.array([ctl.k_r_rp, ctl.k_r_rp, ctl.k_r_yaw])
    c[K.C_RLIM:K.C_RLIM + 3] = ctl.max_rate_rp, ctl.max_rate_rp, ctl.max_rate_yaw
    c[K.C_ILIM] = ctl.rate_int_limit
    c[K.C_DT] = dt
    c[K.C_DALPHA] = 1.0 - math.exp(-2.0 * math.pi * ctl.rate_d_lpf_hz * dt)
    c[K.C_J:K.C_J + 3] = body.inertia_kg_m2
    c[K.C_RKP:K.C_RKP + 3] = ctl.rate_kp_rp, ctl.rate_kp_rp, ctl.rate_kp_yaw
    c[K.C_RKI:K.C_RKI + 3] = ctl.rate_ki_rp, ctl.rate_ki_rp, ctl.rate_ki_yaw
    c[K.C_RKD:K.C_RKD + 3] = ctl.rate_kd_rp, ctl.rate_kd_rp, 0.0
    c[K.C_SCALE:K.C_SCALE + 3] = torque_scale(body)
    c[K.C_RK], c[K.C_IDLE] = act.rotor_k_n_per_rpm2, act.rotor_idle_rpm
    c[K.C_RMAX], c[K.C_DMAX] = act.rotor_max_rpm, act.duct_max_rpm
    c[K.C_DEAD] = act.duct_deadband
    c[K.C_ALPHA:K.C_ALPHA + 4] = 1.0 - math.exp(-dt / act.rotor_tau_s)
    c[K.C_ALPHA + 4:K.C_ALPHA + 6] = 1.0 - math.exp(-dt / act.duct_tau_s)
    c[K.C_DPUSHK], c[K.C_DPULLK] = act.duct_push_k_n_per_rpm2, act.duct_pull_k_n_per_rpm2
    c[K.C_DH], c[K.C_CD] = body.duct_height_m, body.linear_drag_n_per_m_s
    jx, jy, jz = body.inertia_kg_m2
    c[K.C_GYRO:K.C_GYRO + 3] = jz - jy, jx - jz, jy - jx
    return c


def run_raw_jit(spec: ScenarioSpec, mode: Mode, seeds: Sequence[int], params: SimParams,
                level: RecordLevel = RecordLevel.FULL,
                duration_s: float | None = None) -> RawBatch:
    """``run_raw`` (no guidance, no objects) with :func:`simjit_kernel.core_step`."""
    seeds_t = tuple(int(s) for s in seeds)
    n = len(seeds_t)
    dt = params.dt
    dur = spec.duration_s if duration_s is None else float(duration_s)
    steps = round(dur / dt)
    body, act, ctl_p, sens, dist, logr = (params.body, params.actuators, params.controller,
                                          params.sensors, params.disturbances, params.logging)
    ctx = ScenarioContext(n=n, seeds=seeds_t, mode=mode, params=params)
    if spec.guidance is not None or tuple(spec.interactions(ctx)):
        raise SimError("study", "run_raw_jit: no guidance, no objects")
    t_steps = np.arange(steps, dtype=np.float64) * dt
    ref = spec.trajectory.sample(t_steps)
    schedule = tuple(spec.mode_schedule(mode, params))
    duct_table = _schedule_table(schedule, steps, dt)
    ref12 = np.empty((steps, 12))
    ref12[:, 0:3], ref12[:, 3:6], ref12[:, 6:9] = ref.p, ref.v, ref.a
    ref12[:, 9], ref12[:, 10], ref12[:, 11] = ref.yaw, ref.yaw_rate, np.nan

    # --- packed state
    xs = np.zeros((n, K.X_WIDTH))
    us = np.zeros((n, K.U_WIDTH))
    state0 = hover_state(n, spec.initial_position_m, spec.initial_yaw_rad)
    xs[:, K.X_P:K.X_P + 3] = state0.p
    xs[:, K.X_R:K.X_R + 9] = state0.rot.reshape(n, 9)
    hover_each = body.mass_kg * body.gravity_m_s2 / 4.0
    xs[:, K.X_RPM:K.X_RPM + 6] = Actuators.at_rest(n, act, dt, hover_each).rpm
    xs[:, K.X_EP:K.X_EP + 3] = state0.p
    c = constants(params)
    p_v, v_v, w_v = (xs[:, K.X_P:K.X_P + 3], xs[:, K.X_V:K.X_V + 3], xs[:, K.X_W:K.X_W + 3])
    rot_v = xs[:, K.X_R:K.X_R + 9].reshape(n, 3, 3)
    state = VehicleState(p=p_v, v=v_v, rot=rot_v, w=w_v)
    mocap_decim = params.decimation(sens.mocap_rate_hz)
    latency_steps = max(0, round(sens.mocap_latency_s / dt))
    assumed_steps = max(0, round(sens.mocap_delay_comp_s / dt))
    estimator = Estimator(state0.p, state0.v, body.gravity_m_s2, sens.est_pos_gain,
                          sens.est_vel_gain, mocap_decim * dt,
                          history_steps=max(latency_steps, assumed_steps))
    estimator.p = xs[:, K.X_EP:K.X_EP + 3]  # the kernel predicts in place
    estimator.v = xs[:, K.X_EV:K.X_EV + 3]
    est_hist, est_size = estimator._hist, estimator._size

    # --- randomness: as run_raw
    fast = NoiseBank(seeds_t, Purpose.FAST, 6, block=1024)
    imu_decim = params.decimation(sens.imu_rate_hz)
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
    us[:, K.U_GAIN:K.U_GAIN + 6] = 1.0 + thrust_noise.x
    us[:, K.U_GF:K.U_GF + 3] = gust_f.x
    us[:, K.U_GT:K.U_GT + 3] = gust_t.x
    us[:, K.U_ERR:K.U_ERR + 9] = Estimator.error_matrix(att_err.x).reshape(n, 9)
    us[:, K.U_GBIAS:K.U_GBIAS + 3] = gyro_bias.x
    imu0 = imu_sample(state0.rot, np.tile([0.0, 0.0, body.gravity_m_s2], (n, 1)), state0.w,
                      gyro_bias.x, np.zeros((n, 6)), sens)
    xs[:, K.X_GYRO:K.X_GYRO + 3] = imu0.gyro_b

    # --- channels: as run_raw
    full = level is RecordLevel.FULL
    ch: dict[str, Channel] = {}

    def add(name: str, rate_or_decim: float | int, width: int, decim: bool = False,
            slip_every: int = 0) -> None:
        d = int(rate_or_decim) if decim else params.decimation(float(rate_or_decim))
        ch[name] = Channel(decim=d, width=width, n=n, steps=steps, slip_every=slip_every)

    truth_hz = logr.truth_hz if full else logr.summary_hz
    add("truth", truth_hz, 21)
    add("truth_ref", truth_hz, 12)
    if full:
        add("est_att", logr.attitude_hz, 9)
        add("est_pos", logr.local_position_hz, 6)
        add("ref", logr.trajectory_setpoint_hz, 11)
        add("att_sp", logr.attitude_setpoint_hz, 11)
        add("gyro", logr.angular_velocity_hz, 3)
        add("act", logr.actuator_outputs_hz, 6, slip_every=logr.actuator_outputs_slip_every)
        add("rpm", logr.esc_status_hz, 6)
        add("fcu_acc", logr.acceleration_hz, 3)
        add("imu", sens.imu_rate_hz, 6)
        add("mocap", mocap_decim, 12, decim=True)

    aborted = np.full(n, np.nan)
    abort_reason = ""
    alive = np.ones(n, dtype=bool)
    steps_run = steps
    duct_steps = duct_table.tolist()
    due = {name: cc.schedule() for name, cc in ch.items()}
    truth_due = due["truth"]
    mocap_steps = [(k + 1) % mocap_decim == 0 for k in range(steps)]
    outer_decim = max(1, round(1.0 / (ctl_p.position_rate_hz * dt)))
    t_max_total = 4.0 * act.rotor_max_thrust_n
    record_fcu = _FcuRecorder(ch, due, n, t_max_total, dt, guided=False) if full else None
    rot_hat = xs[:, K.X_RHAT:K.X_RHAT + 9].reshape(n, 3, 3)
    out = _Views(rot_r=xs[:, K.X_ROTR:K.X_ROTR + 9].reshape(n, 3, 3), duct_frac=xs[:, K.X_FRAC],
                 thrust_n=xs[:, K.X_THRUST], command=xs[:, K.X_CMD:K.X_CMD + 6])
    imu = ImuSample(accel_b=xs[:, K.X_ACC:K.X_ACC + 3], gyro_b=xs[:, K.X_GYRO:K.X_GYRO + 3])
    acts = _Views(rpm=xs[:, K.X_RPM:K.X_RPM + 6])
    force_b = xs[:, K.X_FB:K.X_FB + 3]
    truth_src = xs[:, K.X_P:K.X_P + 21]  # p v R w contiguous; the body force follows later
    u_gain, u_gf, u_gt = (us[:, K.U_GAIN:K.U_GAIN + 6], us[:, K.U_GF:K.U_GF + 3],
                          us[:, K.U_GT:K.U_GT + 3])
    u_err, u_an, u_gb, u_gn = (us[:, K.U_ERR:K.U_ERR + 9], us[:, K.U_ANOISE:K.U_ANOISE + 3],
                               us[:, K.U_GBIAS:K.U_GBIAS + 3], us[:, K.U_GNOISE:K.U_GNOISE + 3])
    step = K.core_step
    for k in range(steps):
        estimator.deliver(k)
        new_err = None
        if k % dist_decim == 0 and k > 0:
            xd = dist_bank.draw()
            u_gain[...] = 1.0 + thrust_noise.step(xd[:, :6])
            u_gf[...] = gust_f.step(xd[:, 6:9])
            u_gt[...] = gust_t.step(xd[:, 9:12])
        if (k + 1) % slow_decim == 0:
            xsl = slow.draw()
            u_gb[...] = gyro_bias.step(xsl[:, :3])
            new_err = Estimator.error_matrix(att_err.step(xsl[:, 3:6]))
        if k % imu_decim == 0:
            imu_xi = fast.draw()
            u_an[...] = sens.accel_noise_m_s2 * imu_xi[:, :3]
            u_gn[...] = sens.gyro_noise_rad_s * imu_xi[:, 3:6]
        step(k, duct_steps[k], k % outer_decim == 0, k % 20 == 19, xs, us, ref12, c)
        if new_err is not None:  # the new EKF error applies from the next step's estimate
            u_err[...] = new_err.reshape(n, 9)
        estimator._step += 1
        est_hist[estimator._step % est_size] = estimator.p
        mocap_due = mocap_steps[k]
        if mocap_due:
            z = p_v + sens.mocap_pos_noise_m * mocap_noise.draw()
            estimator.capture(z, k + 1 + latency_steps, k + 1 + latency_steps - assumed_steps)
        tk = (k + 1) * dt
        if truth_due[k]:
            slot = ch["truth"].slot(tk)
            slot[:, 0:18] = truth_src[:, 0:18]
            slot[:, 18:21] = force_b
        if record_fcu is not None:
            record_fcu(k, tk, estimator, rot_hat, None, out, imu, acts)  # type: ignore[arg-type]
            if mocap_due:
                slot = ch["mocap"].slot(tk)
                slot[:, 0:3] = z
                slot[:, 3:12] = truth_src[:, 6:15]
        if (k + 1) % 10 == 0:
            if alive.any():
                bad, why = spec.abort(AbortInput(t=tk, state=state))
                new = bad & alive
                if new.any():
                    aborted[new] = tk
                    alive &= ~new
                    abort_reason = why
            elif tk >= float(np.max(aborted)) + ABORT_TAIL_S:
                steps_run = k + 1
                break
    names = ("truth_ref", "ref") if full else ("truth_ref",)
    for name in names:
        _record_reference(ch[name], due[name][:steps_run], ref, duct_table, dt)
    return RawBatch(spec=spec, mode=mode, seeds=seeds_t, params=params, channels=ch,
                    object_names=(), tracked=(), rig_names=(), schedule=schedule,
                    aborted_at_s=aborted, abort_reason=abort_reason, messages=[],
                    steps_run=steps_run, level=level)
