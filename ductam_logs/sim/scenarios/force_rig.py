"""``force-rig`` and ``force-rig-scale``: the longitudinal force measurement (paper Sec. IV-B).

The vehicle is mounted on a linear rail that leaves it one motion, along body x (y, z and the
attitude are held; :class:`~ductam_logs.sim.objects.RailRig`), CoM at (0, 0, 0.3), facing +x.

* ``force-rig`` -- the thrust stand (paper Fig. 5b): the body is bolted to the stand's load
  cell (20 kN/m), which reads both ways, low-passed with 0.25 s and logged at 83 Hz (the physics
  rate / 6) with 0.1 g-f resolution. Duct mode: the ducts are ramped 0 -> full push in 3 s
  from 1.5 s, held 2.5 s, ramped down; then 0 -> full reverse (pull) in 3 s from 9 s, held
  2.5 s, ramped down. Expected maxima: 2 x 3.311e-9 x 45000^2 = 13.41 N = 1367 g-f push and
  2 x 1.063e-9 x 45000^2 = 4.305 N = 439 g-f pull (*paper*: 1367 and 439 g-f), i.e. the
  quad-mode pitches atan(F / m g) = 54.2 deg and -24.0 deg.
* ``force-rig-scale`` -- the digital scale (paper Fig. 5a): the head presses on the scale's
  pan 2 mm ahead of it (pan + load cell 20 kN/m, compressive only: the scale cannot measure a
  pull, and the paper's reversed-fan airflow bias rules it out anyway). Push ramp only. A
  kitchen scale settles its display over about a second (first-order 0.4 s here), is read at
  10 Hz and shows whole grams. Its span reads 0.37 % high (calibration factor 1.0037, inside
  the +-0.5 % accuracy class of such scales), so it shows 1367.4 x 1.0037 = 1372 g-f (*paper*:
  1372 g-f, 0.37 % above the stand).

The ramps are force setpoints handed to the flight controller (``Setpoint.duct_force_n``,
the rated full push / pull of the fans, 13.41 / 4.305 N); the controller maps them through the
duct mixer (Eq. 16, ``K_duct`` = m / F_max) to the ESC commands, as a bench test run through PX4
does. So a broken duct path (a zero mixer gain, a wrong thrust coefficient) reads on the rig.

Quad mode on either rig: the ducts stay idle and the mission asks the vehicle to move 0.3 m
forward; the rail holds the airframe level (60 N m/rad against the rotors' ~0.5 N m of pitch
authority: < 0.5 deg), so the rotors' thrust stays vertical and the rig reads almost nothing
-- a quadrotor can only push by tilting, which is the comparison of Fig. 5c/d.

Scenario defaults (``param_overrides``): no gusts (they model an arena's recirculating
downwash in flight, absent on a bench) and 0.2 % thrust noise for the fans in still air (the
2 % flight default includes the inflow unsteadiness of flight); with it the peak readings
stay within ~0.2 % of the steady full-power force.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import MappingProxyType

import numpy as np

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.objects import G0, RailRig, RailRigParams, RigKind
from ductam_logs.sim.params import ActuatorParams
from ductam_logs.sim.result import Outcome
from ductam_logs.sim.scenarios.base import RunRecord, ScenarioContext, ScenarioSpec
from ductam_logs.sim.scenarios.interaction_common import (
    PushGuidance,
    PushPath,
    contacts_of,
    max_abs_pitch,
)

__all__ = ["SCALE", "SCALE_SPEC", "SPEC", "STAND", "duct_ramp"]

ANCHOR = (0.0, 0.0, 0.3)
#: The scale's span error: reads 0.37 % high.
SCALE_CALIBRATION = 1.0037
STAND = RailRigParams(kind=RigKind.STAND, anchor_m=ANCHOR, filter_s=0.25,
                      resolution_n=G0 * 1e-4)
SCALE = RailRigParams(kind=RigKind.SCALE, anchor_m=ANCHOR, filter_s=0.4,
                      calibration=SCALE_CALIBRATION, resolution_n=G0 * 1e-3)
PATH = PushPath(start_m=ANCHOR, yaw_rad=0.0, yaw_path_rad=0.0, approach_start_s=1.5,
                approach_s=0.1, approach_m=0.0, push_speed_m_s=0.1, push_m=0.3)
#: The fans' rated full push and pull (both fans), N: what the bench test asks for.
RATED_PUSH_N = ActuatorParams().duct_push_max_n
RATED_PULL_N = ActuatorParams().duct_pull_max_n
#: (start s, ramp s, hold s, down s, level N) of each duct force-setpoint ramp.
PUSH_RAMP = (1.5, 3.0, 2.5, 1.0, RATED_PUSH_N)
PULL_RAMP = (9.0, 3.0, 2.5, 1.0, -RATED_PULL_N)


def duct_ramp(ramps: tuple[tuple[float, float, float, float, float], ...]
              ) -> Callable[[float], float]:
    """Longitudinal force setpoint (N, + = push) as a function of time for trapezoid ramps."""

    def u(t: float) -> float:
        for start, up, hold, down, level in ramps:
            if start <= t < start + up:
                return level * (t - start) / up
            if start + up <= t < start + up + hold:
                return level
            if start + up + hold <= t < start + up + hold + down:
                return level * (1.0 - (t - start - up - hold) / down)
        return 0.0

    return u



def _rig_outcome(record: RunRecord, params: RailRigParams) -> Outcome:
    name = params.kind
    rig = record.rig
    source = "reading"
    if rig is not None and rig.shape[0] > 0:
        fx = rig[:, 1]
    else:  # truth-only batch: no instrument log; the true force along the rail instead
        track = next((o for o in record.objects if o.name == name), None)
        if track is None or track.t.size == 0:
            return Outcome(record.scenario, record.mode, False, "the rig recorded nothing",
                           max_abs_pitch_rad=max_abs_pitch(record))
        fx = -params.calibration * track.force_w[:, 0]
        source = "true force"
    push = float(np.nanmax(fx)) if np.isfinite(fx).any() else 0.0
    pull = float(-np.nanmin(fx)) if params.kind == RigKind.STAND else None
    weight = 0.987 * 9.81
    push_g = push / G0 * 1e3
    text = f"{name} {source}: max push {push_g:.0f} g-f (pitch equivalent " \
           f"{math.degrees(math.atan2(push, weight)):.1f} deg)"
    if pull is not None:
        pull = pull if pull > 0.0 else 0.0
        text += f", max pull {pull / G0 * 1e3:.0f} g-f " \
                f"({math.degrees(math.atan2(-pull, weight)) + 0.0:.1f} deg)"
    ok = push_g > 1000.0
    if not ok:
        text += "; the rail holds the airframe level, so the rotors cannot push"
    return Outcome(record.scenario, record.mode, ok, text, contacts=contacts_of(record, name),
                   max_abs_pitch_rad=max_abs_pitch(record), max_push_force_n=max(push, 0.0),
                   max_pull_force_n=pull)


def _stand_objects(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (RailRig(ctx.n, STAND),)


def _scale_objects(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (RailRig(ctx.n, SCALE),)


def _stand_guidance(ctx: ScenarioContext) -> PushGuidance:
    return PushGuidance(ctx.n, PATH, duct_ramp=duct_ramp((PUSH_RAMP, PULL_RAMP)))


def _scale_guidance(ctx: ScenarioContext) -> PushGuidance:
    return PushGuidance(ctx.n, PATH, duct_ramp=duct_ramp((PUSH_RAMP,)))


def _stand_outcome(record: RunRecord) -> Outcome:
    return _rig_outcome(record, STAND)


def _scale_outcome(record: RunRecord) -> Outcome:
    return _rig_outcome(record, SCALE)


_BENCH = {"gust_force_std_n": 0.0, "gust_torque_std_n_m": 0.0, "thrust_noise_rel": 0.002}

SPEC = ScenarioSpec(
    name="force-rig",
    task=Task.FORCE_RIG,
    duration_s=16.5,
    initial_position_m=ANCHOR,
    trajectory=PATH,
    interactions=_stand_objects,
    guidance=_stand_guidance,
    outcome=_stand_outcome,
    param_overrides=MappingProxyType({**_BENCH, "rig_hz": 500.0 / 6.0}),
    description="ducts ramped to full push and pull on a thrust stand, on a rail "
                "(paper Sec. IV-B, Fig. 5b)",
)

SCALE_SPEC = ScenarioSpec(
    name="force-rig-scale",
    task=Task.FORCE_RIG,
    duration_s=9.0,
    initial_position_m=ANCHOR,
    trajectory=PATH,
    interactions=_scale_objects,
    guidance=_scale_guidance,
    outcome=_scale_outcome,
    param_overrides=MappingProxyType({**_BENCH, "rig_hz": 10.0}),
    description="ducts ramped to full push against a digital scale, on a rail "
                "(paper Sec. IV-B, Fig. 5a)",
)
