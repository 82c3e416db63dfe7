"""Flight segments of a ROS bag / MCAP from the flight controller's own topics.

* px4_msgs ``VehicleStatus`` (``/fmu/out/vehicle_status``, ``vehicle_status_v1``, ...):
  ``arming_state`` (2 = ARMED) -> ``arming`` intervals; ``nav_state`` -> ``flight_mode``
  intervals (PX4's names); an armed -> disarmed change whose ``latest_disarming_reason`` is the
  kill switch (9), lockdown (10) or the failure detector (11) is an abort (``kill``,
  ``lockdown``, ``abort``); entering TERMINATION is a ``termination``.
* px4_msgs ``VehicleLandDetected.landed`` -> ``landed`` intervals.
* mavros_msgs ``State``: ``armed`` -> ``arming``, ``mode`` -> ``flight_mode``, but only from
  messages sent while the FCU was ``connected`` (before that mavros knows neither).

Times are the rows' trial times (s). ``facts`` are one-line statements for ``inspect``
(e.g. a vehicle disarmed for the whole recording, and the reason PX4 gives for its last disarm).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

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
from ductam_logs.parsers.ros.messages import PX4_DISARM_REASONS, base_type

__all__ = ["SEGMENT_TYPES", "StatusRows", "segments_from_status"]

#: Message types read for flight segments (normalized, unversioned names).
SEGMENT_TYPES: Final = frozenset({"px4_msgs/msg/VehicleStatus", "mavros_msgs/msg/State",
                                  "px4_msgs/msg/VehicleLandDetected"})
_ABORT_REASONS: Final = {9: AbortKind.KILL, 10: AbortKind.LOCKDOWN, 11: AbortKind.ABORT}


@dataclass(frozen=True, eq=False)
class StatusRows:
    """All rows of one status topic: its type, trial times (s) and the spec's row values."""

    topic: str
    typename: str
    t_s: npt.NDArray[np.float64]
    values: Sequence[tuple[Any, ...]]


@dataclass(frozen=True)
class StatusResult:
    """Segments of a source and the facts worth a line."""

    segments: FlightSegments
    facts: tuple[str, ...]


def _typename(name: str) -> str:
    t = base_type(name)
    return t[:-2] if t.startswith("px4_msgs/") and t[-2:-1] == "V" and t[-1].isdigit() else t


def _px4_status(r: StatusRows, source: str) -> tuple[list[Interval], list[Abort], list[str]]:
    armed = [bool(v[1]) for v in r.values]
    nav = [int(v[0]) for v in r.values]
    reason = [int(v[2]) for v in r.values]
    intervals = [*intervals_from_samples(SegmentKind.ARMING, r.t_s,
                                         ["armed" if a else "disarmed" for a in armed],
                                         source, f"{r.topic}.arming_state"),
                 *intervals_from_samples(SegmentKind.FLIGHT_MODE, r.t_s,
                                         [NAV_STATE_NAMES.get(n, f"nav_state {n}") for n in nav],
                                         source, f"{r.topic}.nav_state")]
    aborts = []
    for k in range(1, len(armed)):
        if armed[k - 1] and not armed[k] and reason[k] in _ABORT_REASONS:
            aborts.append(Abort(_ABORT_REASONS[reason[k]], float(r.t_s[k]),
                                f"disarmed by {PX4_DISARM_REASONS[reason[k]]}", source,
                                f"{r.topic}.latest_disarming_reason"))
        if nav[k] == 13 and nav[k - 1] != 13:
            aborts.append(Abort(AbortKind.TERMINATION, float(r.t_s[k]),
                                "nav_state TERMINATION (flight termination)", source,
                                f"{r.topic}.nav_state"))
    facts = []
    if armed and not any(armed):
        why = PX4_DISARM_REASONS.get(reason[0], f"reason {reason[0]}")
        facts.append(f"arming: disarmed in all {len(armed)} messages of {r.topic} "
                     f"({r.t_s[0]:.2f} .. {r.t_s[-1]:.2f} s): no armed flight in this log; "
                     f"PX4's last disarm, before the recording, was by {why}")
    return intervals, aborts, facts


def _mavros_state(r: StatusRows, source: str) -> tuple[list[Interval], list[str], list[str]]:
    ok = np.array([bool(v[2]) for v in r.values], dtype=bool)
    if not ok.any():
        return [], [f"{source}: {r.topic}: {len(r.values)} messages, none while the FCU was "
                    "connected: arming and flight mode not logged"], \
            [f"arming: unknown: {r.topic} has {len(r.values)} message(s), none sent while "
             "mavros was connected to the flight controller"]
    t = r.t_s[ok]
    vals = [v for v, k in zip(r.values, ok, strict=True) if k]
    return [*intervals_from_samples(SegmentKind.ARMING, t,
                                    ["armed" if v[1] else "disarmed" for v in vals], source,
                                    f"{r.topic}.armed"),
            *intervals_from_samples(SegmentKind.FLIGHT_MODE, t, [str(v[0]) for v in vals],
                                    source, f"{r.topic}.mode")], [], []


def segments_from_status(rows: Sequence[StatusRows], source: str) -> StatusResult:
    """The flight segments of one source from its status topics (see the module doc)."""
    intervals: list[Interval] = []
    aborts: list[Abort] = []
    missing: list[str] = []
    facts: list[str] = []
    for r in rows:
        if not r.values:
            continue
        name = _typename(r.typename)
        if name == "px4_msgs/msg/VehicleStatus":
            i, a, f = _px4_status(r, source)
            intervals += i
            aborts += a
            facts += f
        elif name == "mavros_msgs/msg/State":
            i, m, f = _mavros_state(r, source)
            intervals += i
            missing += m
            facts += f
        elif name == "px4_msgs/msg/VehicleLandDetected":
            intervals += intervals_from_samples(
                SegmentKind.LANDED, r.t_s, ["landed" if v[0] else "in_air" for v in r.values],
                source, f"{r.topic}.landed")
    if not rows:
        missing.append(f"{source}: no px4_msgs VehicleStatus or mavros State topic: arming "
                       "and flight mode not logged")
    return StatusResult(FlightSegments(tuple(intervals), tuple(sorted(aborts,
                                                                      key=lambda a: a.t_s)),
                                       tuple(missing)), tuple(facts))
