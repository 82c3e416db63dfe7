"""Overlays of a campaign's repeated trials, the paper's Fig. 4-6 style, as PDF and SVG.

From the trials' traces (:mod:`.campaign_traces`), per task flown in both modes one figure
``figures/overlay-<task>-duct-vs-quad.pdf`` / ``.svg`` with the two groups side by side (duct
left, quad right, the same axis ranges per row; as the paper's Fig. 4 A and B), every trial of
each group as one line per panel. That figure shows each of its groups whole, so a group gets a
figure of its own, ``figures/overlay-<task>-<mode>``, only when its task was not flown in both
modes (or its mode is neither duct nor quad). Panels by task:

* figure-8 (Fig. 4): x-y path over the reference (m), x over time against the reference (m),
  horizontal tracking error over time (cm); t = 0 where the reference starts to move;
* force rig (Fig. 5): rig force (gram-force, + = push) and pitch (deg) over time from the first
  sample;
* push-and-pull tasks (Fig. 6): pitch (deg), contact force (gram-force), the tracked object's
  horizontal displacement (m) and the first duct's speed (rpm) over time from the first
  contact; only the panels some trial of the figure has.

A trial without its task's event keeps t = 0 at its first sample (the caption counts them).
Each panel's trials are one line collection (SVG: one ``<path>`` per trial inside
``<g id="trials-<mode>-<channel>">``), the reference one dashed line; duct blue, quad red.
Drawn in :func:`~.campaign_figures.publication_style` (embedded TrueType fonts); each row's
ticks are fixed once the data are in (:func:`~.campaign_figures.fixed_ticks`, what matplotlib's
default locator would choose with 4 bins), so drawing the PDF and the SVG runs no locator.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ductam_logs.reports.campaign_figures import FigureJob, content_digest, fixed_ticks, render
from ductam_logs.reports.campaign_traces import Channel, TrialTrace, alignment_event
from ductam_logs.reports.escape import mpl_text

__all__ = ["OverlayFigure", "Panel", "panels_for", "plan_overlays", "write_overlays"]

MODE_COLOURS = {"duct": "#1f5fbf", "quad": "#c8321e"}
OTHER_COLOUR = "#555555"
_EVENT_TEXT = {"lap-start": "the reference starts to move", "first-contact": "first contact",
               "start": "first sample"}


@dataclass(frozen=True)
class Panel:
    """One row of an overlay: ``x`` against time (``y`` None) or ``y`` against ``x`` (a path);
    ``reference``: the channel(s) drawn dashed under the trials."""

    x: Channel
    label: str
    y: Channel | None = None
    reference: tuple[Channel, ...] = ()
    name: str = ""

    @property
    def title(self) -> str:
        """What the panel shows, for captions."""
        return self.name or self.label

    @property
    def channels(self) -> tuple[Channel, ...]:
        return (self.x,) if self.y is None else (self.x, self.y)


_FIG8 = (Panel(Channel.X, "y (m)", Channel.Y, (Channel.REF_X, Channel.REF_Y), "x-y path (m)"),
         Panel(Channel.X, "x (m)", reference=(Channel.REF_X,)),
         Panel(Channel.XY_ERROR, "xy error (cm)"))
_RIG = (Panel(Channel.FORCE, "force (g-f)"), Panel(Channel.PITCH, "pitch (deg)"))
_TASK = (Panel(Channel.PITCH, "pitch (deg)"), Panel(Channel.FORCE, "contact force (g-f)"),
         Panel(Channel.OBJECT, "object moved (m)"), Panel(Channel.DUCT, "duct 5 (rpm)"))


@dataclass(frozen=True, eq=False)
class OverlayFigure:
    """One overlay: title, caption and the job that writes it (stem and files in ``job``)."""

    title: str
    caption: str
    job: FigureJob

    @property
    def stem(self) -> str:
        return self.job.stem

    @property
    def files(self) -> tuple[Path, ...]:
        return self.job.files


def panels_for(task: str, traces: Sequence[TrialTrace]) -> tuple[Panel, ...]:
    """The panels of ``task`` that some of ``traces`` has data for."""
    spec = _FIG8 if task == "figure8" else _RIG if task == "force-rig" else _TASK
    return tuple(p for p in spec
                 if any(all(t.get(c) is not None for c in p.channels) for t in traces))


def _polylines(traces: Sequence[TrialTrace], panel: Panel) -> list[np.ndarray]:
    out = []
    for tr in traces:
        a = tr.get(panel.x)
        if a is None:
            continue
        if panel.y is None:
            out.append(np.column_stack([a.t_s, a.values]))
            continue
        b = tr.get(panel.y)
        if b is not None and b.values.size == a.values.size:
            out.append(np.column_stack([a.values, b.values]))
    return out


def _reference(traces: Sequence[TrialTrace], panel: Panel) -> np.ndarray | None:
    """The first trace's reference for the panel (the repeated trials share one)."""
    for tr in traces:
        got = [tr.get(c) for c in panel.reference]
        if not got or any(s is None for s in got):
            continue
        if panel.y is None:
            s = got[0]
            assert s is not None
            return np.column_stack([s.t_s, s.values])
        sx, sy = got
        assert sx is not None and sy is not None
        if sx.values.size == sy.values.size:
            return np.column_stack([sx.values, sy.values])
    return None


def _time_label(traces: Sequence[TrialTrace]) -> str:
    events = {t.aligned_at for t in traces}
    if len(events) == 1:
        return f"time from {_EVENT_TEXT.get(events.pop(), 'first sample')} (s)"
    return "time (s), each trial from its own event"


def _draw(task: str, columns: Sequence[tuple[str, Sequence[TrialTrace]]]) -> Any:
    """The figure: one column per (mode, traces), one row per panel; rows share the y range,
    time panels the time range."""
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    every = [t for _, trs in columns for t in trs]
    panels = panels_for(task, every)
    heights = [2.0 if p.y is not None else 1.15 for p in panels]
    width = 3.3 * len(columns) + 0.2
    height = sum(heights) + 0.55 + 0.3 * (len(panels) - 1)
    fig = Figure(figsize=(width, height), dpi=100)
    grid = fig.add_gridspec(len(panels), len(columns), height_ratios=heights,
                            left=0.55 / width + 0.06 / len(columns), right=0.98,
                            bottom=0.42 / height, top=1 - 0.3 / height, hspace=0.42,
                            wspace=0.28)
    first_time: Any = None
    first_column: list[Any] = []
    for col, (mode, traces) in enumerate(columns):
        colour = MODE_COLOURS.get(mode, OTHER_COLOUR)
        for row, panel in enumerate(panels):
            share_y = first_column[row] if col else None
            share_x = share_y if panel.y is not None else first_time
            ax = fig.add_subplot(grid[row, col], sharex=share_x, sharey=share_y)
            if not col:
                first_column.append(ax)
            if panel.y is None and first_time is None:
                first_time = ax
            ref = _reference(traces, panel)
            if ref is not None:
                ax.plot(ref[:, 0], ref[:, 1], color="black", ls="--", lw=0.7,
                        label="reference", gid=f"reference-{mode}-{panel.x.value}")
            lines = _polylines(traces, panel)
            if lines:
                ax.add_collection(LineCollection(
                    lines, colors=colour, linewidths=0.8, alpha=0.7,
                    label=f"{len(lines)} trial{'s' if len(lines) != 1 else ''}",
                    gid=f"trials-{mode}-{panel.x.value}" + (f"-{panel.y.value}"
                                                            if panel.y else "")))
                ax.autoscale_view()
            else:
                ax.text(0.5, 0.5, "not logged", ha="center", va="center",
                        transform=ax.transAxes, color="#777777")
            if panel.y is not None:
                ax.set_aspect("equal", adjustable="box")
                ax.set_xlabel("x (m)")
            else:
                ax.axvline(0.0, color="#999999", lw=0.5, ls=":")
                if row == len(panels) - 1:
                    ax.set_xlabel(_time_label(traces))
                else:     # the time axis is shared: its numbers under the bottom row only
                    ax.tick_params(labelbottom=False)
            if col == 0:
                ax.set_ylabel(panel.label)
            else:         # the row's y range is shared: its numbers on the left column only
                ax.tick_params(labelleft=False)
            if row == 0:
                ax.set_title(mpl_text(f"{task} / {mode} (n = {len(traces)})"), fontsize=8,
                             y=1.0)   # where matplotlib puts it (no top ticks): no search
    for ax in first_column:       # the shared axes' ticks, fixed: no locator at each draw
        fixed_ticks(ax.yaxis, ax.get_ylim())
        if ax is not first_time:
            fixed_ticks(ax.xaxis, ax.get_xlim())
    if first_time is not None:
        fixed_ticks(first_time.xaxis, first_time.get_xlim())
    return fig


def _caption(task: str, columns: Sequence[tuple[str, Sequence[TrialTrace]]]) -> str:
    panels = panels_for(task, [t for _, trs in columns for t in trs])
    names = ", ".join(p.title for p in panels)
    parts = []
    for mode, traces in columns:
        off = [t for t in traces if t.aligned_at == "start" and alignment_event(task) != "start"]
        event = _EVENT_TEXT[alignment_event(task)]
        extra = f"; {len(off)} without {event}, from their first sample" if off else ""
        parts.append(f"{mode}: {len(traces)} trial{'s' if len(traces) != 1 else ''}{extra}")
    dashed = "; dashed: the reference" if any(p.reference for p in panels) else ""
    return f"Every trial as one line; panels {names}{dashed}; {'; '.join(parts)}."


def _job(task: str, columns: Sequence[tuple[str, Sequence[TrialTrace]]], folder: Path,
         stem: str) -> FigureJob:
    parts: list[object] = [task]
    for mode, traces in columns:
        parts.append(mode)
        for t in traces:
            parts += [t.key, t.aligned_at, t.duct_unit]
            for s in t.series:
                parts += [s.channel.value, s.t_s, s.values]
    return FigureJob(functools.partial(_draw, task, columns), folder, stem,
                     content_digest(*parts))


def plan_overlays(out_dir: Path, traces: Sequence[TrialTrace]) -> tuple[OverlayFigure, ...]:
    """The overlays of the module docstring for ``traces`` (into ``out_dir/figures``), not
    yet drawn (:func:`~.campaign_figures.render` their jobs)."""
    groups: dict[tuple[str, str], list[TrialTrace]] = {}
    for t in sorted(traces, key=lambda t: t.key):
        groups.setdefault((t.task, t.mode), []).append(t)
    folder = out_dir / "figures"
    out: list[OverlayFigure] = []
    paired: set[str] = set()
    for task in sorted({task for task, _ in groups}):
        duct, quad = groups.get((task, "duct")), groups.get((task, "quad"))
        if not duct or not quad or not panels_for(task, duct + quad):
            continue
        paired.add(task)
        cols = [("duct", duct), ("quad", quad)]
        out.append(OverlayFigure(f"{task}: duct vs quad", _caption(task, cols),
                                 _job(task, cols, folder, f"overlay-{task}-duct-vs-quad")))
    for (task, mode), members in sorted(groups.items()):
        if (task in paired and mode in ("duct", "quad")) or not panels_for(task, members):
            continue      # shown whole in the task's duct-vs-quad figure
        cols = [(mode, members)]
        out.append(OverlayFigure(f"{task} / {mode}", _caption(task, cols),
                                 _job(task, cols, folder, f"overlay-{task}-{mode}")))
    return tuple(sorted(out, key=lambda o: o.stem))


def write_overlays(out_dir: Path, traces: Sequence[TrialTrace],
                   workers: int = 1) -> tuple[OverlayFigure, ...]:
    """Plan and draw the overlays (``workers`` processes, :func:`~.campaign_figures.render`)."""
    planned = plan_overlays(out_dir, traces)
    render([o.job for o in planned], workers)
    return planned
