"""Panels of a comparison: several trials overlaid on one clock, aligned at a chosen event.

Each trial's time axis is shifted so that the event (:class:`AlignEvent`) is at t = 0:

* ``start``: the trial's first sample (no shift beyond the trial's own clock origin);
* ``takeoff``: the first ``in_air`` interval of the flight segments (PX4's land detector), else
  the first time the vehicle is 0.10 m above its first height (:data:`TAKEOFF_RISE_M`);
* ``lap-start``: the position setpoint starts to move
  (:func:`~ductam_logs.metrics.tracking.active_reference_window`);
* ``first-contact``: the start of the trial's first contact.

A trial without the event keeps its own clock (offset 0) and the reason is returned
(:class:`Alignment`), so the page says which trials are not aligned. Panels: x-y path (not
shifted), position per axis (m), pitch (deg), horizontal tracking error (cm), mean duct speed
(rpm), measured force magnitude (N); each trial one colour, its contacts shaded in it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from ductam_logs.metrics.tracking import active_reference_window
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial
from ductam_logs.reports.panels.model import Band, Line, Panel, PanelKind, PanelSet, SeriesTable
from ductam_logs.reports.panels.series import make_table, make_xy_table

__all__ = ["TAKEOFF_RISE_M", "TRIAL_COLOURS", "AlignEvent", "Alignment", "align",
           "overlay_panels"]

FloatArray = npt.NDArray[np.float64]

TAKEOFF_RISE_M = 0.10
TRIAL_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf",
                 "#e377c2")


class AlignEvent(StrEnum):
    """The event the trials of a comparison are aligned at (t = 0)."""

    START = "start"
    TAKEOFF = "takeoff"
    LAP_START = "lap-start"
    FIRST_CONTACT = "first-contact"


@dataclass(frozen=True)
class Alignment:
    """Where a trial's event is on its own clock (s); ``offset_s`` 0 and a reason when absent."""

    trial: str
    event: AlignEvent
    offset_s: float
    found: bool
    reason: str = ""


def _stream(trial: Trial, kind: StreamKind) -> Stream | None:
    return next((s for s in trial.find(kind, trial.meta.vehicle_body) if s.samples > 1), None)


def align(trial: Trial, contacts: Sequence[tuple[float, float]], event: AlignEvent) -> Alignment:
    """The time of ``event`` in ``trial`` (see the module docstring)."""
    name = trial.meta.name
    if event is AlignEvent.START:
        a, _ = trial.time_span()
        return Alignment(name, event, a if math.isfinite(a) else 0.0, math.isfinite(a),
                         "" if math.isfinite(a) else "the trial has no sample")
    if event is AlignEvent.FIRST_CONTACT:
        if contacts:
            return Alignment(name, event, min(a for a, _ in contacts), True)
        return Alignment(name, event, 0.0, False, "no contact detected")
    if event is AlignEvent.TAKEOFF:
        air = [i for i in trial.segments.intervals
               if i.kind.value == "landed" and i.value == "in_air" and math.isfinite(i.t_start_s)]
        if air:
            return Alignment(name, event, min(i.t_start_s for i in air), True,
                             "from the land detector")
        pos = _stream(trial, StreamKind.POSITION)
        if pos is None:
            return Alignment(name, event, 0.0, False, "no vehicle position")
        z = pos.data["z"].to_numpy(np.float64)
        t = pos.data["t"].to_numpy(np.float64)
        ok = np.isfinite(z)
        if not ok.any():
            return Alignment(name, event, 0.0, False, "no finite height")
        up = np.flatnonzero(ok & (z > z[ok][0] + TAKEOFF_RISE_M))
        if up.size == 0:
            return Alignment(name, event, 0.0, False,
                             f"the vehicle never rises {TAKEOFF_RISE_M} m above its first height")
        return Alignment(name, event, float(t[up[0]]), True,
                         f"first {TAKEOFF_RISE_M} m above the first height")
    ref = _stream(trial, StreamKind.REFERENCE)
    if ref is None:
        return Alignment(name, event, 0.0, False, "no position setpoint")
    win = active_reference_window(ref.data)
    if win.start_s is None:
        return Alignment(name, event, 0.0, False, "the setpoint never moves")
    return Alignment(name, event, float(win.start_s), True, "the setpoint starts to move")


def _per_trial(trials: Sequence[Trial], offsets: Sequence[float], kind: StreamKind,
               column: str, scale: float) -> tuple[list[SeriesTable], list[Line]]:
    tables: list[SeriesTable] = []
    lines: list[Line] = []
    for i, (trial, off) in enumerate(zip(trials, offsets, strict=True)):
        s = _stream(trial, kind)
        if s is None or column not in s.data.columns or not s.data[column].notna().any():
            continue
        tables.append(make_table(s.data["t"].to_numpy(np.float64) - off,
                                 [s.data[column].to_numpy(np.float64) * scale], ["v"]))
        lines.append(Line(len(tables) - 1, "v", trial.meta.name,
                          TRIAL_COLOURS[i % len(TRIAL_COLOURS)]))
    return tables, lines


def _error(trial: Trial) -> tuple[FloatArray, FloatArray] | None:
    pos, ref = _stream(trial, StreamKind.POSITION), _stream(trial, StreamKind.REFERENCE)
    if pos is None or ref is None:
        return None
    t = pos.data["t"].to_numpy(np.float64)
    rt = ref.data["t"].to_numpy(np.float64)
    inside = (t >= rt[0]) & (t <= rt[-1])
    e = np.zeros(t.size)
    for c in ("x", "y"):
        r = ref.data[c].to_numpy(np.float64)
        ok = np.isfinite(r)
        if ok.sum() < 2:
            return None
        e = e + (pos.data[c].to_numpy(np.float64) - np.interp(t, rt[ok], r[ok])) ** 2
    return t[inside], np.sqrt(e[inside])


def overlay_panels(trials: Sequence[Trial], contacts: Sequence[Sequence[tuple[float, float]]],
                   alignments: Sequence[Alignment]) -> PanelSet:
    """The overlay panels of ``trials`` with their ``alignments`` (from :func:`align`)."""
    offsets = [a.offset_s for a in alignments]
    bands = tuple(Band(a - off, b - off, f"contact ({t.meta.name})",
                       TRIAL_COLOURS[i % len(TRIAL_COLOURS)], 0.12)
                  for i, (t, off, cs) in enumerate(zip(trials, offsets, contacts, strict=True))
                  for a, b in cs)
    event = alignments[0].event.value if alignments else "start"
    x_label = f"time from {event} (s)"
    panels: list[Panel] = []

    def add(panel: Panel) -> None:
        if panel.lines:
            panels.append(panel)

    tables: list[SeriesTable] = []
    lines: list[Line] = []
    for i, trial in enumerate(trials):
        s = _stream(trial, StreamKind.POSITION)
        if s is not None and s.data[["x", "y"]].notna().any().all():
            tables.append(make_xy_table(s.data["t"], s.data["x"], s.data["y"]))
            lines.append(Line(len(tables) - 1, "y", trial.meta.name,
                              TRIAL_COLOURS[i % len(TRIAL_COLOURS)]))
    add(Panel("cmp-path", "Paths, top view", "x-y of each trial's vehicle position (world "
              "frame; not shifted in time).", PanelKind.XY, "x (m)", "y (m)", tuple(tables),
              tuple(lines), height=360, group="Paths"))
    for axis in ("x", "y", "z"):
        tables, lines = _per_trial(trials, offsets, StreamKind.POSITION, axis, 1.0)
        add(Panel(f"cmp-pos-{axis}", f"Position {axis}", f"World {axis} of each trial's vehicle.",
                  PanelKind.TIME, x_label, f"{axis} (m)", tuple(tables), tuple(lines), bands,
                  group="On one clock"))
    tables, lines = _per_trial(trials, offsets, StreamKind.ATTITUDE, "pitch",
                               float(np.degrees(1.0)))
    add(Panel("cmp-pitch", "Pitch", "ZYX pitch of each trial's vehicle (+ = thrust forward).",
              PanelKind.TIME, x_label, "pitch (deg)", tuple(tables), tuple(lines), bands,
              group="On one clock"))
    tables, lines = [], []
    for i, (trial, off) in enumerate(zip(trials, offsets, strict=True)):
        err = _error(trial)
        if err is not None and err[0].size:
            tables.append(make_table(err[0] - off, [err[1] * 100], ["v"]))
            lines.append(Line(len(tables) - 1, "v", trial.meta.name,
                              TRIAL_COLOURS[i % len(TRIAL_COLOURS)]))
    add(Panel("cmp-error", "Horizontal tracking error", "|e_xy| of the position against the "
              "setpoint interpolated at its times.", PanelKind.TIME, x_label, "|e_xy| (cm)",
              tuple(tables), tuple(lines), bands, group="On one clock"))
    tables, lines = [], []
    for i, (trial, off) in enumerate(zip(trials, offsets, strict=True)):
        rpm = next((s for s in trial.find(StreamKind.RPM) if s.samples > 1), None)
        if rpm is None:
            continue
        duct = rpm.data[[c for c in ("rpm5", "rpm6") if c in rpm.data.columns]]
        vals = duct.to_numpy(np.float64)
        if not np.isfinite(vals).any():
            continue
        with np.errstate(all="ignore"):
            mean = np.nanmean(np.where(np.isfinite(vals), vals, np.nan), axis=1)
        tables.append(make_table(rpm.data["t"].to_numpy(np.float64) - off, [mean], ["v"]))
        lines.append(Line(len(tables) - 1, "v", trial.meta.name,
                          TRIAL_COLOURS[i % len(TRIAL_COLOURS)]))
    add(Panel("cmp-duct", "Duct speed", "Mean of rpm5 and rpm6 of each trial.", PanelKind.TIME,
              x_label, "duct speed (rpm)", tuple(tables), tuple(lines), bands,
              group="On one clock"))
    tables, lines = [], []
    for i, (trial, off) in enumerate(zip(trials, offsets, strict=True)):
        fs = next((s for s in trial.find(StreamKind.FORCE) if s.samples > 1), None)
        if fs is None:
            continue
        f = fs.data[[c for c in ("fx", "fy", "fz") if c in fs.data.columns]].to_numpy(np.float64)
        tables.append(make_table(fs.data["t"].to_numpy(np.float64) - off,
                                 [np.linalg.norm(f, axis=1)], ["v"]))
        lines.append(Line(len(tables) - 1, "v", trial.meta.name,
                          TRIAL_COLOURS[i % len(TRIAL_COLOURS)]))
    add(Panel("cmp-force", "Measured force", "|F| of each trial's first force stream.",
              PanelKind.TIME, x_label, "force (N)", tuple(tables), tuple(lines), bands,
              group="On one clock"))
    return PanelSet(tuple(panels))
