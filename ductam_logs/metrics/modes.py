"""Quad / duct mode segmentation.

Preferred source: the logged mode events (``events`` rows with kind ``mode`` and text ``duct`` or
``quad``; the ULog parser makes them from the ``ductam_mode`` topic). A mode holds from its event
until the next event of another mode, and the last one until the end of the trial.

Fallback: duct activity, in armed flight only (:mod:`.flight`: the log's arming state; the
whole window when the log does not say). A stretch where either ducted fan turns faster than
``activity_fraction`` of ``max_duct_rpm`` (or, without RPM, is *commanded* beyond
``activity_fraction``) is called duct mode, the rest of the armed time quad mode; stretches
shorter than ``min_segment_s`` are merged into their neighbours. A duct channel counts as
commanded only when its values are normalised commands (within -1..1: the disarmed 900 us PWM
normalises to -1.2, a constant -3 is no command) and change within the window (a constant output
is an unused or disarmed channel). A log that shows the vehicle never armed has no mode segments.
This is a proxy: a duct-mode flight with idle ducts reads as quad.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from ductam_logs.metrics.base import NotApplicable, Window
from ductam_logs.metrics.flight import FlightState, flight_state
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Mode, Trial

__all__ = [
    "ModeSegment",
    "ModeSegmentation",
    "SegmentationSource",
    "mode_reason",
    "mode_segments",
    "trial_mode",
]


class SegmentationSource(StrEnum):
    EVENTS = "events"
    DUCT_RPM = "duct_rpm"
    DUCT_COMMAND = "duct_command"


@dataclass(frozen=True)
class ModeSegment:
    """One stretch of one mode, trial clock s."""

    mode: Mode
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class ModeSegmentation:
    segments: tuple[ModeSegment, ...]
    source: SegmentationSource

    def modes(self) -> tuple[Mode, ...]:
        return tuple(dict.fromkeys(s.mode for s in self.segments))

    def mode_at(self, t_s: float) -> Mode:
        for s in self.segments:
            if s.start_s <= t_s <= s.end_s:
                return s.mode
        return Mode.UNKNOWN

    def duration(self, mode: Mode) -> float:
        return float(sum(s.duration_s for s in self.segments if s.mode is mode))


def _from_events(trial: Trial, end_s: float) -> tuple[ModeSegment, ...]:
    rows: list[tuple[float, Mode]] = []
    for s in trial.find(StreamKind.EVENTS):
        d = s.data
        sel = d["kind"].astype("string").str.lower() == "mode"
        for t, text in zip(d.loc[sel, "t"].to_numpy(np.float64),
                           d.loc[sel, "text"].astype("string").str.strip().str.lower(),
                           strict=True):
            if text in ("duct", "quad"):
                rows.append((float(t), Mode(str(text))))
    rows.sort(key=lambda r: r[0])
    segs: list[ModeSegment] = []
    for t, mode in rows:
        if segs and segs[-1].mode is mode:
            continue
        if segs:
            segs[-1] = ModeSegment(segs[-1].mode, segs[-1].start_s, t)
        segs.append(ModeSegment(mode, t, max(end_s, t)))
    return tuple(segs)


def _runs(t: npt.NDArray[np.float64], active: npt.NDArray[np.bool_],
          min_segment_s: float) -> tuple[ModeSegment, ...]:
    edges = np.flatnonzero(np.diff(active.astype(np.int8))) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [t.size]])
    segs: list[ModeSegment] = []
    for a, b in zip(starts, ends, strict=True):
        mode = Mode.DUCT if active[a] else Mode.QUAD
        t0, t1 = float(t[a]), float(t[b] if b < t.size else t[-1])
        if segs and (segs[-1].mode is mode or t1 - t0 < min_segment_s):
            segs[-1] = ModeSegment(segs[-1].mode, segs[-1].start_s, t1)
        elif segs and segs[-1].duration_s < min_segment_s:
            segs[-1] = ModeSegment(mode, segs[-1].start_s, t1)
        else:
            segs.append(ModeSegment(mode, t0, t1))
    merged: list[ModeSegment] = []
    for s in segs:
        if merged and merged[-1].mode is s.mode:
            merged[-1] = ModeSegment(s.mode, merged[-1].start_s, s.end_s)
        else:
            merged.append(s)
    return tuple(merged)


#: Largest |normalised command| of a duct output (-1..1; beyond it is no command).
COMMAND_LIMIT = 1.0 + 1e-6


def _armed_runs(t: npt.NDArray[np.float64], active: npt.NDArray[np.bool_],
                flight: FlightState, min_segment_s: float) -> tuple[ModeSegment, ...]:
    """Mode runs inside each armed interval (the whole span when arming is unknown)."""
    if not flight.arming_known:
        return _runs(t, active, min_segment_s) if t.size >= 2 else ()
    out: list[ModeSegment] = []
    for a, b in flight.armed:
        sel = (t >= a) & (t <= b)
        if sel.sum() >= 2:
            out.extend(_runs(t[sel], active[sel], min_segment_s))
    return tuple(out)


def _never_armed(flight: FlightState) -> NotApplicable | None:
    if flight.arming_known and not flight.armed:
        return NotApplicable(f"the log shows the vehicle never armed ({flight.arming_from}): "
                             "no flight, no mode")
    return None


def _commanded(vals: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.bool_], str]:
    """Per sample: a valid duct command (|u| <= 1) on a channel whose commands change; and why
    not, when no channel qualifies."""
    ok = np.zeros(vals.shape, dtype=bool)
    why = []
    for j, name in enumerate(("u5", "u6")):
        v = vals[:, j]
        valid = np.isfinite(v) & (np.abs(v) <= COMMAND_LIMIT)
        if not valid.any():
            fin = v[np.isfinite(v)]
            why.append(f"{name} holds no normalised command (values {np.min(fin):.3g}.."
                       f"{np.max(fin):.3g}, outside -1..1)" if fin.size else f"{name} is NaN")
        elif np.ptp(v[valid]) <= 1e-6:
            why.append(f"{name} is constant at {v[valid][0]:.3g} (not commanded)")
        else:
            ok[:, j] = valid
    return ok, "; ".join(why)


def mode_segments(
    trial: Trial,
    window: Window | None = None,
    activity_fraction: float = 0.05,
    min_segment_s: float = 0.5,
    flight: FlightState | None = None,
) -> ModeSegmentation | NotApplicable:
    """Segment the trial into quad / duct stretches (see the module docstring).

    ``flight``: the trial's flight state (:func:`~.flight.flight_state` when None).
    """
    win = Window.of(window)
    fl = flight_state(trial) if flight is None else flight
    _, end = trial.time_span()
    segs = _from_events(trial, float(end))
    if segs:
        clipped = []
        for s in segs:
            a = s.start_s if win.start_s is None else max(s.start_s, win.start_s)
            b = s.end_s if win.end_s is None else min(s.end_s, win.end_s)
            if b > a:
                clipped.append(ModeSegment(s.mode, a, b))
        if clipped:
            return ModeSegmentation(tuple(clipped), SegmentationSource.EVENTS)
    params = trial.meta.vehicle
    rpm = trial.frame(StreamKind.RPM)
    if rpm is not None and len(rpm) and np.isfinite(rpm[["rpm5", "rpm6"]].to_numpy()).any():
        part = win.clip(rpm)
        vals = np.abs(part[["rpm5", "rpm6"]].to_numpy(np.float64))
        active = np.nanmax(np.nan_to_num(vals, nan=0.0), axis=1) > (
            activity_fraction * params.max_duct_rpm)
        if (never := _never_armed(fl)) is not None:
            return never
        runs = _armed_runs(part["t"].to_numpy(np.float64), active, fl, min_segment_s)
        if runs:
            return ModeSegmentation(runs, SegmentationSource.DUCT_RPM)
    act = trial.frame(StreamKind.ACTUATORS)
    if act is not None and len(act) and np.isfinite(act[["u5", "u6"]].to_numpy()).any():
        part = win.clip(act)
        if (never := _never_armed(fl)) is not None:
            return never
        vals = part[["u5", "u6"]].to_numpy(np.float64)
        ok, why = _commanded(vals)
        if not ok.any():
            return NotApplicable(f"no mode events, no duct RPM, and the duct outputs are not "
                                 f"commanded: {why}")
        active = np.any(ok & (np.abs(np.nan_to_num(vals, nan=0.0)) > activity_fraction), axis=1)
        runs = _armed_runs(part["t"].to_numpy(np.float64), active, fl, min_segment_s)
        if runs:
            return ModeSegmentation(runs, SegmentationSource.DUCT_COMMAND)
        return NotApplicable("fewer than 2 duct-command samples in armed flight in the window")
    return NotApplicable("no mode events, no duct RPM and no duct commands in the window")


def mode_reason(trial: Trial, segmentation: ModeSegmentation | NotApplicable) -> str:
    """Why :func:`trial_mode` is unknown (``""`` when it is known)."""
    if trial_mode(trial, segmentation) is not Mode.UNKNOWN:
        return ""
    if isinstance(segmentation, NotApplicable):
        return segmentation.reason
    if segmentation.source is SegmentationSource.DUCT_COMMAND:
        return ("the manifest states no mode and the log has no mode events and no duct RPM; "
                "duct commands alone do not tell the mode")
    return "no mode segments"


def trial_mode(trial: Trial, segmentation: ModeSegmentation | NotApplicable) -> Mode:
    """The trial's mode: the manifest's when given, else from the segmentation (both: mixed);
    unknown when the segmentation rests on duct commands only."""
    if trial.meta.mode is not Mode.UNKNOWN:
        return trial.meta.mode
    if isinstance(segmentation, NotApplicable):
        return Mode.UNKNOWN
    if segmentation.source is SegmentationSource.DUCT_COMMAND:
        # commands on outputs 5-6 of a log without RPMs say too little (a plain quadrotor's
        # auxiliary outputs read as "active"): no mode from them
        return Mode.UNKNOWN
    modes = set(segmentation.modes())
    if modes == {Mode.DUCT, Mode.QUAD}:
        return Mode.MIXED
    return modes.pop() if modes else Mode.UNKNOWN
