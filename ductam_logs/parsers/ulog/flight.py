"""Flight segments of a ULog: arming, flight mode, DuctAM mode, landed, kills and aborts.

Read from the log's own topics (see docs/ulog.md, "Flight segments"):

* ``vehicle_status.arming_state`` (2 = ARMED in every PX4 version) -> ``arming`` intervals
  ``armed`` / ``disarmed``; ``nav_state`` -> ``flight_mode`` intervals named as PX4 names them
  (``MANUAL``, ``POSCTL``, ``OFFBOARD``, ...; an unknown value as ``nav_state N``); entering
  ``TERMINATION`` is an abort of kind ``termination``;
* ``actuator_armed``: ``manual_lockdown`` / ``kill`` going true -> abort ``kill``;
  ``lockdown`` going true -> ``lockdown``; ``force_failsafe`` / ``termination`` going true ->
  ``termination`` (a flag already true in the first message is a state, not an event);
* ``vehicle_land_detected.landed`` -> ``landed`` intervals ``landed`` / ``in_air``;
* ``ductam_mode.mode`` (0 quad, 1 duct) -> ``ductam_mode`` intervals;
* a logged message that states a kill or an abort (``kill``, ``abort``, ``flight
  termination``, ``emergency stop``), unless the log says the vehicle was disarmed then.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Final

import numpy as np
import numpy.typing as npt

from ductam_logs.model.segments import (
    NAV_STATE_NAMES,
    Abort,
    AbortKind,
    FlightSegments,
    Interval,
    SegmentKind,
    intervals_from_samples,
)
from ductam_logs.parsers.ulog.records import LoggedMessage
from ductam_logs.parsers.ulog.topics import TopicTable, ULogContext

__all__ = ["SEGMENT_TOPICS", "build_segments"]

#: The topics segments are read from (beyond ``ductam_mode``, read for events too).
SEGMENT_TOPICS: Final = ("vehicle_status", "actuator_armed", "vehicle_land_detected")

_ARMED: Final = 2
_MODES: Final = {0: "quad", 1: "duct"}
_TERMINATION: Final = 13
_ABORT_TEXT: Final = re.compile(
    r"\b(kill(ed|[- ]switch)?|abort(ed|ing)?|flight termination|emergency stop)\b", re.I)
_ANSI: Final = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]")
#: actuator_armed flag -> abort kind (PX4 renamed manual_lockdown to kill and force_failsafe
#: to termination; both spellings are read).
_FLAGS: Final = (("manual_lockdown", AbortKind.KILL), ("kill", AbortKind.KILL),
                 ("lockdown", AbortKind.LOCKDOWN), ("force_failsafe", AbortKind.TERMINATION),
                 ("termination", AbortKind.TERMINATION))


def _timed(ctx: ULogContext, table: TopicTable, field: str
           ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """(trial times s, values as int64) of ``field``, impossible times left out."""
    t_us = table.timestamps_us()
    keep = ctx.keep_mask(t_us)
    values = table.raw(field).astype(np.int64)[keep]
    t = ctx.trial_time(t_us[keep])
    order = np.argsort(t, kind="stable")
    return t[order], values[order]


def _status(ctx: ULogContext, table: TopicTable) -> tuple[list[Interval], list[Abort]]:
    intervals: list[Interval] = []
    aborts: list[Abort] = []
    if table.has("arming_state"):
        t, v = _timed(ctx, table, "arming_state")
        intervals += intervals_from_samples(
            SegmentKind.ARMING, t, ["armed" if x == _ARMED else "disarmed" for x in v],
            ctx.source, f"{table.topic}.arming_state")
    if table.has("nav_state"):
        t, v = _timed(ctx, table, "nav_state")
        names = [NAV_STATE_NAMES.get(int(x), f"nav_state {int(x)}") for x in v]
        found = intervals_from_samples(SegmentKind.FLIGHT_MODE, t, names, ctx.source,
                                       f"{table.topic}.nav_state")
        intervals += found
        aborts += [Abort(AbortKind.TERMINATION, i.t_start_s, "nav_state TERMINATION (flight "
                         "termination)", ctx.source, f"{table.topic}.nav_state")
                   for i in found if i.value == "TERMINATION"]
    return intervals, aborts


def _armed_flags(ctx: ULogContext, table: TopicTable) -> list[Abort]:
    aborts = []
    for field, kind in _FLAGS:
        if not table.has(field):
            continue
        t, v = _timed(ctx, table, field)
        rising = np.flatnonzero((v[1:] != 0) & (v[:-1] == 0)) + 1
        aborts += [Abort(kind, float(t[k]), f"actuator_armed.{field} set", ctx.source,
                         f"{table.topic}.{field}") for k in rising]
    return aborts


def _texts(ctx: ULogContext, logged: Sequence[LoggedMessage],
           arming: Sequence[Interval]) -> list[Abort]:
    aborts = []
    for m in logged:
        text = _ANSI.sub("", m.message).strip()
        if not _ABORT_TEXT.search(text) or not ctx.keep_mask(np.array([m.timestamp],
                                                                      dtype=np.float64))[0]:
            continue
        t = float(ctx.trial_time(np.array([m.timestamp], dtype=np.float64))[0])
        state = [i.value for i in arming if i.t_start_s <= t <= i.t_end_s]
        if state and "armed" not in state:
            continue
        kind = AbortKind.KILL if re.search(r"\bkill", text, re.I) else AbortKind.ABORT
        aborts.append(Abort(kind, t, text[:200], ctx.source, "logged_messages"))
    return aborts


def build_segments(ctx: ULogContext, tables: Mapping[str, tuple[TopicTable, ...]],
                   logged: Sequence[LoggedMessage]) -> FlightSegments:
    """The flight segments of one ULog (instance 0 of each topic)."""
    intervals: list[Interval] = []
    aborts: list[Abort] = []
    missing: list[str] = []
    status = tables.get("vehicle_status", ())
    if status:
        found, stops = _status(ctx, status[0])
        intervals += found
        aborts += stops
    else:
        missing.append(f"{ctx.source}: no vehicle_status messages: arming and flight mode "
                       "not logged")
    armed = tables.get("actuator_armed", ())
    if armed:
        aborts += _armed_flags(ctx, armed[0])
    land = tables.get("vehicle_land_detected", ())
    if land and land[0].has("landed"):
        t, v = _timed(ctx, land[0], "landed")
        intervals += intervals_from_samples(
            SegmentKind.LANDED, t, ["landed" if x else "in_air" for x in v], ctx.source,
            f"{land[0].topic}.landed")
    mode = tables.get("ductam_mode", ())
    if mode and mode[0].has("mode"):
        t, v = _timed(ctx, mode[0], "mode")
        intervals += intervals_from_samples(
            SegmentKind.DUCTAM_MODE, t, [_MODES.get(int(x), f"mode {int(x)}") for x in v],
            ctx.source, f"{mode[0].topic}.mode")
    arming = [i for i in intervals if i.kind is SegmentKind.ARMING]
    aborts += _texts(ctx, logged, arming)
    return FlightSegments(tuple(intervals), tuple(sorted(aborts, key=lambda a: a.t_s)),
                          tuple(missing))
