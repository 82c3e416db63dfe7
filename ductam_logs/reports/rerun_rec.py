"""One Rerun recording (``.rrd``) per trial, for scrubbing through a flight in the Rerun viewer.

Layout of the recording (entity paths; timeline ``trial_time``, a duration in seconds on the
trial clock):

* ``/world``: z-up world (``RIGHT_HAND_Z_UP``), metres.
* ``/world/vehicle``: the vehicle pose (``Transform3D`` translation + rotation, columnar), with
  ``/world/vehicle/body`` a 230 x 220 x 130 mm box and ``/world/vehicle/ducts`` the two ducted
  fans' thrust arrows along body x (length 0.1 m per newton; + = push, - = reversed pull).
* ``/world/reference`` (reference path) and ``/world/trail`` (flown path) as line strips.
* ``/world/markers/<body>``: labelled mocap markers, one point cloud per frame.
* ``/world/objects/<body>``: every other tracked body (pose + 0.3 m box), and its path as
  ``/world/trails/<body>``.
* ``/events/contacts`` (contact start / end) and ``/events/log`` (the logs' messages): text logs.
* ``/plots/position/{x,y,z}`` (m, world), ``/plots/attitude/{pitch,roll,yaw}`` (deg, yaw
  unwrapped), ``/plots/rpm/{rotor1..4,duct5,duct6}`` (rpm), ``/plots/force/{fx,fy,fz}`` (N),
  ``/plots/tracking/error_xy`` (m): scalars at the streams' full rate.
* ``/state/{armed,flight_mode,duct_mode}``: ``StateChange`` at each change (from the events:
  PX4 arming and navigation state, DuctAM's duct/quad switch).
* ``/panels/<panel key>/<series>``: every time panel of the HTML report
  (:func:`~.panels.paper.trial_panels`, built once for both), the same decimated series on the
  same trial clock, in the unit of the panel's y axis.

The blueprint puts the 3-D view on the left; on the right a "headline" tab (position, attitude,
tracking, for interaction tasks the contact force and duct speed; the states; the text log) is
open, and a "panels" tab holds one plot per HTML panel.

Writing: the recording goes to an in-memory binary stream of the SDK, read once at the end
(waiting at most :data:`FLUSH_TIMEOUT_S`) and written to the file by this module, so the
encoded recording is held in memory once (docs/bounds.md). The SDK's own file sink is not
used: on a full disk its writer thread dies, ``flush`` then waits out its timeout and dropping
the stream blocks forever (the process never exits); here a full disk is an ``OSError`` of an
ordinary Python write, i.e. one ``error: PATH: reason`` line and exit 2, the temporary file
removed.

rerun-sdk is an optional extra (``pip install ductam-logs[rerun]``), imported only here.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.atomic import write_atomic
from ductam_logs.errors import ReportError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Trial
from ductam_logs.reports.content import TrialReport
from ductam_logs.reports.escape import inside, safe_name
from ductam_logs.reports.figures import Interval
from ductam_logs.reports.panels.model import PanelSet

__all__ = ["ARROW_M_PER_N", "TIMELINE", "duct_thrust_n", "rrd_file_name", "write_recording"]

#: Name of the trial-clock timeline in every recording.
TIMELINE = "trial_time"
#: Length of a thrust arrow per newton of thrust, m/N.
ARROW_M_PER_N = 0.1
#: Positions of the two ducted fans in the body frame (FLU, m): side by side, 1 cm above the CoM.
DUCT_OFFSETS_B = ((0.0, 0.045, 0.01), (0.0, -0.045, 0.01))
OBJECT_BOX_HALF_M = 0.15
#: Longest wait (s) for the SDK to hand over the encoded recording at the end.
FLUSH_TIMEOUT_S = 10.0
_MODE_RGB = {"duct": (31, 95, 191), "quad": (200, 50, 30)}

FloatArray = npt.NDArray[np.float64]


def rrd_file_name(trial_name: str) -> str:
    """The recording's file name of a trial (safe, inside the output directory)."""
    return f"{safe_name(trial_name)}.rrd"


def _rerun() -> Any:
    try:
        import rerun
    except ImportError as err:
        raise ReportError("rerun", "rerun-sdk is not installed; install the extra with `pip "
                          "install ductam-logs[rerun]` or leave 'rerun' out of --format") from err
    return rerun


def duct_thrust_n(rpm: npt.ArrayLike, push_n_per_rpm2: float, pull_n_per_rpm2: float) -> FloatArray:
    """Signed thrust of one duct from its signed speed: ``k rpm^2`` (push/pull coefficients), N."""
    r = np.asarray(rpm, dtype=np.float64)
    return np.where(r >= 0, push_n_per_rpm2, -pull_n_per_rpm2) * r * r


def _finite(frame: pd.DataFrame, cols: Sequence[str]) -> pd.DataFrame:
    return frame.loc[np.all(np.isfinite(frame[list(cols)].to_numpy(np.float64)), axis=1)]


def _entity(rr: Any, name: str) -> str:
    return str(rr.escape_entity_path_part(name))


def _times(rr: Any, t: npt.ArrayLike) -> list[Any]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64))]


def _scalars(rec: Any, rr: Any, path: str, t: FloatArray, values: FloatArray, name: str,
             colour: tuple[int, int, int] | None = None) -> None:
    ok = np.isfinite(values)
    if not ok.any():
        return
    rec.log(path, rr.SeriesLines(names=name, colors=[colour] if colour else None), static=True)
    rec.send_columns(path, indexes=_times(rr, t[ok]),
                     columns=rr.Scalars.columns(scalars=values[ok]))


def _pose(rec: Any, rr: Any, path: str, trial: Trial, body: str) -> FloatArray | None:
    """Send a body's pose columns; returns its finite (N, 3) positions for the trail."""
    pos = trial.frame(StreamKind.POSITION, body)
    xyz: FloatArray | None = None
    if pos is not None and len(pos):
        good = _finite(pos, ["x", "y", "z"])
        if len(good):
            xyz = good[["x", "y", "z"]].to_numpy(np.float64)
            rec.send_columns(path, indexes=_times(rr, good["t"].to_numpy()),
                             columns=rr.Transform3D.columns(translation=xyz))
    att = trial.frame(StreamKind.ATTITUDE, body)
    if att is not None and len(att):
        good = _finite(att, ["qw", "qx", "qy", "qz"])
        if len(good):
            xyzw = good[["qx", "qy", "qz", "qw"]].to_numpy(np.float64)
            rec.send_columns(path, indexes=_times(rr, good["t"].to_numpy()),
                             columns=rr.Transform3D.columns(quaternion=xyzw))
    return xyz


def _strip(xyz: FloatArray, max_points: int = 20000) -> FloatArray:
    step = max(1, int(np.ceil(len(xyz) / max_points)))
    return xyz[::step] if step > 1 else xyz


def _ducts(rec: Any, rr: Any, trial: Trial) -> None:
    rpm = trial.frame(StreamKind.RPM)
    if rpm is None or not len(rpm) or not rpm[["rpm5", "rpm6"]].notna().any().any():
        return
    veh = trial.meta.vehicle
    good = rpm.loc[rpm[["rpm5", "rpm6"]].notna().all(axis=1)]
    f5 = duct_thrust_n(good["rpm5"], veh.duct_push_n_per_rpm2, veh.duct_pull_n_per_rpm2)
    f6 = duct_thrust_n(good["rpm6"], veh.duct_push_n_per_rpm2, veh.duct_pull_n_per_rpm2)
    n = len(good)
    vectors = np.zeros((n, 2, 3))
    vectors[:, 0, 0] = f5 * ARROW_M_PER_N
    vectors[:, 1, 0] = f6 * ARROW_M_PER_N
    origins = np.broadcast_to(np.asarray(DUCT_OFFSETS_B), (n, 2, 3)).reshape(-1, 3)
    rec.log("world/vehicle/ducts", rr.Arrows3D.from_fields(
        colors=[(240, 150, 20)], radii=[0.006], labels=["duct 5", "duct 6"]), static=True)
    rec.send_columns(
        "world/vehicle/ducts", indexes=_times(rr, good["t"].to_numpy()),
        columns=rr.Arrows3D.columns(vectors=vectors.reshape(-1, 3),
                                    origins=origins).partition(np.full(n, 2)))


def _markers(rec: Any, rr: Any, trial: Trial) -> None:
    """Labelled mocap markers as one point cloud per frame (``/world/markers/<body>``)."""
    used: set[str] = set()
    for stream in trial.find(StreamKind.MARKERS):
        data = _finite(stream.data, ["t", "x", "y", "z"]).sort_values("t", kind="stable")
        if data.empty:
            continue
        t = data["t"].to_numpy(np.float64)
        times, counts = np.unique(t, return_counts=True)
        base = f"world/markers/{_entity(rr, stream.body or stream.source)}"
        path, n = base, 2
        while path in used:
            path, n = f"{base}_{n}", n + 1
        used.add(path)
        rec.log(path, rr.Points3D.from_fields(radii=[0.007], colors=[(230, 120, 20)]),
                static=True)
        rec.send_columns(path, indexes=_times(rr, times), columns=rr.Points3D.columns(
            positions=data[["x", "y", "z"]].to_numpy(np.float64)).partition(counts))


def _events(rec: Any, rr: Any, trial: Trial, contacts: Sequence[Interval]) -> bool:
    any_event = False
    for i, c in enumerate(contacts):
        label = f" with {c.label}" if c.label else ""
        rec.set_time(TIMELINE, duration=float(c.start_s))
        rec.log("events/contacts", rr.TextLog(f"contact {i + 1} starts{label}",
                                              level=rr.TextLogLevel.INFO))
        rec.set_time(TIMELINE, duration=float(c.end_s))
        rec.log("events/contacts", rr.TextLog(
            f"contact {i + 1} ends{label} after {c.end_s - c.start_s:.2f} s",
            level=rr.TextLogLevel.INFO))
        any_event = True
    levels = {"debug": rr.TextLogLevel.DEBUG, "info": rr.TextLogLevel.INFO,
              "warning": rr.TextLogLevel.WARN, "error": rr.TextLogLevel.ERROR}
    for stream in trial.find(StreamKind.EVENTS):
        data = stream.data
        ok = np.isfinite(data["t"].to_numpy(np.float64))
        if not ok.any():
            continue
        data = data.loc[ok]
        texts = [f"[{stream.source}] {k}: {m}" for k, m in zip(data["kind"], data["text"],
                                                               strict=True)]
        lv = [str(levels.get(str(x), rr.TextLogLevel.INFO)) for x in data["level"]]
        rec.send_columns("events/log", indexes=_times(rr, data["t"].to_numpy()),
                         columns=rr.TextLog.columns(text=texts, level=lv))
        any_event = True
    rec.reset_time()
    return any_event


def _tracking_error(trial: Trial) -> tuple[FloatArray, FloatArray] | None:
    pos, ref = trial.frame(StreamKind.POSITION), trial.frame(StreamKind.REFERENCE)
    if pos is None or ref is None or len(ref) < 2 or len(pos) == 0:
        return None
    ref = _finite(ref, ["x", "y"])
    if len(ref) < 2:
        return None
    t = pos["t"].to_numpy(np.float64)
    inside_ref = (t >= ref["t"].iloc[0]) & (t <= ref["t"].iloc[-1])
    t = t[inside_ref]
    rt = ref["t"].to_numpy(np.float64)
    ex = pos["x"].to_numpy(np.float64)[inside_ref] - np.interp(t, rt, ref["x"].to_numpy(np.float64))
    ey = pos["y"].to_numpy(np.float64)[inside_ref] - np.interp(t, rt, ref["y"].to_numpy(np.float64))
    return t, np.hypot(ex, ey)


def _plots(rec: Any, rr: Any, trial: Trial) -> None:
    att = trial.frame(StreamKind.ATTITUDE)
    if att is not None and len(att):
        t = att["t"].to_numpy(np.float64)
        _scalars(rec, rr, "plots/attitude/pitch", t, np.degrees(att["pitch"].to_numpy(np.float64)),
                 "pitch (deg)", (31, 95, 191))
        _scalars(rec, rr, "plots/attitude/roll", t, np.degrees(att["roll"].to_numpy(np.float64)),
                 "roll (deg)", (46, 158, 68))
    rpm = trial.frame(StreamKind.RPM)
    if rpm is not None and len(rpm):
        t = rpm["t"].to_numpy(np.float64)
        for i in range(1, 7):
            name = f"rotor{i}" if i <= 4 else f"duct{i}"
            _scalars(rec, rr, f"plots/rpm/{name}", t, rpm[f"rpm{i}"].to_numpy(np.float64),
                     f"{name} (rpm)")
    roles = {i.id: i.role for i in trial.sources}
    forces = sorted((x for x in trial.find(StreamKind.FORCE) if x.samples),
                    key=lambda x: roles.get(x.source) != "rig")      # the rig's reading first
    if forces:
        f = forces[0].data
        t = f["t"].to_numpy(np.float64)
        for axis in ("fx", "fy", "fz"):
            _scalars(rec, rr, f"plots/force/{axis}", t, f[axis].to_numpy(np.float64), f"{axis} (N)")
    pos = trial.frame(StreamKind.POSITION)
    if pos is not None and len(pos):
        t = pos["t"].to_numpy(np.float64)
        for axis, colour in zip("xyz", ((31, 119, 180), (44, 160, 44), (214, 39, 40)),
                                strict=True):
            _scalars(rec, rr, f"plots/position/{axis}", t, pos[axis].to_numpy(np.float64),
                     f"{axis} (m)", colour)
    if att is not None and len(att):
        yaw = att["yaw"].to_numpy(np.float64).copy()
        ok = np.isfinite(yaw)
        yaw[ok] = np.unwrap(yaw[ok])
        _scalars(rec, rr, "plots/attitude/yaw", att["t"].to_numpy(np.float64), np.degrees(yaw),
                 "yaw (deg)", (214, 39, 40))
    err = _tracking_error(trial)
    if err is not None:
        _scalars(rec, rr, "plots/tracking/error_xy", err[0], err[1], "xy error (m)", (200, 50, 30))


def _states(rec: Any, rr: Any, trial: Trial) -> bool:
    """``/state/<kind>`` as ``StateChange`` rows at each change; True when any was logged."""
    from ductam_logs.reports.panels.shading import state_changes

    changes = state_changes(trial)
    for kind in dict.fromkeys(c.kind for c in changes):
        mine = [c for c in changes if c.kind == kind]
        rec.send_columns(f"state/{kind}", indexes=_times(rr, [c.t_s for c in mine]),
                         columns=rr.StateChange.columns(state=[c.state for c in mine]))
    return bool(changes)


def _panel_series(rec: Any, rr: Any, panels: Sequence[Any]) -> list[tuple[str, str]]:
    """Every time panel's lines as ``/panels/<key>/<series>``; returns (path, title) per panel."""
    from ductam_logs.reports.panels.model import PanelKind

    out = []
    for panel in panels:
        if panel.kind is not PanelKind.TIME:
            continue
        base = f"panels/{_entity(rr, panel.key)}"
        used: set[str] = set()
        for line in panel.lines:
            table = panel.tables[line.table]
            name = _entity(rr, safe_name(line.label) or "series")
            while name in used:
                name += "_"
            used.add(name)
            hexc = line.colour.lstrip("#")
            colour = ((int(hexc[0:2], 16), int(hexc[2:4], 16), int(hexc[4:6], 16))
                      if len(hexc) == 6 else None)
            _scalars(rec, rr, f"{base}/{name}", np.asarray(table.x, np.float64),
                     np.asarray(table.column(line.column), np.float64),
                     f"{line.label} ({panel.y_label})", colour)
        out.append((f"/{base}", panel.title))
    return out


#: Views of the headline tab, in order, when their entities are logged.
_HEADLINE = ("position", "attitude", "tracking", "force", "rpm")


def _blueprint(rrb: Any, groups: Sequence[str], has_events: bool, has_states: bool = False,
               panels: Sequence[tuple[str, str]] = ()) -> Any:
    head = [rrb.TimeSeriesView(origin=f"/plots/{g}", name=g) for g in _HEADLINE if g in groups]
    head += [rrb.TimeSeriesView(origin=f"/plots/{g}", name=g) for g in groups
             if g not in _HEADLINE]
    if has_states:
        head.append(rrb.StateTimelineView(origin="/state", name="armed and modes"))
    if has_events:
        head.append(rrb.TextLogView(origin="/events", name="events"))
    tabs = [rrb.Vertical(*head, name="headline")] if head else []
    if panels:
        tabs.append(rrb.Vertical(*[rrb.TimeSeriesView(origin=p, name=t) for p, t in panels],
                                 name="panels"))
    right = (rrb.Tabs(*tabs, active_tab=0) if tabs
             else rrb.TextLogView(origin="/events"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="world"), right,
                                        column_shares=[3, 2]), collapse_panels=True)


class _Drain:
    """Moves what the SDK encoded from its in-memory stream into ``fh`` (bounded wait)."""

    def __init__(self, stream: Any, fh: Any) -> None:
        self.stream, self.fh = stream, fh

    def __call__(self) -> None:
        try:
            data = self.stream.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT_S)
        except Exception as err:  # the SDK raises RuntimeError on a timed-out flush
            raise OSError(f"rerun did not finish encoding within {FLUSH_TIMEOUT_S:g} s: "
                          f"{err}") from err
        if data:
            self.fh.write(data)


def _record(rr: Any, rrb: Any, report: TrialReport, path: Path,
            panel_set: PanelSet | None) -> None:
    trial = report.trial
    rec = rr.RecordingStream("ductam-logs", recording_id=safe_name(trial.meta.name))
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    from ductam_logs.reports.panels.clocks import own_clocks
    from ductam_logs.reports.panels.model import PanelKind
    from ductam_logs.reports.panels.paper import trial_panels
    from ductam_logs.reports.panels.shading import state_changes

    trial_groups = _plots_dry(trial)
    has_events = bool(report.contacts) or any(s.samples for s in trial.find(StreamKind.EVENTS))
    if panel_set is None:
        panel_set = trial_panels(trial, [(c.start_s, c.end_s) for c in report.contacts],
                                 own_clocks(report.alignment))
    panels = panel_set.panels
    panel_views = [(f"/panels/{_entity(rr, p.key)}", p.title) for p in panels
                   if p.kind is PanelKind.TIME]
    stream = rec.binary_stream()
    rec.send_blueprint(_blueprint(rrb, trial_groups, has_events, bool(state_changes(trial)),
                                  panel_views), make_active=False, make_default=True)
    _log_world(rec, rr, trial)
    _markers(rec, rr, trial)
    _events(rec, rr, trial, report.contacts)
    _plots(rec, rr, trial)
    _states(rec, rr, trial)
    _panel_series(rec, rr, panels)
    with path.open("wb") as fh:
        _Drain(stream, fh)()


def _log_world(rec: Any, rr: Any, trial: Trial) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    veh = trial.meta.vehicle
    colour = _MODE_RGB.get(trial.meta.mode.value, (90, 90, 90))
    rec.log("world/vehicle/body", rr.Boxes3D(half_sizes=[[s / 2 for s in veh.size_m]],
                                             colors=[colour], labels=[trial.meta.name]),
            static=True)
    xyz = _pose(rec, rr, "world/vehicle", trial, trial.meta.vehicle_body)
    if xyz is not None:
        rec.log("world/trail", rr.LineStrips3D([_strip(xyz)], colors=[colour], radii=[0.004]),
                static=True)
    ref = trial.frame(StreamKind.REFERENCE)
    if ref is not None and len(ref):
        good = _finite(ref, ["x", "y", "z"])
        if len(good):
            rec.log("world/reference", rr.LineStrips3D(
                [_strip(good[["x", "y", "z"]].to_numpy(np.float64))], colors=[(20, 20, 20)],
                radii=[0.003]), static=True)
    _ducts(rec, rr, trial)
    _objects(rec, rr, trial)


def _objects(rec: Any, rr: Any, trial: Trial) -> None:
    for body in trial.bodies(StreamKind.POSITION):
        if body == trial.meta.vehicle_body:
            continue
        base = f"world/objects/{_entity(rr, body)}"
        obj_xyz = _pose(rec, rr, base, trial, body)
        rec.log(f"{base}/box", rr.Boxes3D(half_sizes=[[OBJECT_BOX_HALF_M] * 3],
                                          colors=[(120, 120, 120)], labels=[body]), static=True)
        if obj_xyz is not None:
            rec.log(f"world/trails/{_entity(rr, body)}",
                    rr.LineStrips3D([_strip(obj_xyz)], colors=[(120, 120, 120)]), static=True)


def _plots_dry(trial: Trial) -> list[str]:
    """The plot groups :func:`_plots` will fill (for the blueprint, which is saved first)."""
    groups = []
    pos = trial.frame(StreamKind.POSITION)
    if pos is not None and len(pos):
        groups.append("position")
    att = trial.frame(StreamKind.ATTITUDE)
    if att is not None and len(att):
        groups.append("attitude")
    rpm = trial.frame(StreamKind.RPM)
    if rpm is not None and len(rpm):
        groups.append("rpm")
    if trial.find(StreamKind.FORCE):
        groups.append("force")
    if _tracking_error(trial) is not None:
        groups.append("tracking")
    return groups


def write_recording(report: TrialReport, out_dir: Path, file_name: str | None = None,
                    panels: PanelSet | None = None) -> Path:
    """Write the ``.rrd`` of one trial into ``out_dir`` (atomically); returns its path.
    ``panels``: the trial's panels when already built (the pipeline builds them once for the
    page and the ``.rrd``), else built here (:func:`~.panels.paper.trial_panels`).

    Raises:
        ReportError: rerun-sdk is missing or the file cannot be written.
    """
    rr = _rerun()
    import rerun.blueprint as rrb

    path = inside(out_dir, file_name or rrd_file_name(report.trial.meta.name))
    return write_atomic(path, lambda tmp: _record(rr, rrb, report, tmp, panels))
