"""``door``: push an aviation-case door of 0.88 x 1.06 m shut (paper Sec. IV-C2).

Setup (world z up, m, rad): the door hangs on a vertical hinge at (0.80, -0.40), 0.3-1.36 m
high; shut, it lies along +y (the plane x = 0.80); it starts open by 40 deg, its free edge
swung toward the vehicle. The vehicle hovers at (0, 0, 0.8) with yaw 40 deg, its flat head
parallel to the door. From 1.21 s the reference moves at a steady 0.28 m/s along a heading
of 20 deg (between world +x and the door's normal, so that the door's oblique reaction, which
pushes the vehicle toward the hinge, does not slide the pad in to a short lever) for 1.5 m
(well past the shut position: the push comes from the position error, below), then backs off
0.3 m in 1 s (the task is done). The pad reaches the door, about 0.6 m from the hinge, after
about 0.29 m of travel: first contact at about 2.39 s (seeds 0-2: 2.29-2.53 s), and the push
goes on from there without a bounce because the approach arrives at the push speed. The
outer corner of the pad stays well inside the free edge, so a pad that drifts a few cm still
presses on the door.

Why the vehicle's yaw follows the door: the head is a flat pad 120 mm wide touching at its
corners (:class:`~ductam_logs.sim.contact.FrontHead`). As the door swings shut its face turns;
the pad, pressed against it, is pushed harder at the corner that leads, and that couple
(push x 0.06 m, about 0.1 N m at 2 N) turns the vehicle with the door. The mission is
yaw-compliant in contact (after the first touch the yaw reference follows the estimated yaw,
within +-60 deg of the approach heading as a safety window;
:class:`~ductam_logs.sim.scenarios.interaction_common.PushGuidance`), so the controller does
not fight it: the yaw goes from 40 deg to about 0 as the door closes (*paper*: yaw change over
30 deg).

Door (why it closes in about 3 s): 4 kg (an aluminium-faced case lid), inertia about the hinge
m w^2 / 3 = 1.03 kg m^2, hinge friction 0.6 N m and damping 2 N m s/rad: closing at ~0.25 rad/s
takes (0.6 + 0.5) N m / 0.6 m = 1.8 N at the pad. Both modes fly the same reference with the
paper's law alone (Eq. 7-16, no contact-force feed-forward:
:class:`~ductam_logs.sim.scenarios.interaction_common.PushGuidance`): the push is Eq. 7's
``m p_d''``, grown by the pad's lag behind the reference (about 0.4 m for 2 N). The push
speed is fitted to the paper's 3.1 s (docs/sim_calibration.md: 0.125 m/s gave 6.2 s, 0.2 m/s
4.3 s, 0.32 m/s 2.8 s, 0.28 m/s 3.04-3.24 s on seeds 0-2, mean push 2.2 N) and the start
moved so that contact comes at the paper's 2.4 s (1.05 s gave 2.14-2.36 s, mean 2.24 s, so
seed 0 alone fell out of the band; 1.21 s gives 2.29-2.53 s, mean 2.39 s) (*paper*: contact at
2.4 s, pushed about 3.1 s).
A latch holds it shut. In quad mode the same push needs ~13 deg of pitch (the paper gives no
quad-mode door trial).
"""

from __future__ import annotations

import math

import numpy as np

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.objects import Door, DoorParams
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

__all__ = ["DOOR", "PATH", "SPEC"]

OPEN_RAD = math.radians(40.0)
DOOR = DoorParams(hinge_xy_m=(0.80, -0.40), open_rad=OPEN_RAD, bottom_z_m=0.3)
PATH = PushPath(start_m=(0.0, 0.0, 0.8), yaw_rad=OPEN_RAD, yaw_path_rad=math.radians(20.0),
                approach_start_s=1.21, approach_s=0.1, approach_m=0.0, push_speed_m_s=0.28,
                push_m=1.5, retreat_m=0.3, retreat_s=1.0)
#: The door counts as shut below this angle, rad.
SHUT_RAD = math.radians(1.0)


def _interactions(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (Door(ctx.n, DOOR),)


def _guidance(ctx: ScenarioContext) -> PushGuidance:
    # the same reference in both modes, no force fed forward (the paper's law)
    return PushGuidance(ctx.n, PATH, yaw_follows_contact=True,
                        yaw_window_rad=math.radians(60.0))


def _outcome(record: RunRecord) -> Outcome:
    track = next(o for o in record.objects if o.name == "door")
    angle = 2.0 * np.arctan2(track.q[:, 3], track.q[:, 0])
    contacts = contacts_of(record, "door")
    main = merged_contact(contacts)
    pitch_max = max_abs_pitch(record)
    rotation = float(angle[-1] - angle[0])
    if main is None:
        return Outcome("door", record.mode, False, "never touched the door",
                       object_rotation_rad=rotation, max_abs_pitch_rad=pitch_max)
    first = contacts[0].start_s
    dyaw = yaw_change(record, first, contacts[-1].end_s)  # over the interaction
    shut = angle <= SHUT_RAD
    if shut.any():
        t_shut = float(record.t[int(shut.argmax())])
        reason = (f"door shut: contact at {first:.2f} s, pushed {t_shut - first:.2f}"
                  f" s (mean {main.mean_force_n:.1f} N); yaw changed "
                  f"{math.degrees(dyaw):.1f} deg with it")
    else:
        reason = (f"door still open by {math.degrees(float(angle[-1])):.1f} deg; yaw changed "
                  f"{math.degrees(dyaw):.1f} deg")
    return Outcome("door", record.mode, bool(shut.any()), reason, contacts=contacts,
                   object_displacement_m=0.0, object_rotation_rad=rotation,
                   vehicle_yaw_change_rad=dyaw, max_abs_pitch_rad=pitch_max)


SPEC = push_spec(
    name="door",
    task=Task.DOOR,
    path=PATH,
    duration_s=PATH.push_end_s + PATH.retreat_s + 1.0,
    interactions=_interactions,
    guidance=_guidance,
    outcome=_outcome,
    description="push a hinged 0.88 x 1.06 m door shut (paper Sec. IV-C2)",
)
