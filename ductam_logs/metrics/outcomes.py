"""Task outcomes of an interaction trial (paper Sec. IV-D, IV-E).

* ``object_displacement_m``: net 3-D translation of the object (cart, drawer, crate) between the
  first and last object samples in the window, m; ``object_rotation_deg``: net rotation angle
  (door, toppled crate), deg.
* ``time_to_contact_s``: first contact start minus the trial origin (t = 0 of the flight log's
  clock unless given), s (the paper's "contacted the door at t = 2.4 s");
  ``approach_time_s``: first contact start minus the time the reference started moving
  (the paper's crate: "from t = 0 to 1 s, DuctAM approached the crate").
* ``object.travel_time_s`` / ``object.turn_time_s``: from the first contact until the object's
  displacement / rotation reaches 97 % of its final value (door shut, drawer open).
* ``contact_duration_s``: the longest continuous contact, s (the paper's "maintained continuous
  contact for 6.2 s"); ``contact_total_s``: all contacts together.
* ``pitch_during_contact``: Eq. (17) statistics from the first contact start to the last end.
* ``yaw_change_deg``: vehicle yaw (unwrapped) at the last contact end minus at the first start.
* ``release``: stability after the last contact ends (loss of contact): peak |pitch| (deg) and
  largest distance from the release position (m) within ``release_window_s`` after it, and the
  settling time: from release until |pitch| stays below ``settle_band_deg`` for the rest of the
  data (at least ``min_settled_s`` of it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from ductam_logs.metrics.attitude import AttitudeResult, attitude_angles, attitude_stats
from ductam_logs.metrics.base import NotApplicable, Window
from ductam_logs.metrics.contact import Contact
from ductam_logs.metrics.resample import interp_columns
from ductam_logs.model.frames import matrix_from_quat

__all__ = [
    "ObjectMotion",
    "Outcomes",
    "ReleaseStability",
    "object_motion",
    "release_stability",
    "task_outcomes",
]


@dataclass(frozen=True)
class ReleaseStability:
    """Vehicle behaviour after the last contact ends at ``release_s`` (s)."""

    release_s: float
    peak_abs_pitch_deg: float
    position_deviation_m: float | NotApplicable
    settling_time_s: float | NotApplicable


_NOT_COMPUTED = NotApplicable("not computed (no contact)")


@dataclass(frozen=True)
class ObjectMotion:
    """Net motion of an object over the window, and how long after the first contact it got
    there: ``travel_time_s`` / ``turn_time_s`` = first contact start to the first time the
    displacement / rotation from the contact pose reaches ``GOAL_FRACTION`` of its final value
    (the paper's "pushed for 3.1 s until it was fully closed", "opened after 2.5 s")."""

    body: str
    displacement_m: float
    rotation_deg: float | NotApplicable
    travel_time_s: float | NotApplicable = _NOT_COMPUTED
    turn_time_s: float | NotApplicable = _NOT_COMPUTED


#: Fraction of the final displacement / rotation that counts as the object's goal reached.
GOAL_FRACTION = 0.97
#: Least final displacement (m) / rotation (deg) for a travel / turn time to be meaningful.
MIN_TRAVEL_M = 0.02
MIN_TURN_DEG = 3.0


@dataclass(frozen=True)
class Outcomes:
    """Outcome figures of one trial; each is a value or :class:`NotApplicable` with the reason."""

    object: ObjectMotion | NotApplicable
    time_to_contact_s: float | NotApplicable
    approach_time_s: float | NotApplicable
    contact_duration_s: float | NotApplicable
    contact_total_s: float | NotApplicable
    pitch_during_contact: AttitudeResult | NotApplicable
    yaw_change_deg: float | NotApplicable
    release: ReleaseStability | NotApplicable


def object_motion(
    position: pd.DataFrame | None, attitude: pd.DataFrame | None, body: str, window: Window
) -> ObjectMotion | NotApplicable:
    """Net translation (m) and rotation (deg) of an object over the window."""
    if position is None:
        return NotApplicable(f"no position stream for object {body!r}")
    part = window.clip(position)
    xyz = part[["x", "y", "z"]].to_numpy(np.float64)
    ok = np.all(np.isfinite(xyz), axis=1)
    if ok.sum() < 2:
        return NotApplicable(f"only {int(ok.sum())} finite positions of object {body!r}")
    good = xyz[ok]
    disp = float(np.linalg.norm(good[-1] - good[0]))
    rot: float | NotApplicable = NotApplicable(f"no attitude stream for object {body!r}")
    if attitude is not None:
        a = window.clip(attitude)
        q = a[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)
        qok = np.all(np.isfinite(q), axis=1)
        if qok.sum() >= 2:
            r0, r1 = matrix_from_quat(q[qok][[0, -1]])
            rel = r1 @ r0.T
            rot = float(np.degrees(np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0))))
        else:
            rot = NotApplicable(f"only {int(qok.sum())} finite orientations of {body!r}")
    return ObjectMotion(body, disp, rot)


def _goal_time(t: np.ndarray, progress: np.ndarray, start_s: float, minimum: float,
               what: str) -> float | NotApplicable:
    after = t >= start_s
    if after.sum() < 2:
        return NotApplicable(f"no {what} samples after the first contact")
    tt, pp = t[after], progress[after]
    final = float(pp[-1])
    if not final >= minimum:
        return NotApplicable(f"the object's {what} after the first contact, {final:.3g}, is "
                             f"below {minimum:g}")
    reached = np.flatnonzero(pp >= GOAL_FRACTION * final)
    return float(tt[reached[0]] - start_s)


def goal_times(motion: ObjectMotion, position: pd.DataFrame, attitude: pd.DataFrame | None,
               contact_start_s: float, window: Window) -> ObjectMotion:
    """``motion`` with its travel and turn times after ``contact_start_s`` filled in."""
    part = window.clip(position)
    t = part["t"].to_numpy(np.float64)
    xyz = part[["x", "y", "z"]].to_numpy(np.float64)
    ok = np.all(np.isfinite(xyz), axis=1)
    travel: float | NotApplicable = NotApplicable("no finite object positions")
    if ok.sum() >= 2:
        p0 = interp_columns(part.loc[ok], np.array([contact_start_s]), ["x", "y", "z"])[0]
        if np.all(np.isfinite(p0)):
            d = np.linalg.norm(xyz[ok] - p0, axis=1)
            travel = _goal_time(t[ok], d, contact_start_s, MIN_TRAVEL_M, "displacement (m)")
        else:
            travel = NotApplicable("no object position at the first contact")
    turn: float | NotApplicable = NotApplicable("no object attitude stream")
    if attitude is not None:
        a = window.clip(attitude)
        ta = a["t"].to_numpy(np.float64)
        q = a[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)
        qok = np.all(np.isfinite(q), axis=1)
        before = np.flatnonzero(qok & (ta <= contact_start_s))
        if qok.sum() >= 2 and before.size:
            rot = matrix_from_quat(q[qok])
            r0 = matrix_from_quat(q[before[-1]])[0]
            rel = np.einsum("nij,kj->nik", rot, r0)   # R(t) R0^T
            ang = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2,
                                               -1.0, 1.0)))
            turn = _goal_time(ta[qok], ang, contact_start_s, MIN_TURN_DEG, "rotation (deg)")
        else:
            turn = NotApplicable("no object orientation before the first contact")
    return replace(motion, travel_time_s=travel, turn_time_s=turn)


def release_stability(
    attitude: pd.DataFrame,
    position: pd.DataFrame | None,
    release_s: float,
    *,
    release_window_s: float = 1.0,
    settle_band_deg: float = 3.0,
    min_settled_s: float = 0.5,
) -> ReleaseStability | NotApplicable:
    """Peak |pitch|, position deviation and settling time after ``release_s`` (see module doc)."""
    t = attitude["t"].to_numpy(np.float64)
    pitch = np.degrees(attitude_angles(attitude)[:, 1])
    ok = np.isfinite(pitch)
    after = ok & (t >= release_s)
    first = after & (t <= release_s + release_window_s)
    if first.sum() < 3:
        return NotApplicable(f"fewer than 3 attitude samples in the {release_window_s} s after "
                             f"release at {release_s:.3f} s")
    peak = float(np.max(np.abs(pitch[first])))
    dev: float | NotApplicable = NotApplicable("no vehicle position stream")
    if position is not None:
        p0 = interp_columns(position, np.array([release_s]), ["x", "y", "z"])[0]
        sel = (position["t"] >= release_s) & (position["t"] <= release_s + release_window_s)
        pp = position.loc[sel, ["x", "y", "z"]].to_numpy(np.float64)
        d = np.linalg.norm(pp - p0, axis=1)
        d = d[np.isfinite(d)]
        dev = float(d.max()) if d.size else NotApplicable(
            f"no finite position near the release at {release_s:.3f} s")
    ta, pa = t[after], np.abs(pitch[after])
    outside = np.flatnonzero(pa >= settle_band_deg)
    settle: float | NotApplicable
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == pa.size - 1 or ta[-1] - ta[outside[-1] + 1] < min_settled_s:
        settle = NotApplicable(f"|pitch| does not stay below {settle_band_deg} deg for "
                               f"{min_settled_s} s before the data ends")
    else:
        settle = float(ta[outside[-1] + 1] - release_s)
    return ReleaseStability(release_s, peak, dev, settle)


def task_outcomes(
    contacts: Sequence[Contact] | NotApplicable,
    vehicle_attitude: pd.DataFrame | None,
    vehicle_position: pd.DataFrame | None,
    object_position: pd.DataFrame | None,
    object_attitude: pd.DataFrame | None,
    object_body: str | None,
    window: Window | None = None,
    origin_s: float = 0.0,
    approach_start_s: float | None = None,
) -> Outcomes:
    """All outcome figures (module docstring); never raises on missing data."""
    win = Window.of(window)
    obj: ObjectMotion | NotApplicable = (
        object_motion(object_position, object_attitude, object_body, win)
        if object_body else NotApplicable("the trial names no object (manifest 'objects')"))
    if isinstance(contacts, NotApplicable):
        na = NotApplicable(f"no contact detection: {contacts.reason}")
        return Outcomes(obj, na, na, na, na, na, na, na)
    if not contacts:
        na = NotApplicable("no contact detected")
        return Outcomes(obj, na, na, na, na, na, na, na)
    first = min(c.start_s for c in contacts)
    last = max(c.end_s for c in contacts)
    longest = max(c.duration_s for c in contacts)
    total = float(sum(c.duration_s for c in contacts))
    pitch: AttitudeResult | NotApplicable = NotApplicable("no vehicle attitude stream")
    yaw: float | NotApplicable = NotApplicable("no vehicle attitude stream")
    release: ReleaseStability | NotApplicable = NotApplicable("no vehicle attitude stream")
    if vehicle_attitude is not None:
        pitch = attitude_stats(vehicle_attitude, Window(first, last))
        part = Window(first, last).clip(vehicle_attitude)
        y = attitude_angles(part)[:, 2]
        y = y[np.isfinite(y)]
        yaw = (float(np.degrees(np.unwrap(y)[-1] - y[0])) if y.size >= 2
               else NotApplicable("fewer than 2 yaw samples during contact"))
        release = release_stability(vehicle_attitude, vehicle_position, last)
    if isinstance(obj, ObjectMotion) and object_position is not None:
        obj = goal_times(obj, object_position, object_attitude, first, win)
    approach: float | NotApplicable = NotApplicable(
        "no reference motion before the first contact (approach start unknown)")
    if approach_start_s is not None and approach_start_s < first:
        approach = first - approach_start_s
    return Outcomes(obj, first - origin_s, approach, longest, total, pitch, yaw, release)
