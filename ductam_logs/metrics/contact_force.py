"""Force over each contact: impulse, the sensor's tare before it, and force-tracking error.

Inputs: the measured force stream the contacts were detected on (columns ``fx, fy, fz`` in N,
sensor axes, trial clock s) and the contact intervals. Per contact:

* **tare** (N): the mean of each force component over the ``tare_window_s`` before the contact
  starts (ending ``tare_gap_s`` before it, so the approach's first touch is not in it), and its
  magnitude. A sensor that reads 0.3 N with nothing touching it has a 0.3 N tare; the impulse
  and the force-tracking error below are of the tare-corrected force.
* **impulse** (N s): the time integral (trapezoid over the samples inside the contact) of the
  tare-corrected force magnitude ``|F - F_tare|``.
* **force-tracking error** (N): where a commanded or planned force is logged (a ``force`` stream
  whose topic names it a setpoint, command or reference: :data:`COMMAND_WORDS`), the RMS of
  ``|F - F_tare| - |F_cmd|`` over the contact, the command interpolated at the measured times.
  The trial model has no dedicated stream kind for it, so this is a naming convention.

No force stream, no contact, or no sample before the first contact: :class:`NotApplicable` with
the reason (per contact the tare is None when its window has no sample).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.contact import Contact
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = ["COMMAND_WORDS", "ContactForce", "ContactForces", "command_stream",
           "contact_forces", "measured_stream"]

FloatArray = npt.NDArray[np.float64]

#: A force stream whose topic (or source) contains one of these is a commanded/planned force.
COMMAND_WORDS = ("setpoint", "command", "cmd", "reference", "planned", "desired")
_AXES = ("fx", "fy", "fz")


@dataclass(frozen=True)
class ContactForce:
    """One contact's force figures (N, N s); None where the data do not allow it."""

    start_s: float
    end_s: float
    impulse_ns: float | None
    tare_n: float | None
    tare_xyz_n: tuple[float, float, float] | None
    tracking_rmse_n: float | None


@dataclass(frozen=True)
class ContactForces:
    """Every contact's :class:`ContactForce`, the measured stream and the command (if any)."""

    contacts: tuple[ContactForce, ...]
    source: str
    command_source: str | None
    tare_window_s: float
    command_reason: str = ""

    @property
    def total_impulse_ns(self) -> float | None:
        vals = [c.impulse_ns for c in self.contacts if c.impulse_ns is not None]
        return float(sum(vals)) if vals else None

    @property
    def first_tare_n(self) -> float | None:
        return next((c.tare_n for c in self.contacts if c.tare_n is not None), None)

    @property
    def tracking_rmse_n(self) -> float | None:
        """RMS force-tracking error over all contacts (weighted by samples: one pooled RMS)."""
        vals = [c.tracking_rmse_n for c in self.contacts if c.tracking_rmse_n is not None]
        return float(np.sqrt(np.mean(np.square(vals)))) if vals else None


def _is_command(stream: Stream) -> bool:
    text = f"{stream.topic} {stream.source}".lower()
    return any(w in text for w in COMMAND_WORDS)


def measured_stream(trial: Trial, source: str | None = None) -> Stream | None:
    """The measured force stream (from ``source`` when given), not a command."""
    streams = [s for s in trial.find(StreamKind.FORCE) if s.samples and not _is_command(s)]
    for s in streams:
        if source is None or s.source == source:
            return s
    return streams[0] if streams else None


def command_stream(trial: Trial) -> Stream | None:
    """The commanded or planned force stream, if one is logged (see :data:`COMMAND_WORDS`)."""
    return next((s for s in trial.find(StreamKind.FORCE) if s.samples and _is_command(s)), None)


def _xyz(stream: Stream) -> tuple[FloatArray, FloatArray]:
    data = stream.data
    t = data["t"].to_numpy(np.float64)
    f = np.column_stack([data[c].to_numpy(np.float64) if c in data.columns
                         else np.zeros(t.size) for c in _AXES])
    f[~np.isfinite(f)] = np.nan
    return t, f


def contact_forces(trial: Trial, contacts: Sequence[Contact], source: str | None = None,
                   tare_window_s: float = 0.5, tare_gap_s: float = 0.05
                   ) -> ContactForces | NotApplicable:
    """Impulse, tare and force-tracking error of each contact (see the module docstring)."""
    meas = measured_stream(trial, source)
    if meas is None:
        return NotApplicable("no measured force stream")
    if not contacts:
        return NotApplicable("no contact detected")
    t, f = _xyz(meas)
    cmd = command_stream(trial)
    cmd_t = cmd_mag = None
    reason = "no commanded or planned force logged (a force stream named setpoint/command)"
    if cmd is not None:
        ct, cf = _xyz(cmd)
        ok = np.isfinite(cf).all(axis=1)
        if ok.sum() >= 2:
            cmd_t, cmd_mag = ct[ok], np.linalg.norm(cf[ok], axis=1)
            reason = ""
        else:
            reason = f"the commanded force {cmd.topic} has fewer than 2 finite samples"
    out = []
    for c in sorted(contacts, key=lambda c: c.start_s):
        pre = (t >= c.start_s - tare_gap_s - tare_window_s) & (t < c.start_s - tare_gap_s)
        pre &= np.isfinite(f).all(axis=1)
        tare = f[pre].mean(axis=0) if pre.any() else None
        inside = (t >= c.start_s) & (t <= c.end_s) & np.isfinite(f).all(axis=1)
        corrected = f[inside] - (tare if tare is not None else 0.0)
        mag = np.linalg.norm(corrected, axis=1)
        impulse = float(np.trapezoid(mag, t[inside])) if mag.size >= 2 else None
        rmse = None
        if cmd_t is not None and cmd_mag is not None and mag.size:
            within = (t[inside] >= cmd_t[0]) & (t[inside] <= cmd_t[-1])
            if within.any():
                want = np.interp(t[inside][within], cmd_t, cmd_mag)
                rmse = float(np.sqrt(np.mean((mag[within] - want) ** 2)))
        out.append(ContactForce(
            c.start_s, c.end_s, impulse,
            None if tare is None else float(np.linalg.norm(tare)),
            None if tare is None else (float(tare[0]), float(tare[1]), float(tare[2])), rmse))
    return ContactForces(tuple(out), f"{meas.source}:{meas.topic}",
                         None if cmd is None else f"{cmd.source}:{cmd.topic}", tare_window_s,
                         reason)
