"""Pieces shared by the interaction scenarios (cart, door, drawer, crate, force rig).

* :class:`PushPath`: the mission's reference for a push (or a pull): hover, a minimum-jerk
  approach to a stand-off point, then the reference advances at a constant speed along the
  push direction into (or away from) the object up to a goal, then holds the goal (or backs
  off). The
  vehicle only gets as far as the forces let it: against an object that does not give way
  the position error grows and, with it, the commanded force (ducts) or tilt (quad).
* :class:`PushGuidance`: the per-step mission logic (yaw compliance in contact, rig duct
  ramps; the planned contact force of the drawer and crate missions, fed forward alike in
  both modes).
* :func:`tilt_abort`: the abort rule of the interaction trials (the pilot's kill switch).
* :func:`push_spec`: the :class:`~ductam_logs.sim.scenarios.base.ScenarioSpec` of a push (or
  pull) mission: start and yaw from its path, the 55 deg kill.
* outcome helpers: merged contact intervals, sustained force, pitch, yaw change.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.model.trial import Task
from ductam_logs.sim.interaction import Interaction
from ductam_logs.sim.result import ContactTruth, Outcome
from ductam_logs.sim.scenarios.base import (
    AbortInput,
    AbortRule,
    GuidanceInput,
    ObjectTrack,
    RunRecord,
    ScenarioContext,
    ScenarioSpec,
)
from ductam_logs.sim.trajectories import RefTable

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "PushGuidance",
    "PushPath",
    "contacts_of",
    "max_abs_pitch",
    "merged_contact",
    "push_spec",
    "sustained_force",
    "tilt_abort",
    "window",
    "yaw_change",
]


@dataclass(frozen=True)
class PushPath:
    """A straight push along the horizontal direction ``yaw_path_rad`` (world).

    Attributes:
        start_m: hover point (x, y, z), m; the vehicle starts there.
        yaw_rad: yaw reference (the vehicle faces this way), rad.
        yaw_path_rad: direction of the push in the world, rad (pull missions point it away
            from the object).
        approach_start_s / approach_s: the minimum-jerk approach starts then and lasts this
            long, s.
        approach_m: length of the approach along the path, m.
        push_speed_m_s: speed at which the reference then advances, m/s.
        push_m: how far the reference advances after the approach, m (then it holds).
        retreat_m / retreat_s: after the push, the reference backs off this far along the path
            with minimum-jerk timing (the mission leaves the object), m / s; 0 = hold.
    """

    start_m: tuple[float, float, float]
    yaw_rad: float
    yaw_path_rad: float
    approach_start_s: float
    approach_s: float
    approach_m: float
    push_speed_m_s: float
    push_m: float
    retreat_m: float = 0.0
    retreat_s: float = 1.0

    @property
    def push_start_s(self) -> float:
        return self.approach_start_s + self.approach_s

    @property
    def push_end_s(self) -> float:
        return self.push_start_s + self.push_m / self.push_speed_m_s

    def sample(self, t: FloatArray) -> RefTable:
        t = np.asarray(t, dtype=np.float64)
        s = np.clip((t - self.approach_start_s) / self.approach_s, 0.0, 1.0)
        inside = (t > self.approach_start_s) & (t < self.push_start_s)
        dist = self.approach_m * (10 * s**3 - 15 * s**4 + 6 * s**5)
        speed = self.approach_m * (30 * s**2 - 60 * s**3 + 30 * s**4) / self.approach_s * inside
        acc = self.approach_m * (60 * s - 180 * s**2 + 120 * s**3) / self.approach_s**2 * inside
        pushing = (t >= self.push_start_s) & (t < self.push_end_s)
        tp = np.clip(t - self.push_start_s, 0.0, self.push_m / self.push_speed_m_s)
        dist = dist + self.push_speed_m_s * tp
        speed = np.where(pushing, self.push_speed_m_s, speed)
        acc = np.where(pushing, 0.0, acc)
        if self.retreat_m:
            u = np.clip((t - self.push_end_s) / self.retreat_s, 0.0, 1.0)
            back = (u > 0.0) & (u < 1.0)
            dist = dist - self.retreat_m * (10 * u**3 - 15 * u**4 + 6 * u**5)
            speed = np.where(back, -self.retreat_m * (30 * u**2 - 60 * u**3 + 30 * u**4)
                             / self.retreat_s, speed)
            acc = np.where(back, -self.retreat_m * (60 * u - 180 * u**2 + 120 * u**3)
                           / self.retreat_s**2, acc)
        c, sn = math.cos(self.yaw_path_rad), math.sin(self.yaw_path_rad)
        p = np.empty((t.size, 3))
        p[:, 0] = self.start_m[0] + c * dist
        p[:, 1] = self.start_m[1] + sn * dist
        p[:, 2] = self.start_m[2]
        v = np.zeros((t.size, 3))
        v[:, 0], v[:, 1] = c * speed, sn * speed
        a = np.zeros((t.size, 3))
        a[:, 0], a[:, 1] = c * acc, sn * acc
        return RefTable(t, p, v, a, np.full(t.size, self.yaw_rad), np.zeros(t.size))


def tilt_abort(limit_deg: float = 60.0) -> AbortRule:
    """The interaction trials' kill rule: CoM below 5 cm or tilt beyond ``limit_deg`` (the
    vehicle is out of control: a pilot kills it well before it flips)."""
    lim = math.radians(limit_deg)

    def rule(a: AbortInput) -> tuple[BoolArray, str]:
        tilt = np.arccos(np.clip(a.state.rot[:, 2, 2], -1.0, 1.0))
        bad = (a.state.p[:, 2] < 0.05) | (tilt > lim)
        return bad, f"unstable: tilt beyond {limit_deg:.0f} deg or CoM below 5 cm (kill switch)"

    return rule


def push_spec(*, name: str, task: Task, path: PushPath, duration_s: float,
              interactions: Callable[[ScenarioContext], Sequence[Interaction]],
              guidance: Callable[[ScenarioContext], PushGuidance],
              outcome: Callable[[RunRecord], Outcome], description: str,
              kill_deg: float = 55.0) -> ScenarioSpec:
    """The spec of an interaction mission flown along ``path``: the vehicle starts hovering
    at the path's start with its yaw, the reference is the path, the kill switch is
    :func:`tilt_abort` at ``kill_deg``; ``duration_s`` in s."""
    return ScenarioSpec(name=name, task=task, duration_s=duration_s,
                        initial_position_m=path.start_m, initial_yaw_rad=path.yaw_rad,
                        trajectory=path, interactions=interactions, guidance=guidance,
                        abort=tilt_abort(kill_deg), outcome=outcome, description=description)



def contacts_of(record: RunRecord, body: str) -> tuple[ContactTruth, ...]:
    """The true contact intervals with ``body``."""
    return tuple(c for c in record.contacts if c.body == body)


def merged_contact(contacts: tuple[ContactTruth, ...], gap_s: float = 0.15
                   ) -> ContactTruth | None:
    """The longest contact after merging intervals separated by less than ``gap_s`` (a
    bouncing pad), with duration-weighted mean and overall peak force."""
    if not contacts:
        return None
    groups: list[list[ContactTruth]] = [[contacts[0]]]
    for c in contacts[1:]:
        if c.start_s - groups[-1][-1].end_s <= gap_s:
            groups[-1].append(c)
        else:
            groups.append([c])
    best = max(groups, key=lambda g: g[-1].end_s - g[0].start_s)
    weights = np.array([max(c.duration_s, 1e-3) for c in best])
    mean = float(np.sum(weights * [c.mean_force_n for c in best]) / weights.sum())
    return ContactTruth(body=best[0].body, start_s=best[0].start_s, end_s=best[-1].end_s,
                        mean_force_n=mean, peak_force_n=max(c.peak_force_n for c in best))


def window(record: RunRecord, start_s: float, end_s: float) -> BoolArray:
    """Mask of the truth samples in [start_s, end_s]."""
    return (record.t >= start_s) & (record.t <= end_s)


def max_abs_pitch(record: RunRecord) -> float:
    """Largest |pitch| of the run up to its abort (the recordings' tail after the kill is the
    pilot's reaction time, not flight), rad."""
    keep = record.t <= record.aborted_at_s + 1e-9 if record.aborted_at_s is not None \
        else np.ones(record.t.size, dtype=bool)
    return float(np.max(np.abs(record.euler[keep, 1]))) if keep.any() else 0.0


class PushGuidance:
    """The interaction missions' guidance (runs every step before the controller).

    * The paper's control law has no contact-force term in either mode: Eq. 7 (the position
      PD on the reference, ``p_d'' = p_r'' + K_v (p_r' + K_p (p_r - p) - p')``), Eq. 8
      (``T_z,d = (m p_d'' - m g) . z_B``, quad mode), Eq. 9 (``f_b,d = R^T (m p_d'' - m g)``,
      duct mode) and Eq. 11-13 (its x_d part to the ducts, Eq. 16) are all there is, and Sec.
      IV tests the quad mode "under the same conditions" / "under the same setup". So by
      default both modes fly the same reference and the push (or pull) comes from the
      position error alone: the same ``m p_d''`` in both modes, produced by the ducts with the
      airframe level in duct mode, by tilting in quad mode (cart, door).
    * ``feedforward_m_s2`` (drawer and crate only, **both modes alike**, not in Eq. 7-16):
      while the reference advances and the head touches the object (the contact flag of the
      last step; for a rope from its first tension on: ``feed_after_first_contact``), the
      mission's planned contact force ``F / m`` is added to the reference acceleration along
      the push (p_r'' in Eq. 7). The same mission knowledge then reaches whatever can produce
      it: Eq. 11-13 hand it to the ducts in duct mode, the flatness mapping turns it into
      tilt in quad mode; there is no mode switch here. Measured consequence (the quad-mode
      pitch claims of the two tasks fail with it): docs/sim_calibration.md, "Mission
      knowledge in the two modes".
    * ``yaw_follows_contact``: after the first contact the yaw reference follows the estimated
      yaw while in contact (a yaw-compliant contact mode), so what turns the vehicle is the
      contact torque on its flat head, not the controller; between and after contacts it holds
      the last yaw of the contact. The compliance is limited to ``yaw_window_rad`` of the
      path's heading (beyond it the controller holds the edge of the window).
    * ``duct_ramp``: optional (t -> longitudinal force setpoint, N) for rig trials, duct mode
      only: handed to the flight controller (``Setpoint.duct_force_n``), which maps it through
      the duct mixer (Eq. 16) to the ESC commands, as a bench test through PX4 would.
    """

    def __init__(self, n: int, path: PushPath, feedforward_m_s2: float = 0.0,
                 yaw_follows_contact: bool = False, feed_after_first_contact: bool = False,
                 yaw_window_rad: float = math.pi,
                 duct_ramp: Callable[[float], float] | None = None) -> None:
        self.path = path
        self.ff = feedforward_m_s2
        self.yaw_follows = yaw_follows_contact
        self.ff_tension = feed_after_first_contact
        self.yaw_window = yaw_window_rad
        self.duct_ramp = duct_ramp
        self.touched = np.zeros(n, dtype=bool)
        self.yaw_hold = np.full(n, path.yaw_rad)
        self._dir = np.array([math.cos(path.yaw_path_rad), math.sin(path.yaw_path_rad), 0.0])

    def update(self, g: GuidanceInput) -> None:
        sp = g.setpoint
        if self.ff and self.path.push_start_s <= g.t < self.path.push_end_s:
            feed = g.in_contact | self.touched & self.ff_tension  # both modes alike
            sp.a[feed] += self.ff * self._dir
        self.touched |= g.in_contact
        if self.yaw_follows and self.touched.any():
            r = g.rot_est
            yaw_est = np.arctan2(r[:, 1, 0], r[:, 0, 0])
            dev = np.angle(np.exp(1j * (yaw_est - self.path.yaw_rad)))
            dev = np.clip(dev, -self.yaw_window, self.yaw_window)
            self.yaw_hold = np.where(g.in_contact, self.path.yaw_rad + dev, self.yaw_hold)
            sp.yaw = np.where(self.touched, self.yaw_hold, sp.yaw)
            sp.yaw_rate = np.where(self.touched, 0.0, sp.yaw_rate)
        if self.duct_ramp is not None:
            force = self.duct_ramp(g.t)
            sp.duct_force_n = np.where(g.duct, force, sp.duct_force_n)


def yaw_change(record: RunRecord, since_s: float, until_s: float | None = None) -> float:
    """Vehicle yaw at ``until_s`` (default: the end of the run) minus at ``since_s``
    (unwrapped), rad."""
    yaw = np.unwrap(record.euler[:, 2])
    i = min(int(np.searchsorted(record.t, since_s)), record.t.size - 1)
    j = record.t.size - 1 if until_s is None else \
        min(int(np.searchsorted(record.t, until_s)), record.t.size - 1)
    return float(yaw[j] - yaw[i])


def sustained_force(track: ObjectTrack, start_s: float, end_s: float,
                    window_s: float = 0.25) -> float:
    """Largest ``window_s`` moving average of the contact force magnitude in [start, end], N
    (what the object felt for long enough to matter, without the impact spikes)."""
    sel = (track.t >= start_s) & (track.t <= end_s)
    mag = np.sqrt(np.sum(track.force_w[sel] ** 2, axis=1))
    if mag.size == 0:
        return 0.0
    dt = float(np.median(np.diff(track.t))) if track.t.size > 1 else 1.0
    k = max(1, min(mag.size, round(window_s / dt)))
    return float(np.max(np.convolve(mag, np.ones(k) / k, mode="valid")))
