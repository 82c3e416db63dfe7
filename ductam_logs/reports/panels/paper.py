"""The paper's Fig. 4-6 as interactive panels, made from the analysis panels (no plot twice).

:func:`trial_panels` is what a trial page and its ``.rrd`` show: :func:`~.build.build_panels`
rearranged by :func:`paper_figures` so that each figure of the paper is a group at the top and a
plot the analysis set already has is reused, retitled, not drawn a second time:

* figure-8 (Fig. 4, "trajectory snapshot overlay, position tracking curves, time series of
  position and attitude"): (a) the x-y path of every position source over the setpoint, the
  path coloured by tracking error, and the vehicle outline (230 x 220 mm top view, or the
  manifest's size) with its thrust-axis tilt magnified 10x at evenly spaced times; (b) x, y, z
  against the setpoint (the analysis set's position panels); (c) roll, pitch, yaw against the
  attitude setpoint (its attitude panels; the position half of (c) is (b));
* force rig (Fig. 5): (a)(b) the rig reading in gram-force (+ = push) against time with the
  largest push and pull marked; the measured pitch beside the pitch a plain quadrotor of the
  vehicle's mass would need for the same force, ``atan(F / (m g))``; (c)(d) that required pitch
  against the force, with the largest push and pull marked (the paper's 54.3 and -24.0 deg) and
  the pitch measured at each reading. The maxima are those of the raw ``fx`` samples of each
  force stream (the metrics table's max push / pull are taken inside the metrics window);
* push-and-pull tasks (Fig. 6, "estimated position curves, pitch-angle profile, ducted-fan RPM
  profile"): x, y, z (position panels), pitch (attitude panel), and the speed panel with the
  ducts 5 and 6 shown and the rotors 1-4 hidden (a click on their legend entries shows them).

On every trial the plain x-y path and the path coloured by error are one panel. Units: m, deg,
rpm, gram-force (1 g-f = 9.80665e-3 N). Frames: world z up, ZYX Euler, + pitch = thrust forward.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Task, Trial
from ductam_logs.reports.panels.build import build_panels
from ductam_logs.reports.panels.clocks import OwnClock, note_own_clocks
from ductam_logs.reports.panels.ductam import INTERACTION_TASKS
from ductam_logs.reports.panels.model import Line, Omitted, Panel, PanelKind, PanelSet, SeriesTable
from ductam_logs.reports.panels.series import make_table

__all__ = ["GRAM_FORCE_N", "GROUPS", "SNAPSHOTS", "TILT_SCALE", "paper_figures", "trial_panels"]

FloatArray = npt.NDArray[np.float64]

#: One gram-force in newtons (a scale's reading in grams).
GRAM_FORCE_N = 9.80665e-3
SNAPSHOTS = 14
TILT_SCALE = 10.0
GROUPS = {Task.FIGURE8: "Paper Fig. 4: figure-8 tracking",
          Task.FORCE_RIG: "Paper Fig. 5: longitudinal force measurement",
          **{t: "Paper Fig. 6: push-and-pull task" for t in INTERACTION_TASKS}}
MODE_COLOURS = {"duct": "#1f5fbf", "quad": "#c8321e"}
_RIG_COLOURS = ("#1f5fbf", "#2ca02c", "#9467bd")


def trial_panels(trial: Trial, contacts: Sequence[tuple[float, float]] = (),
                 clocks: Sequence[OwnClock] = ()) -> PanelSet:
    """Every panel of a trial page (and its ``.rrd``): the analysis set with the paper's
    figures for the trial's task first; a panel drawing a source of ``clocks`` (left on its own
    clock by the alignment) says so in its caption."""
    return note_own_clocks(paper_figures(trial, build_panels(trial, contacts)), clocks)


def _retitle(panel: Panel, title: str, group: str, note: str) -> Panel:
    return dataclasses.replace(panel, title=title, group=group,
                               caption=f"{panel.caption} {note}".strip())


def _merge_paths(trial: Trial, by_key: dict[str, Panel]) -> Panel | None:
    """The x-y path and the path coloured by tracking error as one panel (the plain first
    source hidden when the coloured one is there, the second setpoint dropped)."""
    path, coloured = by_key.get("path"), by_key.get("ductam-path-error")
    if path is None or coloured is None:
        return path or coloured
    tables = list(path.tables)
    lines = [dataclasses.replace(ln, hidden=True) if i == 0 else ln
             for i, ln in enumerate(path.lines)]
    for ln in coloured.lines:
        if ln.label == "setpoint" and any("setpoint" in p.label for p in path.lines):
            continue
        tables.append(coloured.tables[ln.table])
        lines.append(dataclasses.replace(ln, table=len(tables) - 1))
    return dataclasses.replace(
        path, tables=tuple(tables), lines=tuple(lines),
        caption=f"{path.caption} The first source is drawn coloured by the horizontal tracking "
                "error |e_xy| (classes at its 50th, 75th and 90th percentiles); its plain line "
                "is hidden (click its legend entry).")


def _snapshots(trial: Trial, path: Panel) -> tuple[Panel, str]:
    """``path`` with the vehicle's outline and thrust-axis tilt at :data:`SNAPSHOTS` times."""
    from ductam_logs.model.frames import matrix_from_quat

    pos = next((s for s in trial.find(StreamKind.POSITION, trial.meta.vehicle_body)
                if s.samples > 1), None)
    att = next((s for s in trial.find(StreamKind.ATTITUDE, trial.meta.vehicle_body)
                if s.samples > 1 and "qw" in s.data.columns), None)
    if pos is None or att is None:
        return path, "no attitude stream: no vehicle snapshots"
    xy = pos.data[["x", "y"]].to_numpy(np.float64)
    extent = float(np.nanmax(np.ptp(xy, axis=0))) if np.isfinite(xy).any() else 0.0
    size = trial.meta.vehicle.size_m
    if not 6 * max(size) < extent:
        return path, (f"the path spans {extent:.2f} m, too small for vehicle outlines of "
                      f"{max(size) * 1000:.0f} mm")
    t = pos.data["t"].to_numpy(np.float64)
    ta = att.data["t"].to_numpy(np.float64)
    t_snap = np.linspace(t[0], t[-1], SNAPSHOTS)
    ip = np.clip(np.searchsorted(t, t_snap), 0, t.size - 1)
    ia = np.clip(np.searchsorted(ta, t_snap), 0, ta.size - 1)
    q = att.data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)[ia]
    ok = np.isfinite(q).all(axis=1) & np.isfinite(xy[ip]).all(axis=1)
    if not ok.any():
        return path, "no finite attitude at the snapshot times"
    rots = matrix_from_quat(q[ok])
    centres = xy[ip][ok]
    hx, hy = size[0] / 2, size[1] / 2
    corners = np.array([[hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0],
                        [hx * 1.4, 0, 0], [0, 0, 0]])          # outline, then the nose tick
    box_x: list[float] = []
    box_y: list[float] = []
    tilt_x: list[float] = []
    tilt_y: list[float] = []
    for c, rot in zip(centres, rots, strict=True):
        world = corners @ rot.T
        box_x += [*(c[0] + world[:5, 0]), np.nan, c[0] + world[5, 0], c[0], np.nan]
        box_y += [*(c[1] + world[:5, 1]), np.nan, c[1] + world[5, 1], c[1], np.nan]
        tilt = rot[:2, 2] * TILT_SCALE
        tilt_x += [c[0], c[0] + tilt[0], np.nan]
        tilt_y += [c[1], c[1] + tilt[1], np.nan]
    colour = MODE_COLOURS.get(trial.meta.mode.value, "#333333")
    tables = [*path.tables, SeriesTable(np.asarray(box_x), np.asarray(box_y)[:, None], ("y",)),
              SeriesTable(np.asarray(tilt_x), np.asarray(tilt_y)[:, None], ("y",))]
    n = len(path.tables)
    lines = (*path.lines,
             Line(n, "y", f"vehicle outline ({trial.meta.mode.value} mode)", colour, width=1.0),
             Line(n + 1, "y", f"thrust-axis tilt x{TILT_SCALE:g}", "#444444", width=1.0))
    note = (f"Vehicle outline ({size[0] * 1000:.0f} x {size[1] * 1000:.0f} mm, top view, nose "
            f"tick forward) at {int(ok.sum())} evenly spaced times from {att.topic or att.source}"
            f", with the thrust axis's horizontal part magnified {TILT_SCALE:g}x.")
    return dataclasses.replace(path, tables=tuple(tables), lines=lines,
                               caption=f"{path.caption} {note}"), ""


def _rig_streams(trial: Trial) -> list[Stream]:
    streams = [s for s in trial.find(StreamKind.FORCE)
               if s.samples > 1 and "fx" in s.data.columns and s.data["fx"].notna().any()]
    roles = {i.id: i.role for i in trial.sources}
    return sorted(streams, key=lambda s: roles.get(s.source) != "rig")


def _fig5(trial: Trial, by_key: dict[str, Panel], group: str,
          omitted: list[Omitted]) -> list[Panel]:
    rigs = _rig_streams(trial)
    if not rigs:
        omitted.append(Omitted("Fig. 5 longitudinal force", "no force stream with fx", group))
        return []
    veh = trial.meta.vehicle
    weight_g = veh.mass_kg * 1000.0      # m g in gram-force (as the force-rig metrics take it)
    bands = next((p.bands for p in by_key.values() if p.kind is PanelKind.TIME), ())
    f_tables: list[SeriesTable] = []
    f_lines: list[Line] = []
    need_tables: list[SeriesTable] = []
    need_lines: list[Line] = []
    c_tables: list[SeriesTable] = []
    c_lines: list[Line] = []
    extremes: list[tuple[float, float]] = []
    att = next((s for s in trial.find(StreamKind.ATTITUDE, trial.meta.vehicle_body)
                if s.samples > 1 and "pitch" in s.data.columns), None)
    for i, s in enumerate(rigs):
        name = s.topic or s.source
        colour = _RIG_COLOURS[i % len(_RIG_COLOURS)]
        t = s.data["t"].to_numpy(np.float64)
        grams = s.data["fx"].to_numpy(np.float64) / GRAM_FORCE_N
        ok = np.isfinite(grams)
        f_tables.append(make_table(t, [grams], ["g"]))
        f_lines.append(Line(len(f_tables) - 1, "g", f"fx {name}", colour, width=1.6))
        k_push, k_pull = int(np.argmax(np.where(ok, grams, -np.inf))), \
            int(np.argmin(np.where(ok, grams, np.inf)))
        for k, what in ((k_push, "push"), (k_pull, "pull")):
            value = float(grams[k])
            if (what == "push") != (value > 0):
                continue
            pitch = float(np.degrees(np.arctan2(value, weight_g)))
            extremes.append((value, pitch))
            label = f"max {what} {abs(value):.0f} g ({name})"
            f_tables.append(SeriesTable(t[k:k + 1], np.array([[value]]), ("g",)))
            f_lines.append(Line(len(f_tables) - 1, "g", label, "#d62728" if what == "push"
                                else "#ff7f0e", "dots"))
            c_tables.append(SeriesTable(np.array([value]), np.array([[pitch]]), ("deg",)))
            c_lines.append(Line(len(c_tables) - 1, "deg", f"max {what} {abs(value):.0f} g: "
                                f"{pitch:.1f} deg", "#d62728" if what == "push" else "#ff7f0e",
                                "dots"))
        need = np.degrees(np.arctan2(grams, weight_g))
        need_tables.append(make_table(t, [need], ["deg"]))
        need_lines.append(Line(len(need_tables) - 1, "deg", f"quad needs, atan(F/mg) ({name})"
                               if len(rigs) > 1 else "quad mode needs, atan(F / m g)",
                               MODE_COLOURS["quad"], "dashed"))
        if att is not None and i == 0:
            ta = att.data["t"].to_numpy(np.float64)
            p = np.degrees(att.data["pitch"].to_numpy(np.float64))
            good = np.isfinite(p)
            inside = ok & (t >= ta[0]) & (t <= ta[-1])
            if good.sum() >= 2 and inside.sum() >= 2:
                c_tables.append(make_table(grams[inside],
                                           [np.interp(t[inside], ta[good], p[good])], ["deg"]))
                c_lines.append(Line(len(c_tables) - 1, "deg",
                                    f"measured pitch ({trial.meta.mode.value} mode)",
                                    MODE_COLOURS.get(trial.meta.mode.value, "#333333"), "dots"))
    out = [Panel("fig5-force", "Fig. 5a-b: rig reading (gram-force, + = push)",
                 "Longitudinal force of each force stream in gram-force (1 g-f = 9.80665 mN); "
                 "the largest push and pull of the raw fx samples marked.", PanelKind.TIME,
                 "time (s)", "force (g-f)", tuple(f_tables), tuple(f_lines), bands,
                 height=260, group=group, sources=tuple(s.source for s in rigs))]
    pitch_panel = by_key.get("att-pitch")
    mass = f"{veh.mass_kg * 1000:.0f} g"
    if pitch_panel is not None:
        tables = (*pitch_panel.tables, *need_tables)
        n = len(pitch_panel.tables)
        lines = (*pitch_panel.lines,
                 *(dataclasses.replace(ln, table=ln.table + n) for ln in need_lines))
        out.append(dataclasses.replace(
            pitch_panel, title="Fig. 5: measured pitch and the pitch a quadrotor would need",
            caption=f"{pitch_panel.caption} Dashed red: the pitch a plain quadrotor of {mass} "
                    "needs to make the rig's force while holding its weight, atan(F / m g).",
            tables=tables, lines=lines, group=group,
            sources=(*pitch_panel.sources, *(s.source for s in rigs))))
    else:
        out.append(Panel("fig5-pitch", "Fig. 5: the pitch a quadrotor would need",
                         f"The pitch a plain quadrotor of {mass} needs to make the rig's force "
                         "while holding its weight, atan(F / m g); no attitude stream logged.",
                         PanelKind.TIME, "time (s)", "pitch (deg)", tuple(need_tables),
                         tuple(need_lines), bands, group=group,
                         sources=tuple(s.source for s in rigs)))
    lo = min([v for v, _ in extremes] + [0.0]) * 1.15 - 1.0
    hi = max([v for v, _ in extremes] + [0.0]) * 1.15 + 1.0
    f = np.linspace(lo, hi, 200)
    c_tables.insert(0, SeriesTable(f, np.degrees(np.arctan2(f, weight_g))[:, None], ("deg",)))
    c_lines = [Line(0, "deg", "quad mode needs, atan(F / m g)", MODE_COLOURS["quad"]),
               *(dataclasses.replace(ln, table=ln.table + 1) for ln in c_lines)]
    out.append(Panel("fig5-required-pitch", "Fig. 5c-d: pitch a quadrotor needs for the force",
                     f"Pitch a plain quadrotor of {mass} (the vehicle's mass) needs to produce a "
                     "longitudinal force while holding its weight, theta = atan(F / m g), with "
                     "the largest push and pull of the rig marked (the paper's Fig. 5c-d) and, "
                     "where the attitude is logged, the pitch measured at each reading.",
                     PanelKind.SCATTER, "longitudinal force (g-f, + = push)", "pitch (deg)",
                     tuple(c_tables), tuple(c_lines), height=300, group=group,
                     sources=(rigs[0].source, att.source) if att is not None else ()))
    return out


def paper_figures(trial: Trial, panels: PanelSet) -> PanelSet:
    """``panels`` with the paper's figures for the trial's task first (module docstring)."""
    by_key = {p.key: p for p in panels.panels}
    merged = _merge_paths(trial, by_key)
    used: set[str] = {"path", "ductam-path-error"} if merged is not None else set()
    task = trial.meta.task
    group = GROUPS.get(task)
    omitted = list(panels.omitted)
    head: list[Panel] = []
    if group is not None and task is Task.FIGURE8:
        if merged is not None:
            fig4a, why = _snapshots(trial, merged)
            if why:
                omitted.append(Omitted("Fig. 4a vehicle snapshots", why, group))
            head.append(_retitle(fig4a, "Fig. 4a: trajectory with attitude snapshots", group,
                                 "(cf. the paper's Fig. 4a.)"))
            merged = None
        else:
            omitted.append(Omitted("Fig. 4a trajectory", "no position stream", group))
        for axis in "xyz":
            if (p := by_key.get(f"pos-{axis}")) is not None:
                head.append(_retitle(p, f"Fig. 4b: position tracking, {axis}", group,
                                     "(cf. Fig. 4b.)"))
                used.add(p.key)
        for axis in ("roll", "pitch", "yaw"):
            if (p := by_key.get(f"att-{axis}")) is not None:
                head.append(_retitle(p, f"Fig. 4c: attitude, {axis}", group,
                                     "(cf. Fig. 4c, whose position half is Fig. 4b above.)"))
                used.add(p.key)
    elif group is not None and task is Task.FORCE_RIG:
        head = _fig5(trial, by_key, group, omitted)
        used |= {"att-pitch"} | {k for k in by_key if k.startswith("force-")}
    elif group is not None:
        for axis in "xyz":
            if (p := by_key.get(f"pos-{axis}")) is not None:
                head.append(_retitle(p, f"Fig. 6: position, {axis}", group, "(cf. Fig. 6.)"))
                used.add(p.key)
        if (p := by_key.get("att-pitch")) is not None:
            head.append(_retitle(p, "Fig. 6: pitch-angle profile", group, "(cf. Fig. 6.)"))
            used.add(p.key)
        rpm = next((p for k, p in by_key.items() if k.startswith("rpm-")), None)
        if rpm is not None:
            lines = tuple(dataclasses.replace(ln, hidden=not ln.label.startswith("duct"))
                          for ln in rpm.lines)
            head.append(_retitle(dataclasses.replace(rpm, lines=lines),
                                 "Fig. 6: ducted-fan RPM profile", group,
                                 "Rotors 1-4 hidden (click their legend entries); cf. Fig. 6."))
            used.add(rpm.key)
        else:
            omitted.append(Omitted("Fig. 6 ducted-fan RPM profile", "no RPM stream in the log "
                                   "(the duct commands are in the actuator-output panels)",
                                   group))
    rest: list[Panel] = []
    for p in panels.panels:
        if p.key in used:
            if merged is not None and p.key in ("path", "ductam-path-error"):
                rest.append(merged)                     # the merged path where the first was
                merged = None
            continue
        rest.append(p)
    return PanelSet((*head, *rest), tuple(omitted))
