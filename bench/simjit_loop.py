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
import os
import sys
from collections.abc import Sequence

import numpy as np
import simjit_layout as sk

from ductam_logs.errors import SimError
from ductam_logs.model.trial import Mode
from ductam_logs.sim.actuators import Actuators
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


def _kernel() -> object:
    """The numba kernel module (JIT, cached), imported when first needed."""
    import simjit_kernel

    return simjit_kernel


def _run_chunk() -> object:
    """``run_chunk``: from the ahead-of-time build in ``$SIMJIT_AOT`` (bench/simjit_aot.py; no
    numba import) if set, else the JIT kernel's."""
    aot = os.environ.get("SIMJIT_AOT")
    if aot:
        sys.path.insert(0, aot)
        import simjit_aot_ext  # type: ignore[import-not-found]

        return simjit_aot_ext.run_chunk
    return _kernel().run_chunk  # type: ignore[attr-defined]


class _Views:
    """Attribute views of the packed state for the package's recorder (ControlOutput,
    ImuSample and Actuators lookalikes)."""

    def __init__(self, **kw: object) -> None:
        self.__dict__.update(kw)


def constants(params: SimParams) -> np.ndarray:
    """The kernel's constant vector (C_* layout), computed as the package's classes do."""
    body, act, ctl = params.body, params.actuators, params.controller
    dt = params.dt
    c = np.zeros(sk.C_WIDTH)
    c[sk.C_KP:sk.C_KP + 2] = ctl.kp_xy, ctl.kp_z
    c[sk.C_KV:sk.C_KV + 2] = ctl.kv_xy, ctl.kv_z
    c[sk.C_LIM] = ctl.max_accel_xy_m_s2
    c[sk.C_G] = body.gravity_m_s2
    c[sk.C_TANT] = math.tan(ctl.max_tilt_rad)
    c[sk.C_PUSH], c[sk.C_PULL] = ctl.duct_gain_push, ctl.duct_gain_pull
    c[sk.C_MASS] = body.mass_kg
    t_max = 4.0 * act.rotor_max_thrust_n
    c[sk.C_TLO], c[sk.C_THI] = ctl.min_thrust_frac * t_max, ctl.max_thrust_frac * t_max
    c[sk.C_NKR:sk.C_NKR + 3] = -np.array([ctl.k_r_rp, ctl.k_r_rp, ctl.k_r_yaw])
    c[sk.C_RLIM:sk.C_RLIM + 3] = ctl.max_rate_rp, ctl.max_rate_rp, ctl.max_rate_yaw
    c[sk.C_ILIM] = ctl.rate_int_limit
    c[sk.C_DT] = dt
    c[sk.C_DALPHA] = 1.0 - math.exp(-2.0 * math.pi * ctl.rate_d_lpf_hz * dt)
    c[sk.C_J:sk.C_J + 3] = body.inertia_kg_m2
    c[sk.C_RKP:sk.C_RKP + 3] = ctl.rate_kp_rp, ctl.rate_kp_rp, ctl.rate_kp_yaw
    c[sk.C_RKI:sk.C_RKI + 3] = ctl.rate_ki_rp, ctl.rate_ki_rp, ctl.rate_ki_yaw
    c[sk.C_RKD:sk.C_RKD + 3] = ctl.rate_kd_rp, ctl.rate_kd_rp, 0.0
    c[sk.C_SCALE:sk.C_SCALE + 3] = torque_scale(body)
    c[sk.C_RK], c[sk.C_IDLE] = act.rotor_k_n_per_rpm2, act.rotor_idle_rpm
    c[sk.C_RMAX], c[sk.C_DMAX] = act.rotor_max_rpm, act.duct_max_rpm
    c[sk.C_DEAD] = act.duct_deadband
    c[sk.C_ALPHA:sk.C_ALPHA + 4] = 1.0 - math.exp(-dt / act.rotor_tau_s)
    c[sk.C_ALPHA + 4:sk.C_ALPHA + 6] = 1.0 - math.exp(-dt / act.duct_tau_s)
    c[sk.C_DPUSHK], c[sk.C_DPULLK] = act.duct_push_k_n_per_rpm2, act.duct_pull_k_n_per_rpm2
    c[sk.C_DH], c[sk.C_CD] = body.duct_height_m, body.linear_drag_n_per_m_s
    jx, jy, jz = body.inertia_kg_m2
    c[sk.C_GYRO:sk.C_GYRO + 3] = jz - jy, jx - jz, jy - jx
    sens = params.sensors
    mocap_dt = params.decimation(sens.mocap_rate_hz) * dt
    c[sk.C_EKP], c[sk.C_EKV] = sens.est_pos_gain * mocap_dt, sens.est_vel_gain * mocap_dt
    c[sk.C_MSTD] = sens.mocap_pos_noise_m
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
    xs = np.zeros((n, sk.X_WIDTH))
    us = np.zeros((n, sk.U_WIDTH))
    state0 = hover_state(n, spec.initial_position_m, spec.initial_yaw_rad)
    xs[:, sk.X_P:sk.X_P + 3] = state0.p
    xs[:, sk.X_R:sk.X_R + 9] = state0.rot.reshape(n, 9)
    hover_each = body.mass_kg * body.gravity_m_s2 / 4.0
    xs[:, sk.X_RPM:sk.X_RPM + 6] = Actuators.at_rest(n, act, dt, hover_each).rpm
    xs[:, sk.X_EP:sk.X_EP + 3] = state0.p
    c = constants(params)
    p_v, v_v, w_v = (xs[:, sk.X_P:sk.X_P + 3], xs[:, sk.X_V:sk.X_V + 3], xs[:, sk.X_W:sk.X_W + 3])
    rot_v = xs[:, sk.X_R:sk.X_R + 9].reshape(n, 3, 3)
    state = VehicleState(p=p_v, v=v_v, rot=rot_v, w=w_v)
    mocap_decim = params.decimation(sens.mocap_rate_hz)
    latency_steps = max(0, round(sens.mocap_latency_s / dt))
    assumed_steps = max(0, round(sens.mocap_delay_comp_s / dt))
    estimator = Estimator(state0.p, state0.v, body.gravity_m_s2, sens.est_pos_gain,
                          sens.est_vel_gain, mocap_decim * dt,
                          history_steps=max(latency_steps, assumed_steps))
    estimator.p = xs[:, sk.X_EP:sk.X_EP + 3]  # the kernel predicts in place
    estimator.v = xs[:, sk.X_EV:sk.X_EV + 3]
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
    us[:, sk.U_GAIN:sk.U_GAIN + 6] = 1.0 + thrust_noise.x
    us[:, sk.U_GF:sk.U_GF + 3] = gust_f.x
    us[:, sk.U_GT:sk.U_GT + 3] = gust_t.x
    us[:, sk.U_ERR:sk.U_ERR + 9] = Estimator.error_matrix(att_err.x).reshape(n, 9)
    us[:, sk.U_GBIAS:sk.U_GBIAS + 3] = gyro_bias.x
    imu0 = imu_sample(state0.rot, np.tile([0.0, 0.0, body.gravity_m_s2], (n, 1)), state0.w,
                      gyro_bias.x, np.zeros((n, 6)), sens)
    xs[:, sk.X_GYRO:sk.X_GYRO + 3] = imu0.gyro_b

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
    rot_hat = xs[:, sk.X_RHAT:sk.X_RHAT + 9].reshape(n, 3, 3)
    out = _Views(rot_r=xs[:, sk.X_ROTR:sk.X_ROTR + 9].reshape(n, 3, 3), duct_frac=xs[:, sk.X_FRAC],
                 thrust_n=xs[:, sk.X_THRUST], command=xs[:, sk.X_CMD:sk.X_CMD + 6])
    imu = ImuSample(accel_b=xs[:, sk.X_ACC:sk.X_ACC + 3], gyro_b=xs[:, sk.X_GYRO:sk.X_GYRO + 3])
    acts = _Views(rpm=xs[:, sk.X_RPM:sk.X_RPM + 6])
    force_b = xs[:, sk.X_FB:sk.X_FB + 3]
    truth_src = xs[:, sk.X_P:sk.X_P + 21]  # p v R w contiguous; the body force follows later
    u_gain, u_gf, u_gt = (us[:, sk.U_GAIN:sk.U_GAIN + 6], us[:, sk.U_GF:sk.U_GF + 3],
                          us[:, sk.U_GT:sk.U_GT + 3])
    u_err, u_an, u_gb, u_gn = (us[:, sk.U_ERR:sk.U_ERR + 9], us[:, sk.U_ANOISE:sk.U_ANOISE + 3],
                               us[:, sk.U_GBIAS:sk.U_GBIAS + 3], us[:, sk.U_GNOISE:sk.U_GNOISE + 3])
    step = _kernel().core_step  # type: ignore[attr-defined]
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


#: Columns of the packed state each recorded stream takes (as run_raw / _FcuRecorder write them).
_STREAM_COLS = {
    "truth": [*range(sk.X_P, sk.X_W + 3), *range(sk.X_FB, sk.X_FB + 3)],
    "est_att": list(range(sk.X_RHAT, sk.X_RHAT + 9)),
    "est_pos": list(range(sk.X_EP, sk.X_EV + 3)),
    "att_sp": [*range(sk.X_ROTR, sk.X_ROTR + 9), sk.X_FRAC, sk.X_THRUST],
    "gyro": list(range(sk.X_GYRO, sk.X_GYRO + 3)),
    "act": list(range(sk.X_CMD, sk.X_CMD + 6)),
    "rpm": list(range(sk.X_RPM, sk.X_RPM + 6)),
    "fcu_acc": list(range(sk.X_ACC, sk.X_ACC + 3)),
    "imu": [*range(sk.X_ACC, sk.X_ACC + 3), *range(sk.X_GYRO, sk.X_GYRO + 3)],
    "mocap": [*range(sk.X_Z, sk.X_Z + 3), *range(sk.X_R, sk.X_R + 9)],
}


def _held(due: np.ndarray, inclusive: bool) -> np.ndarray:
    """Index of the value held at each step of a chunk: 0 = the value before the chunk, j = the
    j-th update in it (updates at the steps where ``due``; ``inclusive``: an update applies at
    its own step already)."""
    idx = np.cumsum(due)
    return idx if inclusive else idx - due


def run_raw_chunked(spec: ScenarioSpec, mode: Mode, seeds: Sequence[int], params: SimParams,
                    level: RecordLevel = RecordLevel.FULL, duration_s: float | None = None,
                    chunk_steps: int = 0) -> RawBatch:
    """``run_raw`` (no guidance, no objects) in chunks of steps, each ONE numba call
    (:func:`simjit_kernel.run_chunk`): the noise of a chunk drawn first (the package's
    NoiseBank / GaussMarkov, in the same order per bank), the streams cut out of the chunk's
    state history afterwards, the abort rule checked on it at the same steps."""
    seeds_t = tuple(int(s) for s in seeds)
    n = len(seeds_t)
    dt = params.dt
    dur = spec.duration_s if duration_s is None else float(duration_s)
    steps = round(dur / dt)
    chunk = chunk_steps or max(20, min(2000, (400_000 // (n * sk.X_WIDTH)) // 20 * 20))
    body, act, ctl_p, sens, dist, logr = (params.body, params.actuators, params.controller,
                                          params.sensors, params.disturbances, params.logging)
    ctx = ScenarioContext(n=n, seeds=seeds_t, mode=mode, params=params)
    if spec.guidance is not None or tuple(spec.interactions(ctx)):
        raise SimError("study", "run_raw_chunked: no guidance, no objects")
    t_steps = np.arange(steps, dtype=np.float64) * dt
    ref = spec.trajectory.sample(t_steps)
    schedule = tuple(spec.mode_schedule(mode, params))
    duct_table = _schedule_table(schedule, steps, dt)
    ref12 = np.empty((steps, 12))
    ref12[:, 0:3], ref12[:, 3:6], ref12[:, 6:9] = ref.p, ref.v, ref.a
    ref12[:, 9], ref12[:, 10], ref12[:, 11] = ref.yaw, ref.yaw_rate, np.nan

    xs = np.zeros((n, sk.X_WIDTH))
    state0 = hover_state(n, spec.initial_position_m, spec.initial_yaw_rad)
    xs[:, sk.X_P:sk.X_P + 3] = state0.p
    xs[:, sk.X_R:sk.X_R + 9] = state0.rot.reshape(n, 9)
    hover_each = body.mass_kg * body.gravity_m_s2 / 4.0
    xs[:, sk.X_RPM:sk.X_RPM + 6] = Actuators.at_rest(n, act, dt, hover_each).rpm
    xs[:, sk.X_EP:sk.X_EP + 3] = state0.p
    c = constants(params)
    mocap_decim = params.decimation(sens.mocap_rate_hz)
    latency_steps = max(0, round(sens.mocap_latency_s / dt))
    assumed_steps = max(0, round(sens.mocap_delay_comp_s / dt))
    est_size = max(1, max(latency_steps, assumed_steps)) + 2  # as Estimator's history
    est_ring = np.repeat(state0.p[None, :, :], est_size, axis=0)
    zq = np.zeros((latency_steps + 2, n, 3))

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
    imu0 = imu_sample(state0.rot, np.tile([0.0, 0.0, body.gravity_m_s2], (n, 1)), state0.w,
                      gyro_bias.x, np.zeros((n, 6)), sens)
    xs[:, sk.X_GYRO:sk.X_GYRO + 3] = imu0.gyro_b
    # the held values before the next chunk: row 0 of each chunk's update table
    held_dist = np.concatenate([1.0 + thrust_noise.x, gust_f.x, gust_t.x], axis=1)
    held_gb = gyro_bias.x
    held_err = Estimator.error_matrix(att_err.x).reshape(n, 9)
    held_noise = np.zeros((n, 6))  # accel 3, gyro 3: drawn at step 0 before first use
    held_mxi = np.zeros((n, 3))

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
    due = {name: np.asarray(cc.schedule(), dtype=bool) for name, cc in ch.items()}
    recorded = [name for name in ch if name in _STREAM_COLS]
    cols = {name: np.asarray(_STREAM_COLS[name]) for name in recorded}
    t_max_total = 4.0 * act.rotor_max_thrust_n
    ks_all = np.arange(steps)
    dist_due = (ks_all % dist_decim == 0) & (ks_all > 0)
    slow_due = (ks_all + 1) % slow_decim == 0
    imu_due = ks_all % imu_decim == 0
    mocap_due = (ks_all + 1) % mocap_decim == 0
    outer_decim = max(1, round(1.0 / (ctl_p.position_rate_hz * dt)))

    aborted = np.full(n, np.nan)
    abort_reason = ""
    alive = np.ones(n, dtype=bool)
    steps_run = steps
    useq = np.empty((chunk, n, sk.U_WIDTH))
    run_chunk = _run_chunk()
    hx = np.empty((chunk, n, sk.X_WIDTH))
    for k0 in range(0, steps, chunk):
        k1 = min(steps, k0 + chunk)
        m = k1 - k0
        sl = slice(k0, k1)
        # the chunk's noise, bank by bank in draw order, then held per step
        dd = dist_due[sl]
        tab = [held_dist]
        for _ in range(int(dd.sum())):
            xd = dist_bank.draw()
            tab.append(np.concatenate([1.0 + thrust_noise.step(xd[:, :6]),
                                       gust_f.step(xd[:, 6:9]), gust_t.step(xd[:, 9:12])], 1))
        held_dist = tab[-1]
        useq[:m, :, sk.U_GAIN:sk.U_GAIN + 12] = np.stack(tab)[_held(dd, True)]
        sd = slow_due[sl]
        gb, er = [held_gb], [held_err]
        for _ in range(int(sd.sum())):
            xsl = slow.draw()
            gb.append(gyro_bias.step(xsl[:, :3]))
            er.append(Estimator.error_matrix(att_err.step(xsl[:, 3:6])).reshape(n, 9))
        held_gb, held_err = gb[-1], er[-1]
        useq[:m, :, sk.U_GBIAS:sk.U_GBIAS + 3] = np.stack(gb)[_held(sd, True)]
        useq[:m, :, sk.U_ERR:sk.U_ERR + 9] = np.stack(er)[_held(sd, False)]
        idd = imu_due[sl]
        nz = [held_noise]
        for _ in range(int(idd.sum())):
            xi = fast.draw()
            nz.append(np.concatenate([sens.accel_noise_m_s2 * xi[:, :3],
                                      sens.gyro_noise_rad_s * xi[:, 3:6]], 1))
        held_noise = nz[-1]
        nzs = np.stack(nz)[_held(idd, True)]
        useq[:m, :, sk.U_ANOISE:sk.U_ANOISE + 3] = nzs[:, :, 0:3]
        useq[:m, :, sk.U_GNOISE:sk.U_GNOISE + 3] = nzs[:, :, 3:6]
        md = mocap_due[sl]
        mx = [held_mxi] + [mocap_noise.draw() for _ in range(int(md.sum()))]
        held_mxi = mx[-1]
        useq[:m, :, sk.U_MXI:sk.U_MXI + 3] = np.stack(mx)[_held(md, True)]
        run_chunk(k0, k1, outer_decim, latency_steps, assumed_steps, duct_table, mocap_due,
                    xs, useq, ref12, c, est_ring, zq, hx)
        # the abort rule at the same steps as run_raw
        stop = k1
        for k in range(k0 + (9 - k0 % 10) % 10, k1, 10):
            tk = (k + 1) * dt
            h = hx[k - k0]
            if alive.any():
                st = VehicleState(p=h[:, sk.X_P:sk.X_P + 3], v=h[:, sk.X_V:sk.X_V + 3],
                                  rot=h[:, sk.X_R:sk.X_R + 9].reshape(n, 3, 3),
                                  w=h[:, sk.X_W:sk.X_W + 3])
                bad, why = spec.abort(AbortInput(t=tk, state=st))
                new = bad & alive
                if new.any():
                    aborted[new] = tk
                    alive &= ~new
                    abort_reason = why
            elif tk >= float(np.max(aborted)) + ABORT_TAIL_S:
                stop = steps_run = k + 1
                break
        # the streams of the steps run
        for name in recorded:
            ks = np.flatnonzero(due[name][k0:stop]) + k0
            if ks.size == 0:
                continue
            cc = ch[name]
            rows = hx[ks - k0][:, :, cols[name]]
            if name == "att_sp":
                rows[:, :, 10] /= t_max_total
            tk_arr = (ks + 1).astype(np.float64) * dt
            cc.t[cc.count:cc.count + ks.size] = tk_arr - dt if name == "act" else tk_arr
            cc.data[cc.count:cc.count + ks.size] = rows
            cc.count += ks.size
        if stop < k1 or steps_run < steps:
            break
    names = ("truth_ref", "ref") if full else ("truth_ref",)
    for name in names:
        _record_reference(ch[name], due[name][:steps_run].tolist(), ref, duct_table, dt)
    return RawBatch(spec=spec, mode=mode, seeds=seeds_t, params=params, channels=ch,
                    object_names=(), tracked=(), rig_names=(), schedule=schedule,
                    aborted_at_s=aborted, abort_reason=abort_reason, messages=[],
                    steps_run=steps_run, level=level)
