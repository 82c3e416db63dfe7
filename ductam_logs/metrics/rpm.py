"""Fan speed profiles: ducted fans T5, T6 (signed: negative = reversed = pull) and rotors T1-T4.

Per fan, over the window: signed mean, mean |rpm|, peak (the signed value of the largest |rpm|),
mean during contact (over the union of the contact intervals), and the sign of the effort
(ducts ``push`` / ``pull`` / ``idle``, rotors ``spinning`` / ``idle``: the sign of the mean during
contact, else of the peak; ``idle`` when below ``idle_fraction`` of the maximum speed).

Both ducts together (the ``duct_*`` metrics):

* ``duct_mean_rpm``: mean |rpm| of both ducts' samples: the speed the ducts ran at (a signed
  mean of a push ramp and a pull ramp is 0 although the ducts ran at full speed both ways);
* ``duct_peak_rpm``: the peak in the task's direction (``direction``: +1 push tasks, -1 pull
  tasks) during contact: the largest signed rpm times ``direction`` over the contact samples
  (a pull spike at the release of a push is not the push's peak); without a task direction or
  without contact, the signed value of the largest |rpm| in the window;
* ``duct_sign``: from the samples where a duct runs beyond the idle speed (during contact when
  there is one, else in the window): ``push`` / ``pull`` when at least ``DOMINANT`` of them turn
  one way, ``push+pull`` when both ways, ``idle`` when none runs.
``aligned`` is the RPM stream on a time axis
relative to the first contact onset (``t_rel_s``; the paper's RPM figures start at contact).
All values are in rpm (rev/min), on the stream's own samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ductam_logs.metrics.base import MIN_SAMPLES, NotApplicable, Window
from ductam_logs.metrics.contact import Contact
from ductam_logs.model.trial import VehicleParams

__all__ = ["FanProfile", "RpmProfiles", "rpm_profiles"]

DUCTS = ("rpm5", "rpm6")
#: Fraction of the active duct samples that makes one direction the duct sign.
DOMINANT = 0.8
ROTORS = ("rpm1", "rpm2", "rpm3", "rpm4")


@dataclass(frozen=True)
class FanProfile:
    """One fan's speed statistics, rpm."""

    channel: str
    mean_rpm: float
    mean_abs_rpm: float
    peak_rpm: float
    contact_mean_rpm: float | None
    sign: str
    samples: int


@dataclass(frozen=True, eq=False)
class RpmProfiles:
    """Fan speed statistics over a window and the profile aligned to contact onset.

    ``duct_*`` combine both ducts (module docstring); ``None`` where the ducts have no finite
    samples. ``duct_peak_rule`` says which peak rule applied (for provenance).
    """

    ducts: tuple[FanProfile, ...]
    rotors: tuple[FanProfile, ...]
    duct_mean_rpm: float | None
    duct_peak_rpm: float | None
    duct_contact_mean_rpm: float | None
    duct_sign: str | None
    onset_s: float | None
    aligned: pd.DataFrame | None
    window: Window
    duct_peak_rule: str = ""


def _sign(value: float, limit: float, rotor: bool = False) -> str:
    if abs(value) < limit:
        return "idle"
    if rotor:
        return "spinning"
    return "push" if value > 0 else "pull"


def _in_contacts(t: np.ndarray, contacts: Sequence[Contact]) -> np.ndarray:
    m = np.zeros(t.shape, dtype=bool)
    for c in contacts:
        m |= (t >= c.start_s) & (t <= c.end_s)
    return m


def _profile(t: np.ndarray, v: np.ndarray, name: str, contacts: Sequence[Contact],
             idle: float, rotor: bool = False) -> FanProfile | None:
    ok = np.isfinite(v)
    if ok.sum() < MIN_SAMPLES:
        return None
    tv, vv = t[ok], v[ok]
    peak = float(vv[np.argmax(np.abs(vv))])
    cm = _in_contacts(tv, contacts)
    contact_mean = float(vv[cm].mean()) if cm.any() else None
    sign = _sign(contact_mean if contact_mean is not None else peak, idle, rotor)
    return FanProfile(name, float(vv.mean()), float(np.abs(vv).mean()), peak, contact_mean,
                      sign, int(ok.sum()))


def rpm_profiles(
    rpm: pd.DataFrame,
    params: VehicleParams,
    contacts: Sequence[Contact] = (),
    window: Window | None = None,
    *,
    pre_s: float = 1.0,
    post_s: float = 5.0,
    idle_fraction: float = 0.05,
    direction: int = 0,
) -> RpmProfiles | NotApplicable:
    """Fan profiles of an RPM frame over ``window`` (see the module docstring).

    ``direction``: +1 a push task, -1 a pull task, 0 none (figure-8, rig, unknown).
    """
    win = Window.of(window)
    part = win.clip(rpm)
    if len(part) < MIN_SAMPLES:
        return NotApplicable(f"only {len(part)} rpm samples in window {win.describe()}")
    t = part["t"].to_numpy(np.float64)
    ducts = tuple(p for c in DUCTS
                  if (p := _profile(t, part[c].to_numpy(np.float64), c, contacts,
                                    idle_fraction * params.max_duct_rpm)) is not None)
    rotors = tuple(p for c in ROTORS
                   if (p := _profile(t, part[c].to_numpy(np.float64), c, contacts,
                                     idle_fraction * params.max_rotor_rpm, True)) is not None)
    if not ducts and not rotors:
        return NotApplicable("no finite fan speed in the rpm stream")
    duct_mean = duct_peak = duct_contact = None
    duct_sign = None
    if ducts:
        dv = part[[p.channel for p in ducts]].to_numpy(np.float64)
        dt = np.repeat(t[:, None], dv.shape[1], axis=1)
        ok = np.isfinite(dv)
        vals, times = dv[ok], dt[ok]
        duct_mean = float(np.abs(vals).mean())
        cm = _in_contacts(times, contacts)
        duct_contact = float(vals[cm].mean()) if cm.any() else None
        if direction and cm.any():
            duct_peak = float(direction * np.max(direction * vals[cm]))
            rule = (f"largest {'push (+)' if direction > 0 else 'pull (-)'} rpm during contact "
                    "(the task's direction)")
        else:
            duct_peak = float(vals[np.argmax(np.abs(vals))])
            rule = "signed value of the largest |rpm| in the window" + (
                "" if direction else " (no task direction)")
        duct_sign = _direction(vals[cm] if cm.any() else vals,
                               idle_fraction * params.max_duct_rpm)
    else:
        rule = ""
    onset = min((c.start_s for c in contacts), default=None)
    aligned = None
    if onset is not None:
        sel = (rpm["t"] >= onset - pre_s) & (rpm["t"] <= onset + post_s)
        aligned = rpm.loc[sel].copy()
        aligned.insert(0, "t_rel_s", aligned["t"] - onset)
        aligned = aligned.reset_index(drop=True)
    return RpmProfiles(ducts, rotors, duct_mean, duct_peak, duct_contact, duct_sign, onset,
                       aligned, win, rule)


def _direction(vals: np.ndarray, idle: float) -> str:
    """``push`` / ``pull`` / ``push+pull`` / ``idle`` of duct samples (module docstring)."""
    push = int((vals > idle).sum())
    pull = int((vals < -idle).sum())
    active = push + pull
    if active == 0:
        return "idle"
    if push >= DOMINANT * active:
        return "push"
    if pull >= DOMINANT * active:
        return "pull"
    return "push+pull"
