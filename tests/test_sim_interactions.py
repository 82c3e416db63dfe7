"""The interaction experiments of the simulator: object physics against analytic results
(scripted vehicle states, no controller), then the scenario outcomes in both modes.

The scenario tests simulate (a few seconds of wall time each) and are marked ``slow``.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from ductam_logs.model.trial import Mode
from ductam_logs.sim.contact import FaceContact, FrontHead, coulomb_step, face_contact
from ductam_logs.sim.interaction import VehicleState
from ductam_logs.sim.objects import (
    G0,
    Cart,
    CartParams,
    Crate,
    CrateParams,
    Door,
    DoorParams,
    Drawer,
    DrawerParams,
    RailRig,
    RailRigParams,
    RigKind,
)
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.scenarios.interaction_common import PushGuidance

DT = 0.002
HEAD = FrontHead()
K_POINT = FaceContact().k_n_per_m
N_POINTS = HEAD.points_b().shape[0]


def level_vehicle(x: float, y: float = 0.0, z: float = 0.6, yaw: float = 0.0,
                  n: int = 1) -> VehicleState:
    """A vehicle at rest, level, at (x, y, z) with ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return VehicleState(p=np.tile([x, y, z], (n, 1)).astype(float), v=np.zeros((n, 3)),
                        rot=np.tile(rot, (n, 1, 1)), w=np.zeros((n, 3)))


# --------------------------------------------------------------------------- contact basics
def test_coulomb_stiction_holds_below_breakaway_and_slides_above() -> None:
    v0 = np.zeros(3)
    force = np.array([5.9, 6.1, -6.1])
    v1 = coulomb_step(v0, force, 2.0, 6.0, 4.0, 0.01)
    assert v1[0] == 0.0
    assert v1[1] == pytest.approx((6.1 - 4.0) / 2.0 * 0.01)
    assert v1[2] == pytest.approx(-(6.1 - 4.0) / 2.0 * 0.01)
    # moving and unpushed: kinetic friction decelerates, and never reverses the motion
    v2 = coulomb_step(np.array([0.1, 0.001]), np.zeros(2), 2.0, 6.0, 4.0, 0.01)
    assert v2[0] == pytest.approx(0.1 - 2.0 * 0.01)
    assert v2[1] == 0.0


def test_face_contact_is_compressive_only_and_friction_capped() -> None:
    n = 1
    origin = np.zeros((n, 3))
    normal = np.array([[-1.0, 0.0, 0.0]])
    u_ax, v_ax = np.array([[0.0, 1.0, 0.0]]), np.array([[0.0, 0.0, 1.0]])
    params = FaceContact(k_n_per_m=1000.0, c_n_s_per_m=0.0, mu=0.5)
    x = np.array([[[0.01, 0.0, 0.0], [-0.01, 0.0, 0.0], [0.01, 0.0, 0.0]]])
    v = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    f = face_contact(x, v, origin, normal, u_ax, 0.5, v_ax, 0.5, np.zeros_like(v), params)
    assert f[0, 0] == pytest.approx([-10.0, 0.0, 0.0])       # 1 cm in: 10 N outward
    assert np.all(f[0, 1] == 0.0)                             # in front of the face: nothing
    assert f[0, 2, 0] == pytest.approx(-10.0)
    assert f[0, 2, 1] == pytest.approx(-0.5 * 10.0)           # sliding: mu N against it


# --------------------------------------------------------------------------------- cart
def _cart_push(depth: float, steps: int, params: CartParams) -> tuple[Cart, float]:
    cart = Cart(1, params)
    x_face = params.rear_x_m
    veh = level_vehicle(x_face - HEAD.x_m + depth)
    force = 0.0
    for _ in range(steps):
        w = cart.step(0.0, DT, veh)
        force = -float(w.force_w[0, 0])
        veh.p[:, 0] = cart.face_x() - HEAD.x_m + depth  # the vehicle keeps pressing
    return cart, force


def test_cart_breaks_away_exactly_above_its_static_friction() -> None:
    params = CartParams(mass_kg=5.0, breakaway_n=6.0, rolling_n=4.0, rear_x_m=0.5)
    below = 5.9 / (N_POINTS * K_POINT)  # all five pad points pressed in by this depth
    above = 6.1 / (N_POINTS * K_POINT)
    cart, f = _cart_push(below, 200, params)
    assert f == pytest.approx(5.9, rel=1e-9)
    assert cart.x[0] == 0.0 and cart.v[0] == 0.0
    cart, f = _cart_push(above, 1, params)
    assert f == pytest.approx(6.1, rel=1e-9)
    assert cart.v[0] == pytest.approx((6.1 - 4.0) / 5.0 * DT, rel=1e-9)


def test_cart_reaction_on_the_vehicle_is_opposite_and_level() -> None:
    params = CartParams(mass_kg=5.0, breakaway_n=60.0, rolling_n=4.0, rear_x_m=0.5)
    cart = Cart(1, params)
    w = cart.step(0.0, DT, level_vehicle(0.5 - HEAD.x_m + 0.002))
    assert w.in_contact[0]
    assert w.force_w[0, 0] == pytest.approx(-N_POINTS * K_POINT * 0.002)
    # a flush pad centred on the ducts' line: the pitching moment is the reaction x h_d
    assert w.torque_b[0, 1] == pytest.approx(-w.force_w[0, 0] * -HEAD.z_center_m, abs=1e-12)
    assert w.torque_b[0, 2] == pytest.approx(0.0, abs=1e-12)


# --------------------------------------------------------------------------------- rope
def test_rope_transmits_only_tension() -> None:
    params = DrawerParams(mass_kg=3.0, static_n=3.0, kinetic_n=2.0,
                          handle_m=(0.0, 0.0, 0.75), rope_length_m=0.45, rope_c_n_s_per_m=0.0)
    taut_x = params.rope_length_m + HEAD.x_m  # CoM distance at which the rope is just taut
    # vehicle facing the handle (yaw pi), rope slack by 1 cm, vehicle moving toward it
    drawer = Drawer(1, params)
    veh = level_vehicle(taut_x - 0.01, z=0.75 - HEAD.z_center_m, yaw=math.pi)
    veh.v[:, 0] = -0.5
    w = drawer.step(0.0, DT, veh)
    assert not w.in_contact[0] and np.all(w.force_w == 0.0) and np.all(w.torque_b == 0.0)
    assert drawer.v[0] == 0.0
    # stretched by 5 mm: tension k x stretch, pulling the vehicle toward the handle (-x)
    veh = level_vehicle(taut_x + 0.005, z=0.75 - HEAD.z_center_m, yaw=math.pi)
    w = drawer.step(0.0, DT, veh)
    assert w.in_contact[0]
    assert drawer.tension[0] == pytest.approx(params.rope_k_n_per_m * 0.005, rel=1e-6)
    assert w.force_w[0] == pytest.approx([-drawer.tension[0], 0.0, 0.0], abs=1e-9)
    assert drawer.v[0] == 0.0  # 2 N < 3 N breakaway
    veh = level_vehicle(taut_x + 0.01, z=0.75 - HEAD.z_center_m, yaw=math.pi)
    drawer.step(0.0, DT, veh)  # 4 N > 3 N: it slides toward the vehicle
    assert drawer.v[0] == pytest.approx((4.0 - 2.0) / 3.0 * DT, rel=1e-6)


# --------------------------------------------------------------------------------- door
def test_door_follows_inertia_torque_and_damping() -> None:
    params = DoorParams(hinge_xy_m=(0.8, -0.4), open_rad=math.radians(40.0), friction_n_m=0.2,
                        damping_n_m_s=2.0)
    door = Door(1, params)
    door.rate[:] = -0.3  # closing, no contact: I a' = -c w - friction sign(w)
    w = door.step(0.0, DT, level_vehicle(-2.0))
    assert not w.in_contact[0]
    expect = -0.3 + (2.0 * 0.3 + 0.2) / params.inertia_kg_m2 * DT
    assert door.rate[0] == pytest.approx(expect, rel=1e-12)
    # pushed by the pad: the torque of the contact forces about the hinge drives it
    door = Door(1, params)
    a = params.open_rad
    s_pt = 0.6
    pt = np.array([0.8 - s_pt * math.sin(a), -0.4 + s_pt * math.cos(a)])
    yaw = a
    centre = pt - (HEAD.x_m - 0.003) * np.array([math.cos(yaw), math.sin(yaw)])
    veh = level_vehicle(float(centre[0]), float(centre[1]), z=0.8 - HEAD.z_center_m, yaw=yaw)
    w = door.step(0.0, DT, veh)
    assert w.in_contact[0]
    f_door = -w.force_w[0]
    tau = -s_pt * math.cos(a) * f_door[0] - s_pt * math.sin(a) * f_door[1]  # (r x f)_z
    assert tau < -0.2  # closing torque
    expect = (tau + params.friction_n_m) / params.inertia_kg_m2 * DT
    assert door.rate[0] == pytest.approx(expect, rel=1e-3)


def test_door_stops_and_latches_at_the_shut_position() -> None:
    door = Door(1, DoorParams(hinge_xy_m=(0.8, -0.4), open_rad=0.001, friction_n_m=0.0,
                              damping_n_m_s=0.0))
    door.rate[:] = -1.0
    door.step(0.0, DT, level_vehicle(-2.0))
    assert door.shut[0] and door.angle[0] == 0.0 and door.rate[0] == 0.0


# -------------------------------------------------------------------------------- crate
def _crate_under_push(force: float, steps: int = 100) -> Crate:
    params = CrateParams(mass_kg=2.4, width_m=0.30, height_m=0.45, front_x_m=0.80)
    crate = Crate(1, params)
    depth = force / (N_POINTS * K_POINT)
    veh = level_vehicle(0.80 - 0.30 - HEAD.x_m + depth, z=0.40)
    for _ in range(steps):
        crate.step(0.0, DT, veh)
    return crate


def test_crate_topples_only_when_the_push_moment_beats_gravity() -> None:
    h = 0.40 + HEAD.z_center_m
    f_topple = 2.4 * 9.81 * 0.15 / h
    assert _crate_under_push(0.98 * f_topple).tilt[0] == 0.0
    crate = _crate_under_push(1.05 * f_topple, steps=1)
    i_edge = 2.4 * (0.30**2 + 0.45**2) / 3.0
    expect = (1.05 * f_topple * h - 2.4 * 9.81 * 0.15) / i_edge * DT
    assert crate.rate[0] == pytest.approx(expect, rel=1e-6)


def test_crate_falls_past_its_balance_angle_without_a_push() -> None:
    crate = Crate(1, CrateParams(mass_kg=2.4, width_m=0.30, height_m=0.45, front_x_m=0.80))
    crate.tilt[:] = crate.params.balance_rad + 0.01
    veh = level_vehicle(-1.0)
    for _ in range(1000):
        crate.step(0.0, DT, veh)
    assert crate.tilt[0] == pytest.approx(math.pi / 2)
    crate = Crate(1, crate.params)
    crate.tilt[:] = crate.params.balance_rad - 0.01
    for _ in range(1000):
        crate.step(0.0, DT, veh)
    assert crate.tilt[0] == 0.0  # falls back onto its base


# ---------------------------------------------------------------------------------- rigs
def test_stand_reads_push_and_pull_scale_only_push() -> None:
    stand = RailRig(2, RailRigParams(kind=RigKind.STAND, filter_s=1e-6, resolution_n=1e-9))
    veh = level_vehicle(0.0, z=0.3, n=2)
    veh.p[0, 0] = 0.0005   # pushed forward 0.5 mm
    veh.p[1, 0] = -0.0002  # pulled back 0.2 mm
    w = stand.step(0.0, DT, veh)
    reading = stand.force_reading()
    k = stand.params.sensor_k_n_per_m
    assert reading[:, 0] == pytest.approx([k * 0.0005, -k * 0.0002], rel=1e-6)
    assert w.force_w[:, 0] == pytest.approx([-k * 0.0005, k * 0.0002], rel=1e-6)
    assert np.all(np.isnan(reading[:, 1:]))
    scale = RailRig(2, RailRigParams(kind=RigKind.SCALE, filter_s=1e-6, calibration=1.0037))
    veh.p[0, 0] = scale.params.gap_m + 0.0005
    scale.step(0.0, DT, veh)
    reading = scale.force_reading()
    grams = reading[:, 0] / G0 * 1e3
    assert grams[0] == pytest.approx(round(1.0037 * k * 0.0005 / G0 * 1e3), abs=1e-9)  # whole g
    assert grams[1] == 0.0                                     # a scale cannot pull


def test_rail_holds_lateral_and_attitude() -> None:
    rig = RailRig(1, RailRigParams(kind=RigKind.STAND))
    veh = level_vehicle(0.0, y=0.01, z=0.29)
    veh.rot = np.tile(np.array([[math.cos(0.01), 0.0, math.sin(0.01)], [0.0, 1.0, 0.0],
                                [-math.sin(0.01), 0.0, math.cos(0.01)]]), (1, 1, 1))
    w = rig.step(0.0, DT, veh)
    assert w.force_w[0, 1] < 0.0 and w.force_w[0, 2] > 0.0
    assert w.torque_b[0, 1] < 0.0  # pitched nose-down by 0.01 rad: restoring nose-up torque


# ------------------------------------------------------------------------ scenario outcomes
@cache
def _run(scenario: str, mode: str, seed: int = 0) -> SimResult:
    from sim_cache import simulate_cached

    return simulate_cached(scenario, mode, seed=seed)


def _main_contact(result: SimResult) -> tuple[float, float]:
    from ductam_logs.sim.scenarios.interaction_common import merged_contact

    c = merged_contact(result.outcome.contacts)
    assert c is not None, result.outcome.reason
    return c.start_s, c.end_s


def _pitch(result: SimResult) -> tuple[np.ndarray, np.ndarray]:
    att = result.truth.frame("attitude", body="vehicle")
    assert att is not None
    return att["t"].to_numpy(), att["pitch"].to_numpy()


def _object_x(result: SimResult, body: str) -> tuple[np.ndarray, np.ndarray]:
    pos = result.truth.frame("position", body=body)
    assert pos is not None
    return pos["t"].to_numpy(), pos["x"].to_numpy()


MG = 0.987 * 9.81


@pytest.mark.slow
def test_force_rig_stand_push_and_pull_maxima() -> None:
    out = _run("force-rig", "duct").outcome
    assert out.success, out.reason
    assert out.max_push_force_n is not None and out.max_pull_force_n is not None
    assert out.max_push_force_n / G0 * 1e3 == pytest.approx(1367.0, rel=0.01)
    assert out.max_pull_force_n / G0 * 1e3 == pytest.approx(439.0, rel=0.01)
    assert math.degrees(math.atan2(out.max_push_force_n, MG)) == pytest.approx(54.3, abs=0.5)
    assert math.degrees(math.atan2(out.max_pull_force_n, MG)) == pytest.approx(24.0, abs=0.5)
    rig = _run("force-rig", "duct").recording.rig
    assert len(rig) == 1 and rig[0].body == RigKind.STAND


@pytest.mark.slow
def test_force_rig_scale_reads_slightly_more_than_the_stand() -> None:
    scale = _run("force-rig-scale", "duct")
    stand = _run("force-rig", "duct").outcome
    out = scale.outcome
    assert out.success, out.reason
    assert out.max_push_force_n is not None and stand.max_push_force_n is not None
    assert out.max_push_force_n / G0 * 1e3 == pytest.approx(1372.0, rel=0.01)
    assert out.max_pull_force_n is None
    assert out.max_push_force_n > stand.max_push_force_n
    grams = scale.recording.rig[0].data["fx"].to_numpy() / G0 * 1e3
    assert np.allclose(grams, np.round(grams), atol=1e-6)  # whole grams, as a scale shows
    t = scale.recording.rig[0].data["t"].to_numpy()
    assert np.median(np.diff(t)) == pytest.approx(0.1, abs=1e-9)  # read at 10 Hz


@pytest.mark.slow
def test_force_rig_quad_mode_cannot_push_on_the_rail() -> None:
    out = _run("force-rig", "quad").outcome
    assert not out.success
    assert out.max_push_force_n is not None and out.max_push_force_n < 0.5


@pytest.mark.slow
def test_cart_duct_pushes_it_about_two_metres_level() -> None:
    res = _run("cart", "duct")
    out = res.outcome
    assert out.success, out.reason
    start, end = _main_contact(res)
    assert end - start >= 4.0
    assert out.object_displacement_m is not None and 1.5 <= out.object_displacement_m <= 2.5
    t, pitch = _pitch(res)
    during = (t >= start) & (t <= end)
    assert math.degrees(float(np.mean(np.abs(pitch[during])))) < 3.0


@pytest.mark.slow
def test_cart_quad_does_not_move_it_and_goes_unstable() -> None:
    res = _run("cart", "quad")
    out = res.outcome
    assert not out.success
    assert out.object_displacement_m is not None and abs(out.object_displacement_m) < 0.05
    assert math.degrees(out.max_abs_pitch_rad) > 20.0
    assert "unstable" in out.reason  # the pitch ran away and the kill rule stopped it
    t, pitch = _pitch(res)
    start, _ = _main_contact(res)
    passed = t[(np.abs(pitch) > math.radians(21.2)) & (t > start)]
    assert passed.size and passed[0] > start  # it pushed past 21.2 deg against the cart


@pytest.mark.slow
def test_door_duct_shut_with_the_yaw_following() -> None:
    res = _run("door", "duct")
    out = res.outcome
    assert out.success, out.reason
    first = out.contacts[0].start_s
    assert first == pytest.approx(2.4, abs=0.5)
    pos = res.truth.frame("attitude", body="door")
    assert pos is not None
    angle = 2.0 * np.arctan2(pos["qz"].to_numpy(), pos["qw"].to_numpy())
    t_shut = float(pos["t"].to_numpy()[int(np.argmax(angle <= math.radians(1.0)))])
    assert t_shut - first == pytest.approx(3.1, abs=0.7)
    assert out.vehicle_yaw_change_rad is not None
    assert abs(math.degrees(out.vehicle_yaw_change_rad)) > 30.0
    assert out.object_rotation_rad == pytest.approx(-math.radians(40.0), abs=math.radians(2))


@pytest.mark.slow
def test_door_quad_pushes_by_tilting() -> None:
    out = _run("door", "quad").outcome
    assert out.contacts
    assert math.degrees(out.max_abs_pitch_rad) > 5.0
    # flown fairly (the same reference, the paper's law, no force fed forward) the model's
    # quadrotor shuts the door too, by tilting (the paper has no quad-mode door trial)
    assert out.success, out.reason
    assert math.degrees(out.max_abs_pitch_rad) > 15.0


def test_cart_and_door_missions_feed_no_force_forward_in_either_mode() -> None:
    """Cart and door fly the paper's law alone (Eq. 7-16, no contact-force term); the drawer
    and crate missions feed their planned force forward (docs/sim_calibration.md)."""
    from ductam_logs.sim.params import DEFAULT_PARAMS
    from ductam_logs.sim.scenarios import get_scenario
    from ductam_logs.sim.scenarios.base import ScenarioContext

    ctx = ScenarioContext(n=2, seeds=(0, 1), mode=Mode.DUCT, params=DEFAULT_PARAMS)
    for name in ("cart", "door", "drawer", "crate"):
        spec = get_scenario(name)
        assert spec.guidance is not None
        guidance = spec.guidance(ctx)
        assert isinstance(guidance, PushGuidance)
        assert (guidance.ff == 0.0) is (name in ("cart", "door")), name


@pytest.mark.parametrize("name", ["drawer", "crate"])
def test_the_planned_force_is_fed_forward_alike_in_both_modes(name: str) -> None:
    """Fair modes: the same planned contact force (as ``F / m`` on the reference acceleration)
    reaches both modes in contact; only Eq. 11-13 then decide whether the ducts or the tilt
    produce it. One run per mode in one batch, same state: identical setpoints."""
    from ductam_logs.sim.controller import Setpoint
    from ductam_logs.sim.params import DEFAULT_PARAMS
    from ductam_logs.sim.scenarios import get_scenario
    from ductam_logs.sim.scenarios.base import GuidanceInput, ScenarioContext

    spec = get_scenario(name)
    assert spec.guidance is not None
    ctx = ScenarioContext(n=2, seeds=(0, 1), mode=Mode.DUCT, params=DEFAULT_PARAMS)
    guidance = spec.guidance(ctx)
    assert isinstance(guidance, PushGuidance)
    t = guidance.path.push_start_s + 0.1
    ref = spec.trajectory.sample(np.array([t, t]))
    sp = Setpoint(p=ref.p.copy(), v=ref.v.copy(), a=ref.a.copy(), yaw=ref.yaw.copy(),
                  yaw_rate=ref.yaw_rate.copy(), duct_force_n=np.full(2, np.nan))
    rot = np.repeat(np.eye(3)[None], 2, axis=0)
    veh = VehicleState(p=ref.p.copy(), v=np.zeros((2, 3)), rot=rot, w=np.zeros((2, 3)))
    guidance.update(GuidanceInput(t=t, step=0, setpoint=sp, duct=np.array([True, False]),
                                  p_est=veh.p, v_est=veh.v, rot_est=rot, truth=veh,
                                  in_contact=np.array([True, True]),
                                  contact_force_w=np.zeros((2, 3))))
    np.testing.assert_array_equal(sp.a[0], sp.a[1])
    planned = sp.a[0] - ref.a[0]
    assert float(np.linalg.norm(planned)) == pytest.approx(guidance.ff)
    assert guidance.ff > 0.0


@pytest.mark.slow
def test_drawer_duct_opened_through_the_taut_rope() -> None:
    res = _run("drawer", "duct")
    out = res.outcome
    assert out.success, out.reason
    start, _ = _main_contact(res)
    t, x = _object_x(res, "drawer")
    opened = (x - x[0]) >= 0.25
    assert opened.any()
    assert float(t[int(np.argmax(opened))]) - start == pytest.approx(2.5, abs=0.8)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "fair modes: with the planned 3.0 N pull fed forward in both modes (tilt in quad mode) the "
    "model's quadrotor leans to about -17 deg, not the paper's -12.4 deg (claim "
    "drawer.quad.pitch fails; docs/sim_calibration.md, 'Mission knowledge in the two modes')"))
def test_drawer_quad_fails_near_minus_12_deg() -> None:
    res = _run("drawer", "quad")
    out = res.outcome
    assert not out.success
    assert out.object_displacement_m is not None and out.object_displacement_m < 0.05
    _, pitch = _pitch(res)
    assert math.degrees(float(pitch.min())) == pytest.approx(-12.4, abs=2.0)


@pytest.mark.slow
def test_crate_duct_topples_it_and_stays_stable_after_release() -> None:
    res = _run("crate", "duct")
    out = res.outcome
    assert out.success, out.reason
    start, end = _main_contact(res)
    assert end - start == pytest.approx(1.5, abs=0.5)
    assert out.object_rotation_rad == pytest.approx(math.pi / 2)
    t, pitch = _pitch(res)
    after = (t > end) & (t <= end + 1.0)
    assert math.degrees(float(np.max(np.abs(pitch[after])))) < 10.0
    assert res.outcome.contacts[-1].end_s == pytest.approx(end)  # no contact after release


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "fair modes: with the planned 6.8 N fed forward in both modes (tilt in quad mode) the "
    "model's quadrotor runs away to the 55 deg kill instead of stopping at 34.9 deg (claim "
    "crate.quad.pitch fails; docs/sim_calibration.md, 'Mission knowledge in the two modes')"))
def test_crate_quad_fails_near_35_deg() -> None:
    out = _run("crate", "quad").outcome
    assert not out.success
    assert out.object_rotation_rad is not None and out.object_rotation_rad < 0.1
    assert math.degrees(out.max_abs_pitch_rad) == pytest.approx(34.9, abs=3.0)


@pytest.mark.slow
def test_objects_are_tracked_by_the_mocap() -> None:
    res = _run("crate", "duct")
    subjects = {s.body for s in res.recording.mocap}
    assert "crate" in subjects
    att = next(s for s in res.recording.mocap if s.body == "crate" and s.kind == "attitude")
    pitch = att.data["pitch"].to_numpy()
    assert math.degrees(float(np.nanmax(pitch))) > 80.0  # seen lying on its front face
    assert Mode(res.outcome.mode) is Mode.DUCT


@pytest.mark.slow
def test_batch_rows_equal_single_runs_with_contact() -> None:
    from ductam_logs.sim import simulate_batch

    batch = simulate_batch("crate", "duct", [0, 5, 7])
    alone = _run("crate", "duct", 5)
    a = alone.truth.frame("position", body="crate")
    b = batch.results[1].truth.frame("position", body="crate")
    assert a is not None and b is not None
    assert np.array_equal(a[["x", "z"]].to_numpy(), b[["x", "z"]].to_numpy())
    assert batch.results[1].outcome == alone.outcome


@pytest.mark.slow
def test_an_aborted_run_in_a_batch_equals_the_lone_run() -> None:
    """Cart in quad mode, seed 0, is killed at the 55 deg tilt (5.22 s) while seeds 1 and 2
    fly on: its recordings in the batch end where the lone run's do, actuator outputs (stamped
    at their step's start) included, and every field is the same bit for bit."""
    from sim_compare import assert_same

    from ductam_logs.sim import simulate, simulate_batch

    batch = simulate_batch("cart", "quad", [0, 1, 2])
    alone = simulate("cart", "quad", 0)  # not the test cache: that may hold a batch's run
    assert alone.outcome.reason.endswith("(kill switch))")
    assert_same(batch.results[0], alone)
