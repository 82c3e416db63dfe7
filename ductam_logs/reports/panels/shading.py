"""Background bands on the time axis from the trial's events: flight modes, disarmed, contacts.

Read from the events streams the parsers write (see ``ductam_logs/parsers/ulog_events.py``):
``info`` rows ``nav_state N (NAME)`` (PX4 navigation state), ``armed`` / ``disarmed``, and
``mode`` rows ``quad`` / ``duct`` (DuctAM's mode switch). A state lasts from its event to the next
one of its kind, the last one to the end of the trial.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Trial
from ductam_logs.reports.panels.model import Band

__all__ = ["CONTACT_COLOUR", "StateChange", "bands_for", "contact_bands", "state_changes"]

CONTACT_COLOUR = "#f2b134"
DISARMED_COLOUR = "#7f7f7f"
_MODE_COLOURS = ("#9ecae1", "#a1d99b", "#fdae6b", "#bcbddc", "#fdd0a2", "#c7e9c0", "#dadaeb")
_DUCT_MODES = {"duct": "#6baed6", "quad": "#fc9272"}


def _states(times: Sequence[float], labels: Sequence[str], end_s: float
            ) -> list[tuple[float, float, str]]:
    out = []
    for i, (t, label) in enumerate(zip(times, labels, strict=True)):
        stop = times[i + 1] if i + 1 < len(times) else end_s
        if stop > t:
            out.append((t, stop, label))
    return out


@dataclass(frozen=True)
class StateChange:
    """One change of a state at ``t_s`` (trial clock): ``kind`` is ``armed`` (``armed`` /
    ``disarmed``), ``flight_mode`` (PX4 navigation state name) or ``duct_mode`` (``duct`` /
    ``quad``)."""

    kind: str
    t_s: float
    state: str


_SEGMENT_KINDS = {"arming": "armed", "flight_mode": "flight_mode", "ductam_mode": "duct_mode",
                  "landed": "landed"}


def state_changes(trial: Trial) -> tuple[StateChange, ...]:
    """Armed, flight-mode, DuctAM duct/quad (and landed) changes, by time: from the trial's
    flight segments (:mod:`ductam_logs.model.segments`, what the parser read) when it has any,
    else from the events streams."""
    out: list[StateChange] = []
    for interval in trial.segments.intervals:
        kind = _SEGMENT_KINDS.get(interval.kind.value)
        if kind is not None and math.isfinite(interval.t_start_s):
            out.append(StateChange(kind, float(interval.t_start_s), interval.value))
    if out:
        return tuple(sorted(out, key=lambda c: c.t_s))
    for stream in trial.find(StreamKind.EVENTS):
        for t, kind, text in stream.data[["t", "kind", "text"]].itertuples(index=False):
            text = str(text)
            if not math.isfinite(float(t)):
                continue
            if kind == "info" and text.startswith("nav_state"):
                name = text.split("(", 1)[-1].rstrip(")") if "(" in text else text
                out.append(StateChange("flight_mode", float(t), name))
            elif kind == "info" and text in ("armed", "disarmed"):
                out.append(StateChange("armed", float(t), text))
            elif kind == "mode" and text in _DUCT_MODES:
                out.append(StateChange("duct_mode", float(t), text))
    return tuple(sorted(out, key=lambda c: c.t_s))


def bands_for(trial: Trial) -> tuple[Band, ...]:
    """Flight-mode bands (PX4 nav_state, DuctAM duct/quad) and disarmed intervals."""
    _, end = trial.time_span()
    if not math.isfinite(end):
        return ()
    nav_t: list[float] = []
    nav: list[str] = []
    arm_t: list[float] = []
    arm: list[str] = []
    mode_t: list[float] = []
    mode: list[str] = []
    for stream in trial.find(StreamKind.EVENTS):
        for t, kind, text in stream.data[["t", "kind", "text"]].itertuples(index=False):
            text = str(text)
            if kind == "info" and text.startswith("nav_state"):
                nav_t.append(float(t))
                nav.append(text.split("(", 1)[-1].rstrip(")") if "(" in text else text)
            elif kind == "info" and text in ("armed", "disarmed"):
                arm_t.append(float(t))
                arm.append(text)
            elif kind == "mode" and text in _DUCT_MODES:
                mode_t.append(float(t))
                mode.append(text)
    bands: list[Band] = []
    colours: dict[str, str] = {}
    for a, b, label in _states(nav_t, nav, end):
        colour = colours.setdefault(label, _MODE_COLOURS[len(colours) % len(_MODE_COLOURS)])
        bands.append(Band(a, b, label, colour, 0.18))
    for a, b, label in _states(mode_t, mode, end):
        bands.append(Band(a, b, f"{label} mode", _DUCT_MODES[label], 0.12))
    for a, b, label in _states(arm_t, arm, end):
        if label == "disarmed":
            bands.append(Band(a, b, "disarmed", DISARMED_COLOUR, 0.22))
    return tuple(bands)


def contact_bands(contacts: Sequence[tuple[float, float]]) -> tuple[Band, ...]:
    """Contact intervals (s) as bands."""
    return tuple(Band(a, b, "contact", CONTACT_COLOUR, 0.3) for a, b in contacts)
