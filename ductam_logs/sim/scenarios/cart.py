"""``cart``: push a cart carrying a 3.87 kg payload across a foam mat (paper Sec. IV-C1).

Setup (world z up, m): the vehicle hovers at (0, 0, 0.6) facing +x; the cart's rear push face
is at x = 0.50 (the head, 0.125 m ahead of the CoM, is 0.375 m from it), 0.2-1.0 m high. At
2.0 s the reference starts moving at a steady 0.5 m/s for 2.72 m (5.4 s) and holds: the head
reaches the cart after about 0.8 s.

Both modes fly this same reference with the paper's control law and nothing else (Eq. 7, 8,
9, 11-13, 16; no contact-force feed-forward: :class:`~ductam_logs.sim.scenarios.
interaction_common.PushGuidance`): the push is ``m p_d''`` of Eq. 7, grown by the position
error as the reference runs ahead of the stalled vehicle, delivered by the ducts with the
airframe level (duct mode) or by tilting (quad mode).

Cart (why these numbers give the paper's outcomes):

* mass 5.5 kg = 3.87 kg payload (*paper*: a wheel and a plastic crate) + 1.63 kg cart;
* on a soft foam crawling mat the wheels sink in: breakaway 9.0 N (rolling coefficient 0.167
  at rest), rolling resistance 4.5 N once moving (0.083) -- chosen, the paper gives neither;
* quad mode: reaching the 9.0 N breakaway level would take atan(9.0 / (0.987 * 9.81)) =
  42.9 deg. Pressed against the cart at a head that drops below the CoM as it pitches (r_z =
  0.01 cos(theta) - 0.125 sin(theta) < 0 beyond 4.6 deg), the contact force adds a nose-down
  moment that grows with the push and the pitch, which the attitude loop (its rate integral is
  clamped) cannot hold: at about 8.2-8.4 N of push (0.25 s mean, seeds 0-2) the pitch runs
  away past 21 deg until the kill rule (tilt > 55 deg) stops the run, about 3.2 s after the
  reference started. The cart does not move (*paper*: failed to move it and became unstable,
  even when the pitch exceeded 21.2 deg). That the quadrotor gives out below the breakaway is
  the model's, but the breakaway itself is chosen above it: ``cart.quad.fails`` is calibrated.
* duct mode: the same error asks the ducts for the same ``m p_d''`` with the airframe level;
  nothing runs away, the push passes 9.0 N after about 1.9 m of error (K_v (v_r + K_p e) =
  3.0 (0.5 + 1.5 e) = 9.1 m/s^2), the cart breaks away and rolls against 4.5 N behind the
  reference. When the reference stops, the error shrinks and with it the push; below the
  rolling 4.5 N the cart coasts to a stop (0.8 m/s^2): contact for about 6.25 s, displacement
  about 1.8 m (*paper*: 6.2 s, about 2 m, pitch about 1 deg). The push speed and length are
  fitted to those two numbers (docs/sim_calibration.md: 2.6 m gave 1.58 m / 6.0 s, 2.8 m
  1.95 m / 6.4 s, 3.0 m 2.28 m / 6.8 s at 0.5 m/s, seeds 0-2; 2.72 m: 1.80-1.84 m / 6.2-6.3 s).
"""

from __future__ import annotations

import math

import numpy as np

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.objects import Cart, CartParams
from ductam_logs.sim.result import Outcome
from ductam_logs.sim.scenarios.base import RunRecord, ScenarioContext
from ductam_logs.sim.scenarios.interaction_common import (
    PushGuidance,
    PushPath,
    contacts_of,
    max_abs_pitch,
    merged_contact,
    push_spec,
    sustained_force,
    window,
    yaw_change,
)

__all__ = ["CART", "CART_BODY_KG", "PATH", "PAYLOAD_KG", "SPEC"]

#: The payload on the cart (*paper*: a wheel and a plastic crate), kg.
PAYLOAD_KG = 3.87
#: The empty cart, kg (chosen).
CART_BODY_KG = 1.63
CART = CartParams(mass_kg=PAYLOAD_KG + CART_BODY_KG, breakaway_n=9.0, rolling_n=4.5, rear_x_m=0.50)
PATH = PushPath(start_m=(0.0, 0.0, 0.6), yaw_rad=0.0, yaw_path_rad=0.0, approach_start_s=2.0,
                approach_s=0.1, approach_m=0.0, push_speed_m_s=0.5, push_m=2.72)
#: The cart counts as pushed when it moved at least this far, m.
MOVED_M = 1.0


def _interactions(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (Cart(ctx.n, CART),)


def _guidance(ctx: ScenarioContext) -> PushGuidance:
    return PushGuidance(ctx.n, PATH)  # the same reference in both modes, no force fed forward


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


SPEC = push_spec(
    name="cart",
    task=Task.CART,
    path=PATH,
    duration_s=PATH.push_end_s + 2.0,
    interactions=_interactions,
    guidance=_guidance,
    outcome=_outcome,
    description="push a cart with a 3.87 kg payload on a foam mat (paper Sec. IV-C1)",
)
