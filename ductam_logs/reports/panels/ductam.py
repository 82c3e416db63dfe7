"""DuctAM panels: tracking error, the path coloured by error, object motion, contact force, duct
speed against the push.

* Tracking error (cm): the vehicle's first position stream minus the position setpoint
  interpolated at its times (world frame), per axis and horizontal ``|e_xy|``, inside the
  setpoint's time span.
* Path coloured by error: the x-y path (m) cut into four classes of ``|e_xy|`` (edges at its
  50th, 75th and 90th percentiles), one legend entry per class, the setpoint dashed.
* Object motion, per object the manifest names: travel (m, horizontal distance from its first
  position: cart, drawer), door angle (deg, yaw change from the first sample), crate tilt (deg,
  angle between its z axis and world z).
* Contact force (N): the magnitude of every measured force stream, a commanded or planned force
  dashed (:func:`~ductam_logs.metrics.contact_force.command_stream`); without a sensor the
  horizontal external-force estimate (:func:`~ductam_logs.metrics.contact.estimate_external_force`).
  Contacts shaded.
* Duct speed against the push: mean of rpm5 and rpm6 (rpm) against the push (N: a sensor's fx,
  + = the vehicle pushes, or minus the external-force estimate along the body x axis), samples
  inside the contacts (all samples when none).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.contact import estimate_external_force
from ductam_logs.metrics.contact_force import command_stream
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Task, Trial
from ductam_logs.reports.panels.model import Band, Line, Omitted, Panel, PanelKind, SeriesTable
from ductam_logs.reports.panels.series import make_table, make_xy_table

__all__ = ["ERROR_COLOURS", "INTERACTION_TASKS", "ductam_panels", "error_classes"]

FloatArray = npt.NDArray[np.float64]

INTERACTION_TASKS = (Task.CART, Task.DOOR, Task.DRAWER, Task.CRATE)
#: Low to high tracking error (blue to red).
ERROR_COLOURS = ("#2166ac", "#67a9cf", "#ef8a62", "#b2182b")
_AXIS = ("#1f77b4", "#2ca02c", "#d62728")
_GROUP = "DuctAM"


def _first(trial: Trial, kind: StreamKind, body: str) -> Stream | None:
    return next((s for s in trial.find(kind, body) if s.samples > 1), None)


def error_classes(err: FloatArray) -> tuple[FloatArray, tuple[str, ...]]:
    """Class index 0..3 of each ``|e_xy|`` (m; NaN -> -1) and the classes' labels (cm)."""
    ok = np.isfinite(err)
    edges = np.percentile(err[ok], [50, 75, 90]) if ok.any() else np.zeros(3)
    cls = np.where(ok, np.searchsorted(edges, np.where(ok, err, 0.0), side="right"), -1)
    top = float(np.nanmax(err)) if ok.any() else 0.0
    bounds = [0.0, *edges.tolist(), top]
    labels = tuple(f"|e_xy| {bounds[i] * 100:.1f}-{bounds[i + 1] * 100:.1f} cm"
                   for i in range(4))
    return cls.astype(np.float64), labels


def _tracking(trial: Trial, bands: tuple[Band, ...], out: list[Panel],
              omitted: list[Omitted]) -> None:
    body = trial.meta.vehicle_body
    pos = _first(trial, StreamKind.POSITION, body)
    ref = _first(trial, StreamKind.REFERENCE, body)
    if pos is None or ref is None:
        omitted.append(Omitted("Tracking error", "needs the vehicle's position and a position "
                               "setpoint" + ("" if pos is None else " (no setpoint logged)"),
                               _GROUP))
        return
    t = pos.data["t"].to_numpy(np.float64)
    rt = ref.data["t"].to_numpy(np.float64)
    inside = (t >= rt[0]) & (t <= rt[-1])
    err = np.full((t.size, 3), np.nan)
    for j, c in enumerate("xyz"):
        if c in pos.data.columns and c in ref.data.columns:
            r = ref.data[c].to_numpy(np.float64)
            ok = np.isfinite(r)
            if ok.sum() >= 2:
                err[:, j] = np.where(inside, pos.data[c].to_numpy(np.float64)
                                     - np.interp(t, rt[ok], r[ok]), np.nan)
    exy = np.hypot(err[:, 0], err[:, 1])
    if not np.isfinite(exy).any():
        omitted.append(Omitted("Tracking error", "the position and the setpoint do not overlap "
                               "in time", _GROUP))
        return
    table = make_table(t, [err[:, 0] * 100, err[:, 1] * 100, err[:, 2] * 100, exy * 100],
                       ["ex", "ey", "ez", "exy"])
    lines = (*(Line(0, f"e{c}", f"e_{c}", _AXIS[j]) for j, c in enumerate("xyz")),
             Line(0, "exy", "|e_xy|", "#111111", width=2.0))
    out.append(Panel("ductam-error", "Tracking error per axis",
                     f"Position ({pos.topic or pos.source}) minus setpoint "
                     f"({ref.topic or ref.source}) interpolated at the position's times, "
                     "world frame.",
                     PanelKind.TIME, "time (s)", "error (cm)", (table,), lines, bands,
                     group=_GROUP, sources=(pos.source, ref.source)))
    cls, labels = error_classes(exy)
    x = pos.data["x"].to_numpy(np.float64)
    y = pos.data["y"].to_numpy(np.float64)
    tables: list[SeriesTable] = []
    path_lines: list[Line] = []
    for k in range(4):
        mine = cls == k
        # the neighbours of a class's samples join its segments to the next class's
        keep = mine | np.r_[mine[1:], False] | np.r_[False, mine[:-1]]
        if not mine.any():
            continue
        tables.append(make_xy_table(t, np.where(keep, x, np.nan), np.where(keep, y, np.nan)))
        path_lines.append(Line(len(tables) - 1, "y", labels[k], ERROR_COLOURS[k], width=2.2))
    tables.append(make_xy_table(rt, ref.data["x"], ref.data["y"]))
    path_lines.append(Line(len(tables) - 1, "y", "setpoint", "#111111", "dashed"))
    out.append(Panel("ductam-path-error", "Path coloured by tracking error",
                     "x-y path of the vehicle (world frame), coloured by the horizontal error "
                     "|e_xy| (classes at its 50th, 75th and 90th percentiles); setpoint dashed.",
                     PanelKind.XY, "x (m)", "y (m)", tuple(tables), tuple(path_lines),
                     height=380, group=_GROUP, sources=(pos.source, ref.source)))


def _tilt_deg(data: object) -> FloatArray:
    import pandas as pd

    assert isinstance(data, pd.DataFrame)
    qx = data["qx"].to_numpy(np.float64)
    qy = data["qy"].to_numpy(np.float64)
    cos = np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)
    return np.asarray(np.degrees(np.arccos(cos)), dtype=np.float64)


def _objects(trial: Trial, bands: tuple[Band, ...], out: list[Panel],
             omitted: list[Omitted]) -> None:
    task = trial.meta.task
    for n, obj in enumerate(trial.meta.objects):
        pos = _first(trial, StreamKind.POSITION, obj)
        att = _first(trial, StreamKind.ATTITUDE, obj)
        if task is Task.DOOR or task is Task.CRATE:
            if att is None:
                omitted.append(Omitted(f"Motion of {obj}", f"no attitude stream of {obj}",
                                       _GROUP))
                continue
            t = att.data["t"].to_numpy(np.float64)
            if task is Task.DOOR:
                yaw = att.data["yaw"].to_numpy(np.float64, copy=True)  # unwrapped in place
                ok = np.isfinite(yaw)
                yaw[ok] = np.unwrap(yaw[ok])
                first = yaw[ok][0] if ok.any() else 0.0
                value, what, label = np.degrees(yaw - first), "Door angle", "angle (deg)"
                caption = f"Yaw of {obj} from its first sample (deg, + = counter-clockwise)."
            else:
                value, what, label = _tilt_deg(att.data), "Crate tilt", "tilt (deg)"
                caption = f"Angle between {obj}'s z axis and world z (deg)."
            source = att
        else:
            if pos is None:
                omitted.append(Omitted(f"Motion of {obj}", f"no position stream of {obj}",
                                       _GROUP))
                continue
            t = pos.data["t"].to_numpy(np.float64)
            xy = pos.data[["x", "y"]].to_numpy(np.float64)
            ok = np.isfinite(xy).all(axis=1)
            start = xy[ok][0] if ok.any() else np.zeros(2)
            value = np.hypot(xy[:, 0] - start[0], xy[:, 1] - start[1])
            what = {Task.CART: "Cart travel", Task.DRAWER: "Drawer travel"}.get(task, "Travel")
            label = "travel (m)"
            caption = f"Horizontal distance of {obj} from its first position (m)."
            source = pos
        table = make_table(t, [value], ["v"])
        out.append(Panel(f"ductam-object-{n}", f"{what}: {obj}",
                         f"{caption} Source {source.source} ({source.topic}).",
                         PanelKind.TIME, "time (s)", label, (table,),
                         (Line(0, "v", obj, "#8c564b", width=1.8),), bands, group=_GROUP,
                         sources=(source.source,)))


def _contact_force(trial: Trial, bands: tuple[Band, ...], contacts: Sequence[tuple[float, float]],
                   out: list[Panel], omitted: list[Omitted]) -> None:
    cmd = command_stream(trial)
    sensors = [s for s in trial.find(StreamKind.FORCE) if s.samples > 1 and s is not cmd]
    tables: list[SeriesTable] = []
    lines: list[Line] = []
    push_t = push = None
    origin = ""
    drawn = [s.source for s in sensors] + ([cmd.source] if cmd is not None else [])
    push_source = ""
    for i, s in enumerate(sensors):
        f = s.data[[c for c in ("fx", "fy", "fz") if c in s.data.columns]].to_numpy(np.float64)
        t = s.data["t"].to_numpy(np.float64)
        tables.append(make_table(t, [np.linalg.norm(f, axis=1)], ["f"]))
        lines.append(Line(len(tables) - 1, "f", f"|F| {s.topic or s.source}",
                          ("#9467bd", "#1f77b4", "#ff7f0e")[i % 3], width=1.8))
        if push is None and "fx" in s.data.columns:
            push_t, push, push_source = t, s.data["fx"].to_numpy(np.float64), s.source
            origin = f"{s.topic or s.source} fx"
    if cmd is not None:
        f = cmd.data[[c for c in ("fx", "fy", "fz") if c in cmd.data.columns]].to_numpy(np.float64)
        tables.append(make_table(cmd.data["t"], [np.linalg.norm(f, axis=1)], ["f"]))
        lines.append(Line(len(tables) - 1, "f", f"|F| command {cmd.topic}", "#111111", "dashed"))
    what = "measured"
    if not sensors:
        est = estimate_external_force(trial)
        if isinstance(est, NotApplicable):
            omitted.append(Omitted("Contact force", f"no force sensor and no external-force "
                                   f"estimate ({est.reason})", _GROUP))
            return
        d = est.data
        t = d["t"].to_numpy(np.float64)
        tables.append(make_table(t, [np.hypot(d["fx"], d["fy"]), d["fx_b"]], ["fh", "fxb"]))
        lines += [Line(len(tables) - 1, "fh", "|F_ext,xy| estimate", "#9467bd", width=1.8),
                  Line(len(tables) - 1, "fxb", "F_ext along x_b", "#8c564b", "dashed")]
        push_t, push = t, -d["fx_b"].to_numpy(np.float64)
        origin = "minus the external-force estimate along x_b: the vehicle's push"
        what = (f"estimated (m a - (R F_b + m g), acceleration from {est.acceleration}, "
                f"{est.cutoff_hz:.0f} Hz low-pass)")
    shaded = (f"{len(contacts)} contact{'s' if len(contacts) > 1 else ''} shaded." if contacts
              else "No contact detected (nothing shaded).")
    out.append(Panel("ductam-force", "Contact force", f"Force magnitude, {what}. {shaded}",
                     PanelKind.TIME, "time (s)", "force (N)", tuple(tables), tuple(lines),
                     bands, group=_GROUP, sources=tuple(drawn)))
    rpm = next((s for s in trial.find(StreamKind.RPM) if s.samples > 1), None)
    if rpm is None or push is None or push_t is None:
        omitted.append(Omitted("Duct speed against the push", "needs an rpm stream and a force",
                               _GROUP))
        return
    duct = rpm.data[[c for c in ("rpm5", "rpm6") if c in rpm.data.columns]]
    if duct.empty or not np.isfinite(duct.to_numpy(np.float64)).any():
        omitted.append(Omitted("Duct speed against the push", "no duct rpm (rpm5, rpm6)",
                               _GROUP))
        return
    rt = rpm.data["t"].to_numpy(np.float64)
    mean = np.nanmean(duct.to_numpy(np.float64), axis=1)
    ok = np.isfinite(mean)
    sel = (push_t >= rt[ok][0]) & (push_t <= rt[ok][-1]) & np.isfinite(push)
    if contacts:
        sel &= np.any([(push_t >= a) & (push_t <= b) for a, b in contacts], axis=0)
    if sel.sum() < 2:
        omitted.append(Omitted("Duct speed against the push", "the rpm and the force do not "
                               "overlap in the contacts", _GROUP))
        return
    x = push[sel]
    y = np.interp(push_t[sel], rt[ok], mean[ok])
    table = make_table(x, [y], ["rpm"])
    inside = "inside the contacts" if contacts else "over the whole log (no contact detected)"
    out.append(Panel("ductam-rpm-push", "Duct speed against the push",
                     f"Mean of rpm5 and rpm6 ({rpm.topic or rpm.source}) against the push "
                     f"({origin}), samples {inside}.", PanelKind.SCATTER, "push (N)",
                     "duct speed (rpm)", (table,), (Line(0, "rpm", "duct rpm", "#8c564b",
                                                         "dots"),), height=300, group=_GROUP,
                     sources=(rpm.source, push_source) if push_source else (rpm.source,)))


def ductam_panels(trial: Trial, bands: tuple[Band, ...],
                  contacts: Sequence[tuple[float, float]]
                  ) -> tuple[tuple[Panel, ...], tuple[Omitted, ...]]:
    """The DuctAM panels of a trial (figure-8: tracking; interaction tasks: all)."""
    out: list[Panel] = []
    omitted: list[Omitted] = []
    task = trial.meta.task
    if task is Task.FIGURE8 or task in INTERACTION_TASKS:
        _tracking(trial, bands, out, omitted)
    if task in INTERACTION_TASKS:
        _objects(trial, bands, out, omitted)
        _contact_force(trial, bands, contacts, out, omitted)
    return tuple(out), tuple(omitted)
