"""``cart``: push a cart carrying a 3.87 kg payload across a foam mat (paper Sec. IV-C1).

Setup (world z up, m): the vehicle hovers at (0, 0, 0.6) facing +x; the cart's rear push face
is at x = 0.50 (the head, 0.125 m ahead of the CoM, is 0.375 m from it), 0.2-1.0 m high. At
2.0 s the reference starts moving at a steady 0.24 m/s for 1.85 m (7.7 s) and holds: the head
reaches the cart at the push speed (no bounce) after about 1.5 s.

Cart (why these numbers give the paper's outcomes):

* mass 5.5 kg = 3.87 kg payload (*paper*: a wheel and a plastic crate) + 1.63 kg cart;
* on a soft foam crawling mat the wheels sink in: breakaway 9.0 N (rolling coefficient 0.167
  at rest), rolling resistance 4.5 N once moving (0.083);
* quad mode must pitch to push: the horizontal force m g tan(theta) is 3.8 N at the paper's
  21.2 deg, and reaching the 9.0 N breakaway would take atan(9.0 / (0.987 * 9.81)) = 42.9 deg.
  As the reference runs away from the stalled vehicle the error grows and, with it, the
  commanded tilt (Eq. 7, PD limited to 6 m/s^2 = 31 deg); pressed against the cart at a head
  that drops below the CoM as it pitches (r_z = 0.01 cos(theta) - 0.125 sin(theta) < 0 beyond
  4.6 deg), the contact force adds a nose-down moment that grows with the push and the pitch,
  which the attitude loop (its rate integral is clamped) cannot hold: the pitch runs away past
  21 deg until the kill rule (tilt > 55 deg) stops the run. The cart does not move.
* duct mode feeds the planned 6 N contact force forward to the ducts (see
  :class:`~ductam_logs.sim.scenarios.interaction_common.PushGuidance`); the stalled error adds
  Eq. 7's PD part until the push passes 9.0 N (about 0.5 m of error, 1-2 s), the cart breaks
  away and then rolls at the reference's 0.24 m/s against 4.5 N: duct push ~4.5 N out of 13.4 N,
  the airframe level (the head's reaction acts on the ducts' thrust line). When the reference
  stops, the ducts' feed-forward ends and rolling friction stops the cart (4.5 N / 5.5 kg =
  0.8 m/s^2): contact for about 6 s, displacement about 2 m (*paper*: 6.2 s, about 2 m, pitch
  about 1 deg).
"""

from __future__ import annotations

import math

import numpy as np

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.objects import Cart, CartParams
from ductam_logs.sim.result import Outcome
from ductam_logs.sim.scenarios.base import RunRecord, ScenarioContext, ScenarioSpec
from ductam_logs.sim.scenarios.interaction_common import (
    PushGuidance,
    PushPath,
    contacts_of,
    max_abs_pitch,
    merged_contact,
    sustained_force,
    tilt_abort,
    window,
    yaw_change,
)

__all__ = ["CART", "CART_BODY_KG", "PATH", "PAYLOAD_KG", "PLANNED_FORCE_N", "SPEC"]

#: The payload on the cart (*paper*: a wheel and a plastic crate), kg.
PAYLOAD_KG = 3.87
#: The empty cart, kg (chosen).
CART_BODY_KG = 1.63
CART = CartParams(mass_kg=PAYLOAD_KG + CART_BODY_KG, breakaway_n=9.0, rolling_n=4.5, rear_x_m=0.50)
PATH = PushPath(start_m=(0.0, 0.0, 0.6), yaw_rad=0.0, yaw_path_rad=0.0, approach_start_s=2.0,
                approach_s=0.1, approach_m=0.0, push_speed_m_s=0.24, push_m=1.85)
#: The contact force the duct-mode mission feeds forward, N.
PLANNED_FORCE_N = 6.0
#: The cart counts as pushed when it moved at least this far, m.
MOVED_M = 1.0


def _interactions(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (Cart(ctx.n, CART),)


def _guidance(ctx: ScenarioContext) -> PushGuidance:
    ff = PLANNED_FORCE_N / ctx.params.body.mass_kg
    return PushGuidance(ctx.n, PATH, feedforward_m_s2=ff)


def _outcome(record: RunRecord) -> Outcome:
    track = next(o for o in record.objects if o.name == "cart")
    disp = float(track.p[-1, 0] - track.p[0, 0])
    contacts = contacts_of(record, "cart")
    main = merged_contact(contacts)
    pitch_max = max_abs_pitch(record)
    if main is None:
        return Outcome("cart", record.mode, False, "never touched the cart",
                       object_displacement_m=disp, max_abs_pitch_rad=pitch_max)
    during = window(record, main.start_s, main.end_s)
    mean_pitch = float(np.degrees(np.mean(np.abs(record.euler[during, 1]))))
    ok = disp >= MOVED_M
    if ok:
        reason = (f"pushed the cart {disp:.2f} m in {main.duration_s:.1f} s of contact "
                  f"(mean push {main.mean_force_n:.1f} N > rolling {CART.rolling_n:.1f} N), "
                  f"mean |pitch| {mean_pitch:.1f} deg")
    else:
        why = (f"aborted at {record.aborted_at_s:.2f} s ({record.abort_reason})"
               if record.aborted_at_s is not None else "run ended")
        held = sustained_force(track, main.start_s, main.end_s)
        reason = (f"cart moved only {disp:.3f} m: the push held at most {held:.1f} N (0.25 s "
                  f"mean) vs breakaway {CART.breakaway_n:.1f} N; pitch reached "
                  f"{math.degrees(pitch_max):.1f} deg; {why}")
    return Outcome("cart", record.mode, ok, reason, contacts=contacts,
                   object_displacement_m=disp, object_rotation_rad=0.0,
                   vehicle_yaw_change_rad=yaw_change(record, main.start_s),
                   max_abs_pitch_rad=pitch_max)


SPEC = ScenarioSpec(
    name="cart",
    task=Task.CART,
    duration_s=PATH.push_end_s + 2.0,
    initial_position_m=PATH.start_m,
    initial_yaw_rad=PATH.yaw_rad,
    trajectory=PATH,
    interactions=_interactions,
    guidance=_guidance,
    abort=tilt_abort(55.0),
    outcome=_outcome,
    description="push a cart with a 3.87 kg payload on a foam mat (paper Sec. IV-C1)",
)
