"""``crate``: push a plastic crate on sandpaper until it topples (paper Sec. IV-D).

Setup (world z up, m): the vehicle hovers at (0, 0, 0.40) facing +x; the crate (0.30 m along
the push, 0.35 m deep, 0.45 m high) stands with its back face at x = 0.50 and its front
bottom edge at x = 0.80. At 1.4 s the reference starts moving at a steady 0.40 m/s for 1.27 m
and holds: the head, 0.375 m from the crate, touches it about 1 s later (*paper*: approach
from 0 to 1 s), the reference then runs on 0.90 m into it. The head pushes at h = 0.41 m (a
little lower when the altitude sags under the push: ~8.9 N at 0.395 m).

Crate (why these numbers give the paper's outcomes):

* mass 2.4 kg; on 100-grit sandpaper mu = 0.9, so sliding would need 0.9 m g = 21 N, far
  above any push: it tips about its front bottom edge instead, when the push moment beats the
  gravity moment, F h > m g w / 2, i.e. F > 2.4 x 9.81 x 0.15 / 0.41 = 8.6 N. Past the
  balance tilt atan(w / H) = 33.7 deg it falls onto its front face and the contact is lost at
  once.
* duct mode: the planned 6.8 N is fed forward at contact and the stalled position error adds
  the rest within about a second: 8.6 N of the ducts' 13.4 N, level; the crate tips and
  falls, and the vehicle, pushing ~9 N a moment before, is left with nothing to push: the
  position loop catches it, its pitch stays small (the ducts, not the tilt, did the pushing)
  (*paper*: pushed for about 1.5 s until it toppled; stable after the release). Toppled after
  1.26-1.42 s (seeds 0-2, truth).
* quad mode gets the same 6.8 N fed forward (both modes alike:
  :class:`~ductam_logs.sim.scenarios.interaction_common.PushGuidance`), as tilt:
  atan(6.8 / (0.987 x 9.81)) = 35.1 deg before the position error adds its part. 8.6 N would
  take 41.6 deg; the contact at the head, which drops below the CoM as the vehicle pitches,
  adds a nose-down moment that the attitude loop only partly rejects (its rate integral is
  clamped at 0.3 rad, 0.03 N m), and the pitch runs away to the 55 deg kill at 3.2-3.4 s
  (55.0-56.8 deg, seeds 0-2) with the crate standing: it fails, but not by stopping at the
  paper's 34.9 deg (claim ``crate.quad.pitch`` fails).

Calibration (docs/sim_calibration.md): the push length 1.27 m was fitted to the quad mode's
34.9 deg when the planned force went to the ducts only (1.30 m gave 36.45 deg, 1.24 m 33.55
deg, 1.27 m 35.13 deg). With the same planned force in both modes no planned force, push
length and crate passes both: where the quadrotor stops near 34.9 deg (1.5-2.0 N over
0.9-0.95 m) the ducts' largest push moment about the crate's edge (1.94-2.43 N m) and the
quad's (2.04-2.21 N m) overlap seed by seed, so no topple threshold separates the modes
(docs/sim_calibration.md, "Mission knowledge in the two modes").
"""

from __future__ import annotations

import math

import numpy as np

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.objects import Crate, CrateParams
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

__all__ = ["CRATE", "PATH", "PLANNED_FORCE_N", "SPEC", "topple_force_n"]

CRATE = CrateParams(mass_kg=2.4, width_m=0.30, height_m=0.45, front_x_m=0.80, depth_m=0.35)
PATH = PushPath(start_m=(0.0, 0.0, 0.40), yaw_rad=0.0, yaw_path_rad=0.0, approach_start_s=1.4,
                approach_s=0.1, approach_m=0.0, push_speed_m_s=0.40, push_m=1.27)
#: The contact force the mission feeds forward in contact (both modes), N.
PLANNED_FORCE_N = 6.8


def topple_force_n(push_height_m: float, params: CrateParams = CRATE) -> float:
    """Horizontal push at ``push_height_m`` that starts the crate tipping: m g (w/2) / h, N."""
    return params.mass_kg * 9.81 * 0.5 * params.width_m / push_height_m


def _interactions(ctx: ScenarioContext) -> tuple[Interaction, ...]:
    return (Crate(ctx.n, CRATE),)


def _guidance(ctx: ScenarioContext) -> PushGuidance:
    ff = PLANNED_FORCE_N / ctx.params.body.mass_kg
    return PushGuidance(ctx.n, PATH, feedforward_m_s2=ff)


def _outcome(record: RunRecord) -> Outcome:
    track = next(o for o in record.objects if o.name == "crate")
    tilt = 2.0 * np.arctan2(track.q[:, 2], track.q[:, 0])
    contacts = contacts_of(record, "crate")
    main = merged_contact(contacts)
    pitch_max = max_abs_pitch(record)
    disp = float(track.p[-1, 0] - track.p[0, 0])
    if main is None:
        return Outcome("crate", record.mode, False, "never touched the crate",
                       object_displacement_m=disp, max_abs_pitch_rad=pitch_max)
    toppled = tilt >= CRATE.balance_rad
    after = window(record, main.end_s, main.end_s + 1.0)
    if toppled.any():
        after_pitch = float(np.degrees(np.max(np.abs(record.euler[after, 1])))) \
            if after.any() else float("nan")
        held = sustained_force(track, main.start_s, main.end_s)
        reason = (f"crate toppled after {main.duration_s:.2f} s of pushing (the push held "
                  f"{held:.1f} N > {topple_force_n(PATH.start_m[2] + 0.01):.1f} N topple "
                  f"force); peak |pitch| {after_pitch:.1f} deg in the second after the release")
        if record.aborted_at_s is not None:
            reason += f"; but aborted at {record.aborted_at_s:.2f} s ({record.abort_reason})"
    else:
        held = sustained_force(track, main.start_s, main.end_s)
        reason = (f"crate stands (tilt {math.degrees(float(tilt.max())):.1f} deg): the push "
                  f"held at most {held:.1f} N (0.25 s mean) < "
                  f"{topple_force_n(PATH.start_m[2] + 0.01):.1f} N topple force; pitch reached "
                  f"{math.degrees(pitch_max):.1f} deg")
    ok = bool(toppled.any()) and record.aborted_at_s is None
    return Outcome("crate", record.mode, ok, reason, contacts=contacts,
                   object_displacement_m=disp, object_rotation_rad=float(tilt[-1]),
                   vehicle_yaw_change_rad=yaw_change(record, main.start_s),
                   max_abs_pitch_rad=pitch_max)


SPEC = push_spec(
    name="crate",
    task=Task.CRATE,
    path=PATH,
    duration_s=PATH.push_end_s + 3.0,  # >= 7 s: the hold after the topple shows the settling
    interactions=_interactions,
    guidance=_guidance,
    outcome=_outcome,
    description="push a crate on sandpaper until it topples (paper Sec. IV-D)",
)
