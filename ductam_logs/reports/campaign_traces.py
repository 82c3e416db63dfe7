"""Small per-trial time series for the campaign's overlays of repeated trials.

A campaign's trials are processed in worker processes (or on Dask workers); the overlays of a
group's repeated trials (the paper's Fig. 4-6 style, :mod:`.campaign_overlays`) are drawn in the
parent, after every trial is done, and must include the trials a re-run reuses without loading
them. So each trial's worker writes a :class:`TrialTrace` next to its report,
``traces/<key>.npz`` (one of the trial's outputs: a re-run redoes the trial when it is gone), and
the parent reads them back. A trace is small and bounded: each channel at most
:data:`TRACE_POINTS` samples (min/max decimation, :mod:`.decimate`: peaks survive), float32 on
disk, so 200 trials are a few MB whatever the flights' lengths.

Channels (:class:`Channel`): vehicle x, y, z and the reference's (m, world frame, z up), the
horizontal tracking error (cm, reference interpolated at the position's times), pitch (deg, ZYX,
+ = thrust tilted forward), the rig / contact force ``fx`` (gram-force, + = push), the first
duct's speed (rpm; its command in percent when no rpm is logged, said by ``duct_unit``) and the
first tracked object's horizontal displacement from its first position (m). Times are on the
trial clock shifted so that the alignment event is at t = 0 (figure-8: the reference starts to
move; the push-and-pull tasks: the first contact; the rig: the first sample), falling back to
the first sample when the event is absent (``aligned_at`` says which was used).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from ductam_logs.atomic import write_atomic
from ductam_logs.errors import ReportError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Task, Trial
from ductam_logs.reports.decimate import minmax_indices

if TYPE_CHECKING:
    import pandas as pd

    from ductam_logs.reports.content import TrialReport

__all__ = ["TRACE_DIR", "TRACE_POINTS", "Channel", "EntryTrace", "Series", "TracedEntry",
           "TrialTrace", "alignment_event", "entry_trace", "load_trace", "trace_file", "trace_of",
           "write_trace"]

FloatArray = npt.NDArray[np.float64]

#: Sub-directory of the campaign output holding the traces.
TRACE_DIR = "traces"
#: Most samples per channel of a trace.
TRACE_POINTS = 300
GRAMS_PER_NEWTON = 1000.0 / 9.80665
_FORMAT = "ductam-trace-1"


class Channel(StrEnum):
    """One series of a trace (unit in :attr:`unit`)."""

    X = "x"
    Y = "y"
    Z = "z"
    REF_X = "ref_x"
    REF_Y = "ref_y"
    REF_Z = "ref_z"
    XY_ERROR = "xy_error"
    PITCH = "pitch"
    FORCE = "force"
    DUCT = "duct"
    OBJECT = "object"

    @property
    def unit(self) -> str:
        """The channel's unit (the duct channel: rpm, or % when the trace says so)."""
        return {"xy_error": "cm", "pitch": "deg", "force": "g-f", "duct": "rpm"}.get(
            self.value, "m")


@dataclass(frozen=True, eq=False)
class Series:
    """One channel: ``t_s`` on the aligned trial clock (s), ``values`` in the channel unit."""

    channel: Channel
    t_s: FloatArray
    values: FloatArray


@dataclass(frozen=True, eq=False)
class TrialTrace:
    """A trial's decimated series for the overlays (picklable; see the module docstring).

    Attributes:
        key / name / task / mode: the campaign key, the trial's name and labels.
        aligned_at: the event at t = 0 (``lap-start``, ``first-contact``, ``start``).
        offset_s: where that event is on the trial's own clock, s.
        duct_unit: ``rpm`` or ``%`` (the duct channel is the command when no rpm is logged).
        series: the channels the trial has (each at most :data:`TRACE_POINTS` samples).
        contacts: contact intervals on the aligned clock, s.
    """

    key: str
    name: str
    task: str
    mode: str
    aligned_at: str = "start"
    offset_s: float = 0.0
    duct_unit: str = "rpm"
    series: tuple[Series, ...] = ()
    contacts: tuple[tuple[float, float], ...] = ()

    def get(self, channel: Channel) -> Series | None:
        """The series of ``channel``, or None when the trial has none."""
        return next((s for s in self.series if s.channel is channel), None)


# --------------------------------------------------------------------------- building
def alignment_event(task: str) -> str:
    """The event a trace of ``task`` is aligned at (``lap-start``, ``first-contact``, ``start``)."""
    if task == Task.FIGURE8.value:
        return "lap-start"
    if task in (Task.FORCE_RIG.value, Task.UNKNOWN.value):
        return "start"
    return "first-contact"


def _columns(frame: pd.DataFrame | None, cols: tuple[str, ...]) -> list[str]:
    if frame is None or frame.empty:
        return []
    return [c for c in cols if c in frame.columns and frame[c].notna().any()]


def _decimated(frame: pd.DataFrame, cols: list[str], offset: float, points: int,
               pairs: list[tuple[Channel, str]], scale: float = 1.0) -> list[Series]:
    values = frame[cols].to_numpy(np.float64)
    idx = minmax_indices(values, points)
    t = frame["t"].to_numpy(np.float64)[idx] - offset
    return [Series(ch, t, values[idx, cols.index(col)] * scale) for ch, col in pairs
            if col in cols]


def _xy_error_cm(pos: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame | None:
    """|p_xy - r_xy| at the position's times (reference interpolated), cm; None without overlap."""
    import pandas as pd

    tr = ref["t"].to_numpy(np.float64)
    tp = pos["t"].to_numpy(np.float64)
    ok = np.isfinite(tr) & np.isfinite(ref["x"].to_numpy()) & np.isfinite(ref["y"].to_numpy())
    if ok.sum() < 2:
        return None
    inside = (tp >= tr[ok][0]) & (tp <= tr[ok][-1])
    if not inside.any():
        return None
    rx = np.interp(tp[inside], tr[ok], ref["x"].to_numpy(np.float64)[ok])
    ry = np.interp(tp[inside], tr[ok], ref["y"].to_numpy(np.float64)[ok])
    err = np.hypot(pos["x"].to_numpy(np.float64)[inside] - rx,
                   pos["y"].to_numpy(np.float64)[inside] - ry) * 100.0
    return pd.DataFrame({"t": tp[inside], "e": err})


def _force(trial: Trial) -> pd.DataFrame | None:
    """The rig's force stream (a source with role ``rig`` first), or any force stream."""
    streams = [s for s in trial.find(StreamKind.FORCE) if s.samples and "fx" in s.data.columns
               and s.data["fx"].notna().any()]
    if not streams:
        return None
    roles = {i.id: i.role for i in trial.sources}
    streams.sort(key=lambda s: roles.get(s.source) != "rig")
    return streams[0].data


def _object_displacement(trial: Trial) -> pd.DataFrame | None:
    """Horizontal distance of the first tracked object from its first finite position, m."""
    import pandas as pd

    if not trial.meta.objects:
        return None
    frame = trial.frame(StreamKind.POSITION, trial.meta.objects[0])
    if frame is None or not _columns(frame, ("x", "y")):
        return None
    x, y = frame["x"].to_numpy(np.float64), frame["y"].to_numpy(np.float64)
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    if not ok.size:
        return None
    d = np.hypot(x - x[ok[0]], y - y[ok[0]])
    return pd.DataFrame({"t": frame["t"].to_numpy(np.float64), "d": d})


def trace_of(report: TrialReport, key: str, points: int = TRACE_POINTS) -> TrialTrace:
    """The trace of a reported trial (its streams after the metrics layer's alignment, its
    contact intervals); channels the trial lacks are left out."""
    from ductam_logs.reports.panels.overlay import AlignEvent, align

    trial = report.trial
    contacts = [(c.start_s, c.end_s) for c in report.contacts]
    wanted = AlignEvent(alignment_event(trial.meta.task.value))
    where = align(trial, contacts, wanted)
    if not where.found:
        where = align(trial, contacts, AlignEvent.START)
    off = where.offset_s if math.isfinite(where.offset_s) else 0.0
    series: list[Series] = []
    pos, ref = trial.frame(StreamKind.POSITION), trial.frame(StreamKind.REFERENCE)
    if cols := _columns(pos, ("x", "y", "z")):
        assert pos is not None
        series += _decimated(pos, cols, off, points, [(Channel.X, "x"), (Channel.Y, "y"),
                                                      (Channel.Z, "z")])
    if cols := _columns(ref, ("x", "y", "z")):
        assert ref is not None
        series += _decimated(ref, cols, off, points, [(Channel.REF_X, "x"),
                                                      (Channel.REF_Y, "y"),
                                                      (Channel.REF_Z, "z")])
    if pos is not None and ref is not None and {"x", "y"} <= set(_columns(pos, ("x", "y"))) \
            and {"x", "y"} <= set(_columns(ref, ("x", "y"))):
        err = _xy_error_cm(pos, ref)
        if err is not None and err["e"].notna().any():
            series += _decimated(err, ["e"], off, points, [(Channel.XY_ERROR, "e")])
    att = trial.frame(StreamKind.ATTITUDE)
    if _columns(att, ("pitch",)):
        assert att is not None
        series += _decimated(att, ["pitch"], off, points, [(Channel.PITCH, "pitch")],
                             math.degrees(1.0))
    force = _force(trial)
    if force is not None:
        series += _decimated(force, ["fx"], off, points, [(Channel.FORCE, "fx")],
                             GRAMS_PER_NEWTON)
    duct_unit = "rpm"
    rpm = trial.frame(StreamKind.RPM)
    if cols := _columns(rpm, ("rpm5", "rpm6")):
        assert rpm is not None
        series += _decimated(rpm, cols[:1], off, points, [(Channel.DUCT, cols[0])])
    else:
        act = trial.frame(StreamKind.ACTUATORS)
        if cols := _columns(act, ("u5", "u6")):
            assert act is not None
            duct_unit = "%"
            series += _decimated(act, cols[:1], off, points, [(Channel.DUCT, cols[0])], 100.0)
    obj = _object_displacement(trial)
    if obj is not None:
        series += _decimated(obj, ["d"], off, points, [(Channel.OBJECT, "d")])
    return TrialTrace(key, trial.meta.name, trial.meta.task.value, trial.meta.mode.value,
                      where.event.value, off, duct_unit, tuple(series),
                      tuple((a - off, b - off) for a, b in contacts))


# --------------------------------------------------------------------------- files
def trace_file(key: str) -> str:
    """The trace's path relative to the campaign output (``traces/<key>.npz``)."""
    return f"{TRACE_DIR}/{key}.npz"


def write_trace(out_dir: Path, trace: TrialTrace) -> Path:
    """Write ``trace`` to ``out_dir/traces/<key>.npz`` (atomically; float32 arrays, a JSON
    header; read with :func:`load_trace`, no pickle)."""
    path = out_dir / trace_file(trace.key)
    path.parent.mkdir(parents=True, exist_ok=True)
    head = {"format": _FORMAT, "key": trace.key, "name": trace.name, "task": trace.task,
            "mode": trace.mode, "aligned_at": trace.aligned_at, "offset_s": trace.offset_s,
            "duct_unit": trace.duct_unit, "channels": [s.channel.value for s in trace.series],
            "contacts": [list(c) for c in trace.contacts]}
    arrays = {"header": np.array(json.dumps(head))}
    for s in trace.series:
        arrays[f"{s.channel.value}.t"] = s.t_s.astype(np.float32)
        arrays[f"{s.channel.value}.v"] = s.values.astype(np.float32)

    def save(tmp: Path) -> None:
        with tmp.open("wb") as fh:
            np.savez(fh, allow_pickle=False, **arrays)
    return write_atomic(path, save)


def load_trace(path: Path) -> TrialTrace:
    """Read a trace written by :func:`write_trace`.

    Raises:
        ReportError: the file is missing, not a trace, or its arrays do not match its header.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            head = json.loads(str(data["header"]))
            if head.get("format") != _FORMAT:
                raise ReportError(path, f"not a campaign trace (format {head.get('format')!r})")
            series = []
            for name in head["channels"]:
                t = data[f"{name}.t"].astype(np.float64)
                v = data[f"{name}.v"].astype(np.float64)
                if t.shape != v.shape or t.ndim != 1 or t.size > TRACE_POINTS * 4:
                    raise ReportError(path, f"channel {name!r}: {t.shape} times for "
                                      f"{v.shape} values")
                series.append(Series(Channel(name), t, v))
            return TrialTrace(str(head["key"]), str(head["name"]), str(head["task"]),
                              str(head["mode"]), str(head["aligned_at"]),
                              float(head["offset_s"]), str(head["duct_unit"]), tuple(series),
                              tuple((float(a), float(b)) for a, b in head["contacts"]))
    except ReportError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ReportError(path, f"cannot read the campaign trace: {err}") from err


class TracedEntry(Protocol):
    """A campaign trial as :func:`entry_trace` reads it (the campaign's ``TrialOutcome``)."""

    @property
    def key(self) -> str: ...
    @property
    def ok(self) -> bool: ...
    @property
    def outputs(self) -> tuple[str, ...]: ...


@dataclass(frozen=True, eq=False)
class EntryTrace:
    """What the overlays get from one trial (:func:`entry_trace`).

    Attributes:
        trace: the trial's trace, read from its ``traces/`` output (None: none read).
        problem: why a trace it has could not be read (a warning), else "".
        without: a reported trial with no trace output (no report format written).
    """

    trace: TrialTrace | None = None
    problem: str = ""
    without: bool = False


def entry_trace(out_dir: Path, e: TracedEntry) -> EntryTrace:
    """The trace of one trial for the overlays: read when the trial was reported and wrote one."""
    if not e.ok:
        return EntryTrace()
    name = next((f for f in e.outputs if f.startswith(f"{TRACE_DIR}/")), None)
    if name is None:
        return EntryTrace(without=True)
    try:
        return EntryTrace(load_trace(out_dir / name))
    except ReportError as err:
        return EntryTrace(problem=f"overlays: {err}; trial {e.key} left out")
