"""Simulator core: physics equilibria, controller equations, paper bands, determinism."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from sim_cache import simulate_cached

from ductam_logs.errors import SimError
from ductam_logs.model.trial import Mode, Task, VehicleParams
from ductam_logs.sim import SCENARIOS, simulate, simulate_batch, so3
from ductam_logs.sim.actuators import thrust_from_rpm
from ductam_logs.sim.controller import (
    attitude_error,
    attitude_from_acceleration,
    body_force_setpoint,
    decompose_acceleration,
    quad_mixer,
)
from ductam_logs.sim.dynamics import body_wrench
from ductam_logs.sim.params import DEFAULT_PARAMS, G_TO_N, SimParams, with_overrides
from ductam_logs.sim.runner import run_raw
from ductam_logs.sim.scenarios.base import ScenarioSpec
from ductam_logs.sim.trajectories import Hover, RefTable

QUIET = {
    "gust_force_std_n": 0.0, "gust_torque_std_n_m": 0.0, "thrust_noise_rel": 0.0,
    "accel_noise_m_s2": 0.0, "gyro_noise_rad_s": 0.0, "gyro_bias_std_rad_s": 0.0,
    "att_error_std_rad": 0.0, "mocap_pos_noise_m": 0.0,
}


def quiet_params(**extra: float) -> SimParams:
    return with_overrides(DEFAULT_PARAMS, {**QUIET, **extra})


@dataclass(frozen=True)
class ConstantAccel:
    """x accelerates at ``accel`` from rest after ``start_s`` (analytic reference)."""

    accel: float
    start_s: float = 0.5
    height: float = 1.0

    def sample(self, t: np.ndarray) -> RefTable:
        tau = np.maximum(t - self.start_s, 0.0)
        p = np.zeros((t.size, 3))
        v = np.zeros((t.size, 3))
        a = np.zeros((t.size, 3))
        p[:, 0] = 0.5 * self.accel * tau**2
        v[:, 0] = self.accel * tau
        a[:, 0] = np.where(t >= self.start_s, self.accel, 0.0)
        p[:, 2] = self.height
        return RefTable(t, p, v, a, np.zeros(t.size), np.zeros(t.size))


def spec_for(trajectory: object, duration: float) -> ScenarioSpec:
    return ScenarioSpec(name="test", task=Task.UNKNOWN, duration_s=duration,
                        initial_position_m=(0.0, 0.0, 1.0), trajectory=trajectory,  # type: ignore[arg-type]
                        abort=lambda a: (np.zeros(a.state.n, dtype=bool), ""))


# ---------------------------------------------------------------- parameters


def test_thrust_model_matches_the_paper_and_the_metrics() -> None:
    act = DEFAULT_PARAMS.actuators
    vp = VehicleParams()
    assert act.rotor_k_n_per_rpm2 == vp.rotor_thrust_n_per_rpm2
    assert act.duct_push_k_n_per_rpm2 == vp.duct_push_n_per_rpm2
    assert act.duct_max_rpm == vp.max_duct_rpm and act.rotor_max_rpm == vp.max_rotor_rpm
    assert act.duct_push_max_n / G_TO_N == pytest.approx(1367.0, abs=2.0)
    assert act.duct_pull_max_n / G_TO_N == pytest.approx(439.0, abs=2.0)
    assert DEFAULT_PARAMS.body.mass_kg == 0.987 and DEFAULT_PARAMS.body.duct_height_m == 0.01


def test_bad_parameters_scenarios_and_modes_are_sim_errors() -> None:
    with pytest.raises(SimError, match=r"close: disturbances\.gust_force_std_n") as unknown:
        with_overrides(DEFAULT_PARAMS, {"gust_force_std": 1.0})
    # a few close names, not the whole list of parameters (issue 15 item 16)
    assert len(str(unknown.value)) < 240 and "mass_kg" not in str(unknown.value)
    with pytest.raises(SimError, match=r"no_such_knob: unknown simulator parameter \(") as far:
        with_overrides(DEFAULT_PARAMS, {"no_such_knob": 1.0})
    assert "close:" not in str(far.value)
    with pytest.raises(SimError, match="expected a finite number"):
        with_overrides(DEFAULT_PARAMS, {"gust_force_std_n": -1.0})
    with pytest.raises(SimError, match="valid: figure8, force-rig") as err:
        simulate("tango", "duct")
    assert all(name in str(err.value) for name in SCENARIOS)
    with pytest.raises(SimError, match="valid: duct, quad"):
        simulate("figure8", "hover")
    with pytest.raises(SimError, match="duration_s"):
        simulate("figure8", "duct", duration_s=-1)
    assert {"figure8", "force-rig", "cart", "door", "drawer", "crate"} <= set(SCENARIOS)


# ---------------------------------------------------------------- model / controller equations


def test_body_wrench_follows_eq_1_3_4_and_the_mixer_inverts_it() -> None:
    body = DEFAULT_PARAMS.body
    rng = np.random.default_rng(1)
    thrust = rng.uniform(1.0, 6.0, (5, 6))
    w = body_wrench(thrust, body)
    s = math.sqrt(0.5) * body.arm_length_m
    t1, t2, t3, t4, t5, t6 = thrust.T
    np.testing.assert_allclose(w.force_b[:, 0], t5 + t6)
    np.testing.assert_allclose(w.force_b[:, 2], t1 + t2 + t3 + t4)
    np.testing.assert_allclose(w.torque_b[:, 0], s * (-t1 + t2 + t3 - t4))
    np.testing.assert_allclose(w.torque_b[:, 1], s * (-t1 - t2 + t3 + t4) + 0.01 * (t5 + t6))
    np.testing.assert_allclose(w.torque_b[:, 2], body.drag_torque_m * (-t1 + t2 - t3 + t4))
    rotor_only = thrust.copy()
    rotor_only[:, 4:] = 0.0
    wq = body_wrench(rotor_only, body)
    back = quad_mixer(wq.force_b[:, 2], wq.torque_b, body)
    np.testing.assert_allclose(back, thrust[:, :4], rtol=1e-12)


def test_decomposition_eq_11_13_on_a_known_vector() -> None:
    yaw = np.array([math.radians(30.0)])
    a_c = np.array([[1.0, 2.0, 9.81]])
    dec = decompose_acceleration(a_c, yaw, np.array([True]))
    c, s = math.cos(yaw[0]), math.sin(yaw[0])
    assert dec.a_duct[0] == pytest.approx(c * 1.0 + s * 2.0)
    # a_c = a_Q + a_D with a_D along x_d, a_Q orthogonal to x_d
    a_d = dec.a_duct[0] * np.array([c, s, 0.0])
    np.testing.assert_allclose(dec.a_quad[0] + a_d, a_c[0])
    assert dec.a_quad[0] @ np.array([c, s, 0.0]) == pytest.approx(0.0, abs=1e-12)
    # the flatness map of the residual has zero pitch and the reference yaw
    rot_r = attitude_from_acceleration(dec.a_quad, yaw, math.radians(45))
    roll, pitch, yaw_out = so3.euler_zyx(rot_r)[0]
    assert pitch == pytest.approx(0.0, abs=1e-12)
    assert yaw_out == pytest.approx(yaw[0])
    assert roll == pytest.approx(-math.atan2(-s * 1.0 + c * 2.0, 9.81), abs=1e-12)
    # quad mode: nothing to the ducts, and a_x needs pitch atan(a_x / g)
    dq = decompose_acceleration(np.array([[2.0, 0.0, 9.81]]), np.zeros(1), np.array([False]))
    assert dq.a_duct[0] == 0.0
    rq = attitude_from_acceleration(dq.a_quad, np.zeros(1), math.radians(45))
    assert so3.euler_zyx(rq)[0, 1] == pytest.approx(math.atan2(2.0, 9.81))
    # Eq. 9 at zero pitch: f_x,d = m a_duct
    rot = so3.mul_rot(so3.rot_z(yaw), so3.expm_so3(np.array([[0.1, 0.0, 0.0]])))
    f = body_force_setpoint(a_c, rot, 0.987)
    assert f[0, 0] == pytest.approx(0.987 * dec.a_duct[0])


def test_attitude_error_eq_10_of_a_known_rotation() -> None:
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    angle = 0.4
    rot_r = so3.rot_z(np.array([0.7]))
    rot = so3.mul_rot(rot_r, so3.expm_so3((angle * axis)[None, :]))
    e = attitude_error(rot_r, rot)[0]
    np.testing.assert_allclose(e, math.sin(angle) * axis, atol=1e-12)
    np.testing.assert_allclose(attitude_error(rot, rot), 0.0, atol=1e-15)


def test_so3_helpers_agree_with_the_frame_module() -> None:
    from ductam_logs.model.frames import euler_zyx_from_quat, matrix_from_quat

    rng = np.random.default_rng(3)
    rot = so3.expm_so3(rng.normal(0.0, 1.0, (20, 3)))
    q = so3.quat_from_rot(rot)
    np.testing.assert_allclose(matrix_from_quat(q), rot, atol=1e-12)
    np.testing.assert_allclose(euler_zyx_from_quat(q), so3.euler_zyx(rot), atol=1e-9)
    np.testing.assert_allclose(so3.rot_from_quat(q), rot, atol=1e-12)


# ---------------------------------------------------------------- closed loop


def test_hover_equilibrium_total_thrust_is_mg_and_the_state_stays_put() -> None:
    params = quiet_params()
    raw = run_raw(spec_for(Hover((0.0, 0.0, 1.0)), 4.0), Mode.DUCT, [0], params)
    t, d = raw.channels["truth"].run(0)
    p = d[:, 0:3]
    assert np.max(np.abs(p - [0.0, 0.0, 1.0])) < 1e-3
    assert np.max(np.abs(so3.euler_zyx(d[:, 6:15].reshape(-1, 3, 3))[:, :2])) < 1e-4
    _, rpm = raw.channels["rpm"].run(0)
    thrust = thrust_from_rpm(rpm, params.actuators)
    total = thrust[t.size // 2:, :4].sum(axis=1)  # rpm is at esc_status rate; second half
    mg = params.body.mass_kg * params.body.gravity_m_s2
    np.testing.assert_allclose(total, mg, rtol=2e-3)
    assert np.max(np.abs(thrust[:, 4:])) < 1e-6  # ducts idle in hover


def _push(mode: Mode, accel: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, SimParams]:
    params = quiet_params(duct_mode_switch_s=0.0)
    raw = run_raw(spec_for(ConstantAccel(accel), 4.0), mode, [0], params)
    t, d = raw.channels["truth"].run(0)
    _, rpm = raw.channels["rpm"].run(0)
    return t, d, rpm, params


def test_duct_push_gives_pure_x_acceleration_with_level_pitch() -> None:
    t, d, rpm, params = _push(Mode.DUCT, 2.0)
    late = t > 3.0
    v = d[:, 3:6]
    acc = np.gradient(v[late], t[late], axis=0).mean(axis=0)
    assert acc[0] == pytest.approx(2.0, rel=0.03)
    assert abs(acc[1]) < 0.01 and abs(acc[2]) < 0.02
    pitch = so3.euler_zyx(d[:, 6:15].reshape(-1, 3, 3))[:, 1]
    # held near zero (quad mode needs 11.5 deg for this); the rate integral removes the rest
    assert np.max(np.abs(np.degrees(pitch[late]))) < 0.5
    assert abs(pitch[-1]) < abs(pitch[late][0])
    # the duct force m a (about 2 N) makes h_d F a pitch moment that the rotors cancel
    thrust = thrust_from_rpm(rpm, params.actuators)[-1]
    fx = thrust[4] + thrust[5]
    assert fx == pytest.approx(params.body.mass_kg * 2.0 + 0.12 * v[-1, 0], rel=0.05)
    s = math.sqrt(0.5) * params.body.arm_length_m
    rotor_pitch_torque = s * (-thrust[0] - thrust[1] + thrust[2] + thrust[3])
    assert rotor_pitch_torque == pytest.approx(-params.body.duct_height_m * fx, rel=0.1)


def test_quad_push_needs_pitch_atan_a_over_g() -> None:
    t, d, rpm, params = _push(Mode.QUAD, 2.0)
    late = t > 3.0
    acc = np.gradient(d[late, 3:6], t[late], axis=0).mean(axis=0)
    assert acc[0] == pytest.approx(2.0, rel=0.03)
    pitch = so3.euler_zyx(d[:, 6:15].reshape(-1, 3, 3))[late, 1]
    drag = 0.12 * d[late, 3] / params.body.mass_kg  # the airframe drag adds a little
    expected = np.arctan2(2.0 + drag, params.body.gravity_m_s2)
    np.testing.assert_allclose(pitch, expected, atol=math.radians(0.3))
    assert np.max(np.abs(thrust_from_rpm(rpm, params.actuators)[:, 4:])) < 1e-9


# ---------------------------------------------------------------- the paper's figure-8


def _figure8_figures(mode: str) -> tuple[float, float]:
    # seed 1 is a typical run: seeds 0-9 give xy RMSE 4.9-6.8 / 5.0-7.0 cm and mean |pitch|
    # 0.58-0.70 / 1.84-2.27 deg (duct / quad), means 6.0 / 6.2 cm and 0.64 / 2.01 deg; it is
    # one of the paper check's seeds, so the session's cached run (tests/sim_cache.py) is used
    res = simulate_cached("figure8", mode, seed=1)
    pos = res.truth.frame("position")
    ref = res.truth.frame("reference")
    att = res.truth.frame("attitude")
    assert pos is not None and ref is not None and att is not None
    t = pos["t"].to_numpy()
    from ductam_logs.sim.scenarios import get_scenario

    lo, hi = get_scenario("figure8").tracking_window_s or (0.0, np.inf)
    sel = (t >= lo) & (t <= hi)
    err = pos[["x", "y"]].to_numpy()[sel] - ref[["x", "y"]].to_numpy()[sel]
    rmse = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    # the mocap sees the same: RMSE against the reference from the Vicon stream
    mocap = next(s for s in res.recording.mocap if s.kind.value == "position"
                 and s.body == "DuctAM")
    tm = mocap.data["t"].to_numpy()
    rx = np.interp(tm, t, ref["x"].to_numpy())
    ry = np.interp(tm, t, ref["y"].to_numpy())
    msel = (tm >= lo) & (tm <= hi)
    m_rmse = np.sqrt(np.mean((mocap.data["x"].to_numpy() - rx)[msel] ** 2
                             + (mocap.data["y"].to_numpy() - ry)[msel] ** 2))
    assert m_rmse == pytest.approx(rmse, rel=0.05)
    mean_pitch = float(np.degrees(np.mean(np.abs(att["pitch"].to_numpy()[sel]))))
    assert res.outcome.success
    return rmse, mean_pitch


def test_figure8_lands_in_the_papers_bands() -> None:
    rmse_d, pitch_d = _figure8_figures("duct")
    rmse_q, pitch_q = _figure8_figures("quad")
    assert 0.05 <= rmse_d <= 0.07 and 0.05 <= rmse_q <= 0.07   # paper 6.2 / 7.5 cm
    assert 0.45 <= pitch_d <= 0.9   # paper 0.69 deg
    assert 1.7 <= pitch_q <= 2.4    # paper 1.86 deg
    assert pitch_d < 0.5 * pitch_q


@pytest.mark.slow
def test_figure8_single_seeds_scatter_little() -> None:
    # the open-arena gusts are fast enough to average out within a run: over seeds 0-9 the
    # xy RMSE scatters by ~0.6 cm (sample std; it was ~1.0 cm with 1.2 s gusts and a 3 s EKF
    # error), no seed leaves 4.5-7.2 cm, and the duct mode is the better one on the mean
    duct = simulate_batch("figure8", "duct", range(10), results=False).summary
    quad = simulate_batch("figure8", "quad", range(10), results=False).summary
    rd, rq = duct["xy_rmse_m"].to_numpy(), quad["xy_rmse_m"].to_numpy()
    assert rd.std(ddof=1) < 0.0065 and rq.std(ddof=1) < 0.0070
    assert np.all((rd > 0.045) & (rd < 0.072)) and np.all((rq > 0.045) & (rq < 0.072))
    assert rd.mean() < rq.mean()
    # the duct-mode pitch is what the gusts were fitted to (docs/sim_calibration.md), so each
    # seed stays near it; the quad-mode pitch is a prediction, judged against the paper by the
    # check's claim band on the mean (claims.toml), so here only its seed scatter is bounded
    pd_, pq = duct["mean_abs_pitch_deg"].to_numpy(), quad["mean_abs_pitch_deg"].to_numpy()
    assert np.all(np.abs(pd_ - 0.69) <= 0.15)
    assert pq.std(ddof=1) < 0.25 and np.all(np.abs(pq - pq.mean()) <= 0.45)
    assert pq.mean() > 2 * pd_.mean()


# ---------------------------------------------------------------- determinism and batches


def _frames(res: object) -> list[np.ndarray]:
    from ductam_logs.sim.result import SimResult

    assert isinstance(res, SimResult)
    out = []
    for s in (*res.truth.streams, *res.recording.fcu, *res.recording.mocap, *res.recording.imu):
        out.append(s.data.select_dtypes("number").to_numpy())
    return out


def test_same_seed_same_trial_bit_for_bit_and_other_seed_differs() -> None:
    a = simulate("figure8", "duct", seed=7, duration_s=2.0)
    b = simulate("figure8", "duct", seed=7, duration_s=2.0)
    c = simulate("figure8", "duct", seed=8, duration_s=2.0)
    for x, y in zip(_frames(a), _frames(b), strict=True):
        np.testing.assert_array_equal(x, y)
    assert a.clocks == b.clocks and a.clocks != c.clocks
    kinds = [s.kind.value for s in (*a.truth.streams, *a.recording.fcu, *a.recording.mocap,
                                     *a.recording.imu)]
    for kind, x, z in zip(kinds, _frames(a), _frames(c), strict=True):
        if kind not in ("reference", "events"):  # the reference does not depend on the seed
            assert not np.array_equal(x, z), kind


def test_batch_equals_single_runs() -> None:
    seeds = [3, 11, 12]
    batch = simulate_batch("figure8", "quad", seeds, duration_s=2.0)
    assert list(batch.summary["seed"]) == seeds
    for seed, res in zip(seeds, batch.results, strict=True):
        single = simulate("figure8", "quad", seed=seed, duration_s=2.0)
        for x, y in zip(_frames(res), _frames(single), strict=True):
            np.testing.assert_array_equal(x, y)
    summary_only = simulate_batch("figure8", "quad", seeds, results=False, duration_s=2.0)
    assert summary_only.results == ()
    assert list(summary_only.summary["seed"]) == seeds


# ---------------------------------------------------------------- what the instruments record


def test_recording_rates_clocks_and_events() -> None:
    res = simulate("figure8", "duct", seed=5, duration_s=3.0)
    rates = {s.topic: 1.0 / np.median(np.diff(s.data["t"].to_numpy()))
             for s in res.recording.fcu if s.kind.value != "events"}
    assert rates["vehicle_attitude"] == pytest.approx(100.0)
    assert rates["vehicle_local_position"] == pytest.approx(50.0)
    assert rates["vehicle_angular_velocity"] == pytest.approx(250.0)
    assert rates["esc_status"] == pytest.approx(50.0)
    ev = next(s for s in res.recording.fcu if s.kind.value == "events").data
    modes = ev[ev["kind"] == "mode"]
    assert list(modes["text"]) == ["quad", "duct"]
    assert modes["t"].iloc[1] == pytest.approx(DEFAULT_PARAMS.controller.duct_mode_switch_s)
    clocks = res.clocks
    assert 20e6 <= clocks.ulog_boot_us_at_t0 <= 90e6
    assert 1_767_225_600 * 10**9 <= clocks.mcap_wall_ns_at_t0 < 1_798_761_600 * 10**9
    mocap = next(s for s in res.recording.mocap if s.kind.value == "position")
    tm = mocap.data["t"].to_numpy()
    assert tm[0] == pytest.approx(clocks.vicon_frame1_s)
    np.testing.assert_allclose(np.diff(tm), 0.01, atol=1e-9)
    assert mocap.body == res.recording.vehicle_subject == "DuctAM"
    # estimator output is not the truth, but close to it
    est = next(s for s in res.recording.fcu if s.topic == "vehicle_local_position").data
    truth = res.truth.frame("position")
    assert truth is not None
    tx = np.interp(est["t"], truth["t"], truth["x"])
    err = np.abs(est["x"].to_numpy() - tx)
    assert 0.0 < err.max() < 0.02


def test_aborted_runs_in_a_batch_equal_lone_runs() -> None:
    from ductam_logs.sim.build import iter_results

    spec = ScenarioSpec(
        name="test", task=Task.UNKNOWN, duration_s=4.0, initial_position_m=(0.0, 0.0, 1.0),
        trajectory=Hover((0.0, 0.0, 1.0)),
        abort=lambda a: (np.abs(a.state.p[:, 0]) > 0.004, "drifted 4 mm"))
    seeds = [21, 22, 23]
    batch = list(iter_results(run_raw(spec, Mode.QUAD, seeds, DEFAULT_PARAMS)))
    stops = []
    for seed, res in zip(seeds, batch, strict=True):
        alone = next(iter_results(run_raw(spec, Mode.QUAD, [seed], DEFAULT_PARAMS)))
        for x, y in zip(_frames(res), _frames(alone), strict=True):
            np.testing.assert_array_equal(x, y)
        assert not res.outcome.success and "drifted 4 mm" in res.outcome.reason
        pos = res.truth.frame("position")
        assert pos is not None
        stops.append(float(pos["t"].iloc[-1]))
    assert len(set(stops)) > 1  # the runs stopped at different times
