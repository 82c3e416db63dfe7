"""``drawer``: pull open a drawer holding a 2.14 kg laptop through a rope (paper Sec. IV-C3).

Setup (world z up, m): the drawer opens toward +x; its handle is at (0, 0, 0.75) with the
drawer shut. The vehicle hovers at (0.50, 0, 0.75) with yaw = pi, its head toward the handle,
and a 0.45 m rope runs from the handle to the centre of its head (0.125 m ahead of the CoM):
taut when the CoM is 0.575 m from the handle (slack by 7.5 cm at the start). The rope
carries tension only (a slack rope pushes nothing). At 2.0 s the reference backs away from
the drawer (+x) at 0.065 m/s for 0.66 m and holds; once the rope has pulled, the planned
3.0 N pull is fed forward **in both modes** (:class:`~ductam_logs.sim.scenarios.
interaction_common.PushGuidance`): Eq. 11-13 send it to the reversed ducts in duct mode, the
flatness mapping turns it into a nose-up tilt in quad mode. The feed-forward is not in Eq.
7-16 (the paper's law has no force term); both modes get the same mission knowledge.

Drawer (why these numbers give the paper's outcomes):

* mass 3.04 kg = 2.14 kg laptop (*paper*) + a 0.9 kg drawer; wooden runners: breakaway
  3.4 N (mu_s = 0.114), sliding 2.4 N; open at 0.25 m of its 0.30 m travel.
* duct mode: the reversed fans pull up to 4.31 N (439 g-f), more than the 3.4 N breakaway,
  with the airframe level; the drawer breaks away within a fraction of a second and slides
  out behind the vehicle, which catches up with its reference (0.065 m/s): open about 2-2.5 s
  after the rope goes taut (*paper*: after about 2.5 s of continuous pulling).
* quad mode pulls by pitching nose-up: horizontal force m g tan(theta). The 3.0 N fed forward
  alone asks for atan(3.0 / (0.987 x 9.81)) = 17.2 deg; the rope, tied to the head 0.125 m
  ahead of the CoM, pulls the nose back down and the attitude loop (rate integral clamped at
  0.3 rad, 0.03 N m) gives some of it up: the pitch reaches -16.7 to -17.4 deg with peaks of
  3.3-3.5 N, and the drawer moves at most 2 cm (seeds 0-2): it fails, but at a larger pitch
  than the paper's -12.4 deg (claim ``drawer.quad.pitch`` fails; no planned pull, reference and
  runner friction pass it together with the duct mode's 2.5 s: docs/sim_calibration.md,
  "Mission knowledge in the two modes"). Pulling it open would need atan(3.4 / (0.987 x
  9.81)) = -19.4 deg with a level rope.
"""

from __future__ import annotations

import math

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.objects import Drawer, DrawerParams
from ductam_logs.sim.result import Outcome
from ductam_logs.sim.scenarios.base import RunRecord, ScenarioContext
from ductam_logs.sim.scenarios.interaction_common import (
    PushGuidance,
    PushPath,
    contacts_of,
    max_abs_pitch,
    merged_contact,
    push_spec,
    yaw_change,
)

__all__ = ["DRAWER", "DRAWER_BODY_KG", "PATH", "PAYLOAD_KG", "PLANNED_PULL_N", "SPEC"]

#: The laptop in the drawer (*paper*), kg.
PAYLOAD_KG = 2.14
#: The empty drawer, kg (chosen).
DRAWER_BODY_KG = 0.9
DRAWER = DrawerParams(mass_kg=PAYLOAD_KG + DRAWER_BODY_KG, static_n=3.4, kinetic_n=2.4,
                      handle_m=(0.0, 0.0, 0.75), rope_length_m=0.45, travel_m=0.30, open_m=0.25)
PATH = PushPath(start_m=(0.50, 0.0, 0.75), yaw_rad=math.pi, yaw_path_rad=0.0,
                approach_start_s=1.5, approach_s=0.5, approach_m=0.0, push_speed_m_s=0.065,
                push_m=0.66)
#: The pull the mission feeds forward (both modes) once the rope has pulled, N.
PLANNED_PULL_N = 3.0


def _interactions(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (Drawer(ctx.n, DRAWER),)


def _guidance(ctx: ScenarioContext) -> PushGuidance:
    ff = PLANNED_PULL_N / ctx.params.body.mass_kg
    return PushGuidance(ctx.n, PATH, feedforward_m_s2=ff,
                        feed_after_first_contact=True)


def _outcome(record: RunRecord) -> Outcome:
    track = next(o for o in record.objects if o.name == "drawer")
    opening = track.p[:, 0] - track.p[0, 0]
    disp = float(opening[-1])
    contacts = contacts_of(record, "drawer")
    main = merged_contact(contacts)
    pitch = record.euler[:, 1]
    pitch_max = max_abs_pitch(record)
    min_pitch_deg = math.degrees(float(pitch.min())) if pitch.size else 0.0
    if main is None:
        return Outcome("drawer", record.mode, False, "the rope never went taut",
                       object_displacement_m=disp, max_abs_pitch_rad=pitch_max)
    opened = opening >= DRAWER.open_m
    if opened.any():
        t_open = float(record.t[int(opened.argmax())])
        reason = (f"drawer open ({DRAWER.open_m:.2f} m) {t_open - main.start_s:.2f} s after "
                  f"the rope went taut (mean tension {main.mean_force_n:.1f} N, breakaway "
                  f"{DRAWER.static_n:.1f} N); min pitch {min_pitch_deg:.1f} deg")
    else:
        reason = (f"drawer moved {disp:.3f} m: peak tension {main.peak_force_n:.1f} N vs "
                  f"breakaway {DRAWER.static_n:.1f} N; min pitch {min_pitch_deg:.1f} deg")
    return Outcome("drawer", record.mode, bool(opened.any()), reason, contacts=contacts,
                   object_displacement_m=disp, object_rotation_rad=0.0,
                   vehicle_yaw_change_rad=yaw_change(record, main.start_s),
                   max_abs_pitch_rad=pitch_max)


SPEC = push_spec(
    name="drawer",
    task=Task.DRAWER,
    path=PATH,
    duration_s=PATH.push_end_s + 2.0,
    interactions=_interactions,
    guidance=_guidance,
    outcome=_outcome,
    description="pull open a drawer holding a 2.14 kg laptop through a rope (paper Sec. IV-C3)",
)
