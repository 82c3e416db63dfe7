"""The paper's figures, drawn with matplotlib and returned as inline images.

Each builder takes a :class:`~ductam_logs.model.trial.Trial` (and contact intervals) and returns a
:class:`RenderedFigure` (SVG, base64 data URI ready) or ``None`` when the streams it needs are
absent; :func:`figures_for` picks the set for the trial's task:

* figure-8 (paper Fig. 4): x-y path over the reference with attitude snapshots, x/y/z tracking
  curves, position and attitude time series;
* force rig (Fig. 5): force against time in gram-force with the quad-mode equivalent pitch
  ``atan(F / (m g))`` beside the measured pitch;
* push-and-pull tasks (Fig. 6): position curves, pitch profile and ducted-fan RPM profile with the
  contact intervals shaded.

Units on the plots: m, s, deg, rpm, gram-force. Frames: world z up, Euler ZYX, + pitch = thrust
tilted forward. matplotlib is used through :class:`matplotlib.figure.Figure` (no pyplot, no
global state); every file string shown on a plot goes through :func:`~.escape.mpl_text`.
"""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Task, Trial
from ductam_logs.reports.decimate import decimate_frame
from ductam_logs.reports.escape import mpl_text

__all__ = [
    "Interval",
    "RenderedFigure",
    "equivalent_pitch_deg",
    "figures_for",
    "overlay_figures",
]

FloatArray = npt.NDArray[np.float64]

#: Paper-like colours: duct mode blue, quad mode red, reference black dashed.
MODE_COLOURS = {"duct": "#1f5fbf", "quad": "#c8321e", "mixed": "#6a3d9a", "unknown": "#333333"}
AXIS_COLOURS = ("#1f5fbf", "#2e9e44", "#c8321e")
CONTACT_SHADE = "#f2b134"
GRAMS_PER_NEWTON = 1000.0 / 9.80665
MAX_PLOT_POINTS = 1500

_STYLE: dict[str, Any] = {
    "font.size": 8.0,
    "font.family": "DejaVu Serif",
    "axes.linewidth": 0.6,
    "axes.grid": True,
    "grid.linewidth": 0.3,
    "grid.alpha": 0.6,
    "lines.linewidth": 1.0,
    "legend.fontsize": 7.0,
    "legend.frameon": False,
    "svg.fonttype": "path",
    "svg.hashsalt": "ductam",
}


@dataclass(frozen=True)
class Interval:
    """A time interval on the trial clock (s), e.g. one contact."""

    start_s: float
    end_s: float
    label: str = ""


@dataclass(frozen=True)
class RenderedFigure:
    """One figure: a short id (``fig4a``), title, caption and the encoded image."""

    key: str
    title: str
    caption: str
    mime: str
    data: bytes
    width_in: float = 5.2

    def data_uri(self) -> str:
        """``data:`` URI of the image (never a network address)."""
        return f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"


def equivalent_pitch_deg(force_n: npt.ArrayLike, mass_kg: float, gravity_m_s2: float) -> FloatArray:
    """Pitch a plain quadrotor needs for longitudinal force ``F`` while holding ``m g``: deg.

    ``theta = atan(F / (m g))`` (paper Sec. IV-C): + for pushing, - for pulling.
    """
    f = np.asarray(force_n, dtype=np.float64)
    return np.degrees(np.arctan2(f, mass_kg * gravity_m_s2))


# --------------------------------------------------------------------------- rendering helpers
def _new_figure(width_in: float, height_in: float, wspace: float = 0.2,
                hspace: float = 0.12) -> Any:
    """A figure with fixed subplot spacing; the margins are fitted when saved (tight bbox),
    which is about twice as fast as matplotlib's constrained layout."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=100)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.12, top=0.97, wspace=wspace,
                        hspace=hspace)
    return fig


def _render(fig: Any, key: str, title: str, caption: str) -> RenderedFigure:
    import matplotlib

    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "path", "svg.hashsalt": "ductam"}):
        fig.savefig(buf, format="svg", metadata={"Date": None}, bbox_inches="tight",
                    pad_inches=0.04)
    width = float(fig.get_size_inches()[0])
    return RenderedFigure(key, title, caption, "image/svg+xml", buf.getvalue(), width)


def _style() -> Any:
    import matplotlib

    settings: Any = _STYLE
    return matplotlib.rc_context(settings)


def _frame(trial: Trial, kind: StreamKind, cols: list[str]) -> pd.DataFrame | None:
    """The vehicle's ``kind`` stream decimated on ``cols``; None when absent or all-NaN."""
    frame = trial.frame(kind)
    if frame is None or frame.empty:
        return None
    present = [c for c in cols if c in frame.columns and frame[c].notna().any()]
    if not present:
        return None
    return decimate_frame(frame, present, MAX_PLOT_POINTS)


def _force_frame(trial: Trial) -> pd.DataFrame | None:
    """The rig's force stream (a source with role ``rig`` first), decimated on ``fx``."""
    streams = [x for x in trial.find(StreamKind.FORCE) if x.samples and x.data["fx"].notna().any()]
    if not streams:
        return None
    roles = {i.id: i.role for i in trial.sources}
    streams.sort(key=lambda x: roles.get(x.source) != "rig")
    return decimate_frame(streams[0].data, ["fx"], MAX_PLOT_POINTS)


def _shade(ax: Any, contacts: Sequence[Interval], label: bool = True) -> None:
    for i, c in enumerate(contacts):
        ax.axvspan(c.start_s, c.end_s, color=CONTACT_SHADE, alpha=0.3, lw=0,
                   label="contact" if (label and i == 0) else None)


def _legend_right(ax: Any) -> None:
    """The legend outside the axes, right of the data area (the tight bounding box keeps it)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def _legend_above(ax: Any) -> None:
    """The legend outside the axes, above the data area (for side-by-side panels)."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), borderaxespad=0.0, ncols=3,
              handlelength=1.2, columnspacing=0.8)


def _unwrap(angle_rad: FloatArray) -> FloatArray:
    """``np.unwrap`` over the finite samples; NaN gaps stay NaN."""
    out = np.array(angle_rad, dtype=np.float64)
    ok = np.isfinite(out)
    out[ok] = np.unwrap(out[ok])
    return out


def _mode_colour(trial: Trial) -> str:
    return MODE_COLOURS.get(trial.meta.mode.value, MODE_COLOURS["unknown"])


def _duct_rpm(trial: Trial) -> tuple[pd.DataFrame, list[str], str] | None:
    """Duct speed (rpm5, rpm6) or, failing that, the duct commands in percent."""
    rpm = _frame(trial, StreamKind.RPM, ["rpm5", "rpm6"])
    if rpm is not None:
        return rpm, [c for c in ("rpm5", "rpm6") if c in rpm.columns], "duct speed (rpm)"
    act = _frame(trial, StreamKind.ACTUATORS, ["u5", "u6"])
    if act is not None:
        cols = [c for c in ("u5", "u6") if c in act.columns]
        act = act.assign(**{c: act[c] * 100.0 for c in cols})
        return act, cols, "duct command (%) [no RPM logged]"
    return None


# --------------------------------------------------------------------------- Fig. 4
def _glyph(ax: Any, x: float, y: float, rot: FloatArray, size: tuple[float, float, float],
           colour: str, tilt_scale: float) -> None:
    """Top view of the vehicle box at (x, y): outline, heading tick, thrust-axis tilt arrow."""
    hx, hy = size[0] / 2, size[1] / 2
    corners = np.array([[hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0]])
    world = corners @ rot.T
    ax.plot(x + world[:, 0], y + world[:, 1], color=colour, lw=0.7)
    nose = rot @ np.array([hx * 1.4, 0.0, 0.0])
    ax.plot([x, x + nose[0]], [y, y + nose[1]], color=colour, lw=0.7)
    tilt = rot[:, 2][:2] * tilt_scale
    if np.hypot(*tilt) > 1e-3:
        ax.annotate("", xy=(x + tilt[0], y + tilt[1]), xytext=(x, y),
                    arrowprops={"arrowstyle": "->", "color": "#444444", "lw": 0.6})


def _fig8_path(trial: Trial, snapshots: int = 14) -> RenderedFigure | None:
    from ductam_logs.model.frames import matrix_from_quat

    pos = _frame(trial, StreamKind.POSITION, ["x", "y"])
    if pos is None:
        return None
    ref = _frame(trial, StreamKind.REFERENCE, ["x", "y"])
    att = trial.frame(StreamKind.ATTITUDE)
    colour = _mode_colour(trial)
    tilt_scale = 10.0
    with _style():
        fig = _new_figure(5.2, 3.4)
        ax = fig.add_subplot()
        if ref is not None:
            ax.plot(ref["x"], ref["y"], "k--", lw=0.8, label="reference")
        ax.plot(pos["x"], pos["y"], color=colour, label=f"flown ({trial.meta.mode.value})")
        extent = float(np.nanmax(np.ptp(pos[["x", "y"]].to_numpy(np.float64), axis=0)))
        size = max(trial.meta.vehicle.size_m)
        big_enough = 6 * size < extent < 60 * size     # glyphs visible, not a blot
        drawn = bool(att is not None and len(att) and att["qw"].notna().any() and big_enough)
        if drawn:
            assert att is not None
            full = trial.frame(StreamKind.POSITION)
            assert full is not None
            t_snap = np.linspace(full["t"].iloc[0], full["t"].iloc[-1], snapshots)
            ip = np.clip(np.searchsorted(full["t"].to_numpy(), t_snap), 0, len(full) - 1)
            ia = np.clip(np.searchsorted(att["t"].to_numpy(), t_snap), 0, len(att) - 1)
            q = att[["qw", "qx", "qy", "qz"]].to_numpy()[ia]
            ok = np.all(np.isfinite(q), axis=1)
            rots = matrix_from_quat(np.where(ok[:, None], q, [1.0, 0, 0, 0]))
            for k in np.flatnonzero(ok):
                px, py = float(full["x"].iloc[ip[k]]), float(full["y"].iloc[ip[k]])
                if math.isfinite(px) and math.isfinite(py):
                    _glyph(ax, px, py, rots[k], trial.meta.vehicle.size_m, colour, tilt_scale)
            ax.plot([], [], color="#444444", lw=0.6, label=f"thrust-axis tilt ×{tilt_scale:g}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        _legend_right(ax)
        what = "x-y path over the reference" if ref is not None else \
            "x-y path (no reference logged)"
        glyphs = ("; vehicle glyphs (230 x 220 mm, top view) at evenly spaced times with the "
                  "thrust-axis tilt magnified 10x") if drawn else ""
        return _render(fig, "fig4a", "Trajectory with attitude snapshots" if drawn
                       else "Trajectory", f"{what}{glyphs} (cf. Fig. 4a).")


def _fig8_tracking(trial: Trial) -> RenderedFigure | None:
    pos = _frame(trial, StreamKind.POSITION, ["x", "y", "z"])
    ref = _frame(trial, StreamKind.REFERENCE, ["x", "y", "z"])
    if pos is None or ref is None:
        return None
    colour = _mode_colour(trial)
    with _style():
        fig = _new_figure(5.2, 3.6)
        axes = fig.subplots(3, 1, sharex=True)
        for ax, axis in zip(axes, ("x", "y", "z"), strict=True):
            if axis in ref.columns:
                ax.plot(ref["t"], ref[axis], "k--", lw=0.8, label="reference")
            if axis in pos.columns:
                ax.plot(pos["t"], pos[axis], color=colour, label="measured")
            ax.set_ylabel(f"{axis} (m)")
        _legend_right(axes[0])
        axes[-1].set_xlabel("time (s)")
        return _render(fig, "fig4b", "Position tracking",
                       "Measured x, y, z against the reference (cf. Fig. 4b).")


def _position_attitude(trial: Trial, key: str = "fig4c") -> RenderedFigure | None:
    pos = _frame(trial, StreamKind.POSITION, ["x", "y", "z"])
    att = _frame(trial, StreamKind.ATTITUDE, ["roll", "pitch", "yaw"])
    if pos is None and att is None:
        return None
    with _style():
        fig = _new_figure(5.2, 3.2)
        axes = fig.subplots(2, 1, sharex=True)
        if pos is not None:
            for axis, c in zip(("x", "y", "z"), AXIS_COLOURS, strict=True):
                if axis in pos.columns:
                    axes[0].plot(pos["t"], pos[axis], color=c, label=axis)
            _legend_right(axes[0])
        else:
            axes[0].text(0.5, 0.5, "no position stream", ha="center", transform=axes[0].transAxes)
        axes[0].set_ylabel("position (m)")
        if att is not None:
            for name, c in zip(("roll", "pitch", "yaw"), AXIS_COLOURS, strict=True):
                if name in att.columns:
                    values = att[name].to_numpy(np.float64)
                    if name == "yaw":
                        values = _unwrap(values)          # no +-180 deg jumps
                    axes[1].plot(att["t"], np.degrees(values), color=c, label=name)
            _legend_right(axes[1])
        else:
            axes[1].text(0.5, 0.5, "no attitude stream", ha="center", transform=axes[1].transAxes)
        axes[1].set_ylabel("attitude (deg)")
        axes[1].set_xlabel("time (s)")
        return _render(fig, key, "Position and attitude",
                       "Time series of the vehicle's position and ZYX attitude (cf. Fig. 4c).")


# --------------------------------------------------------------------------- Fig. 5
def _rig_force(trial: Trial, contacts: Sequence[Interval]) -> RenderedFigure | None:
    force = _force_frame(trial)
    if force is None:
        return None
    veh = trial.meta.vehicle
    att = _frame(trial, StreamKind.ATTITUDE, ["pitch"])
    grams = force["fx"].to_numpy() * GRAMS_PER_NEWTON
    eq = equivalent_pitch_deg(force["fx"].to_numpy(), veh.mass_kg, veh.gravity_m_s2)
    with _style():
        fig = _new_figure(5.2, 3.6)
        axes = fig.subplots(2, 1, sharex=True)
        axes[0].plot(force["t"], grams, color=_mode_colour(trial), label="measured force")
        i_max, i_min = int(np.nanargmax(grams)), int(np.nanargmin(grams))
        t_arr = force["t"].to_numpy()
        if grams[i_max] > 0:
            axes[0].annotate(f"push max {grams[i_max]:.0f} g", (t_arr[i_max], grams[i_max]),
                             textcoords="offset points", xytext=(4, -10))
        if grams[i_min] < 0:
            axes[0].annotate(f"pull max {-grams[i_min]:.0f} g", (t_arr[i_min], grams[i_min]),
                             textcoords="offset points", xytext=(4, 4))
        _shade(axes[0], contacts)
        axes[0].axhline(0.0, color="k", lw=0.5)
        axes[0].set_ylabel("force (g-f)")
        _legend_right(axes[0])
        axes[1].plot(force["t"], eq, color=MODE_COLOURS["quad"], ls="--",
                     label="quad mode: pitch needed, atan(F / m g)")
        if att is not None:
            axes[1].plot(att["t"], np.degrees(att["pitch"]), color=_mode_colour(trial),
                         label=f"measured pitch ({trial.meta.mode.value})")
        for idx in (i_max, i_min):
            if abs(eq[idx]) > 0.5:
                axes[1].annotate(f"{eq[idx]:.1f}°", (t_arr[idx], eq[idx]),
                                 textcoords="offset points", xytext=(4, 2))
        axes[1].axhline(0.0, color="k", lw=0.5)
        axes[1].set_ylabel("pitch (deg)")
        axes[1].set_xlabel("time (s)")
        _legend_right(axes[1])
        return _render(fig, "fig5", "Longitudinal force and equivalent pitch",
                       "Rig reading in gram-force (+ = push) and the pitch a plain quadrotor of "
                       f"{veh.mass_kg * 1000:.0f} g would need for the same force while holding "
                       "its weight, against the measured pitch (cf. Fig. 5c-d).")


# --------------------------------------------------------------------------- Fig. 6
def _task_profiles(trial: Trial, contacts: Sequence[Interval]) -> RenderedFigure | None:
    """Position, pitch and duct speed side by side: only the panels that have data (no empty
    axes); the caption names what is drawn, what is missing and whether contacts are shaded."""
    pos = _frame(trial, StreamKind.POSITION, ["x", "y", "z"])
    att = _frame(trial, StreamKind.ATTITUDE, ["pitch"])
    ducts = _duct_rpm(trial)
    present = [name for name, item in (("position", pos), ("pitch", att), ("ducts", ducts))
               if item is not None]
    if not present:
        return None
    with _style():
        fig = _new_figure(2.6 * len(present), 2.4, wspace=0.45)
        axes = np.atleast_1d(fig.subplots(1, len(present)))
        slot = dict(zip(present, axes, strict=True))
        if pos is not None:
            for axis, c in zip(("x", "y", "z"), AXIS_COLOURS, strict=True):
                if axis in pos.columns:
                    slot["position"].plot(pos["t"], pos[axis], color=c, label=axis)
            slot["position"].set_ylabel("position (m)")
        if att is not None:
            slot["pitch"].plot(att["t"], np.degrees(att["pitch"]), color=_mode_colour(trial),
                               label="pitch")
            slot["pitch"].set_ylabel("pitch (deg)")
        if ducts is not None:
            frame, cols, label = ducts
            for col, c in zip(cols, ("#9467bd", "#8c564b"), strict=False):
                slot["ducts"].plot(frame["t"], frame[col], color=c, label=f"duct {col[-1]}")
            slot["ducts"].set_ylabel(label)
        for ax in axes:
            _shade(ax, contacts)
            ax.set_xlabel("time (s)")
            if ax.get_legend_handles_labels()[0]:
                _legend_above(ax)
        missing = [name for name in ("position", "pitch", "ducts") if name not in present]
        shaded = "; contact intervals shaded" if contacts else "; no contact detected"
        gone = f"; not logged: {', '.join(missing)}" if missing else ""
        return _render(fig, "fig6", "Position, pitch and ducted-fan profiles",
                       f"{', '.join(present).capitalize()} against time{shaded}{gone} "
                       "(cf. Fig. 6).")


def figures_for(trial: Trial, contacts: Sequence[Interval] = ()) -> list[RenderedFigure]:
    """The paper-style figures of ``trial`` for its task, skipping those whose data is absent."""
    task = trial.meta.task
    builders: list[RenderedFigure | None]
    if task is Task.FIGURE8:
        builders = [_fig8_path(trial), _fig8_tracking(trial), _position_attitude(trial)]
    elif task is Task.FORCE_RIG:
        builders = [_rig_force(trial, contacts), _task_profiles(trial, contacts)]
    elif task is Task.UNKNOWN:
        builders = []       # no paper figure applies: the analysis panels show the streams
    else:
        builders = [_task_profiles(trial, contacts)]
    return [f for f in builders if f is not None]


# --------------------------------------------------------------------------- comparisons
def overlay_figures(
    trials: Sequence[Trial], contacts: Sequence[Sequence[Interval]]
) -> list[RenderedFigure]:
    """Overlays of several trials (duct against quad on one task): path, pitch, ducts, force."""
    out: list[RenderedFigure] = []
    labels = [mpl_text(f"{t.meta.name} ({t.meta.mode.value})") for t in trials]
    palette = ["#1f5fbf", "#c8321e", "#2e9e44", "#6a3d9a", "#e08a1e", "#555555"]

    def colour(i: int, trial: Trial) -> str:
        modes = [t.meta.mode.value for t in trials]
        if len(set(modes)) == len(modes) and trial.meta.mode.value in MODE_COLOURS:
            return MODE_COLOURS[trial.meta.mode.value]
        return palette[i % len(palette)]

    with _style():
        paths = [(_frame(t, StreamKind.POSITION, ["x", "y"]), _frame(t, StreamKind.REFERENCE,
                                                                      ["x", "y"])) for t in trials]
        if any(p is not None for p, _ in paths):
            fig = _new_figure(5.2, 3.4)
            ax = fig.add_subplot()
            ref_drawn = False
            for i, (trial, (pos, ref)) in enumerate(zip(trials, paths, strict=True)):
                if ref is not None and not ref_drawn:
                    ax.plot(ref["x"], ref["y"], "k--", lw=0.8, label="reference")
                    ref_drawn = True
                if pos is not None:
                    ax.plot(pos["x"], pos["y"], color=colour(i, trial), label=labels[i])
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            _legend_right(ax)
            out.append(_render(fig, "cmp-path", "Paths overlaid", "x-y paths of every trial."))
        atts = [_frame(t, StreamKind.ATTITUDE, ["pitch"]) for t in trials]
        ducts = [_duct_rpm(t) for t in trials]
        forces = [_force_frame(t) for t in trials]
        panels: list[tuple[str, list[Any]]] = [
            ("pitch (deg)", atts), ("duct speed (rpm)", ducts), ("force (g-f)", forces)]
        panels = [p for p in panels if any(x is not None for x in p[1])]
        if panels:
            fig = _new_figure(5.2, 1.6 * len(panels) + 0.4)
            axes = np.atleast_1d(fig.subplots(len(panels), 1, sharex=True))
            for ax, (ylabel, series) in zip(axes, panels, strict=True):
                for i, (trial, item) in enumerate(zip(trials, series, strict=True)):
                    if item is None:
                        continue
                    c = colour(i, trial)
                    if isinstance(item, tuple):
                        frame, cols, _ = item
                        ax.plot(frame["t"], frame[cols[0]], color=c, label=labels[i])
                    elif "pitch" in item.columns:
                        ax.plot(item["t"], np.degrees(item["pitch"]), color=c, label=labels[i])
                    else:
                        ax.plot(item["t"], item["fx"] * GRAMS_PER_NEWTON, color=c,
                                label=labels[i])
                    _shade(ax, contacts[i] if i < len(contacts) else (), label=False)
                ax.set_ylabel(ylabel)
            _legend_right(axes[0])
            axes[-1].set_xlabel("time (s)")
            out.append(_render(fig, "cmp-profiles", "Profiles overlaid",
                               "Pitch, first duct's speed and rig force of every trial on its own "
                               "clock; contact intervals shaded."))
    return out
