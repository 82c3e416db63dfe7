"""Flight segments: armed intervals, flight modes, DuctAM modes and aborts, from a log's topics.

Every interval and abort names the source and topic it was read from; nothing here is inferred
from the motion. Times are on the trial clock, s. A parser fills a :class:`FlightSegments` from
what its format logs (PX4 ULog: ``vehicle_status``, ``actuator_armed``,
``vehicle_land_detected``, ``ductam_mode``, logged messages; a ROS bag: px4_msgs
``VehicleStatus`` or mavros ``State``) and says in :attr:`FlightSegments.missing` what it could
not find (an empty tuple of intervals then means "not logged", not "never armed").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Final

import numpy as np
import numpy.typing as npt

__all__ = [
    "NAV_STATE_NAMES",
    "Abort",
    "AbortKind",
    "FlightSegments",
    "Interval",
    "SegmentKind",
    "intervals_from_samples",
    "merge_segments",
]

#: PX4 ``vehicle_status.nav_state`` values whose meaning is the same in every PX4 version.
NAV_STATE_NAMES: Final = {
    0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER", 5: "AUTO_RTL",
    10: "ACRO", 12: "DESCEND", 13: "TERMINATION", 14: "OFFBOARD", 15: "STAB",
    17: "AUTO_TAKEOFF", 18: "AUTO_LAND", 19: "AUTO_FOLLOW_TARGET", 20: "AUTO_PRECLAND",
    21: "ORBIT",
}


class SegmentKind(StrEnum):
    """What an interval describes."""

    ARMING = "arming"          # value "armed" | "disarmed"
    FLIGHT_MODE = "flight_mode"  # PX4 nav_state name (MANUAL, POSCTL, OFFBOARD, ...) or mavros mode
    DUCTAM_MODE = "ductam_mode"  # "quad" | "duct"
    LANDED = "landed"          # value "landed" | "in_air" (PX4 land detector)


class AbortKind(StrEnum):
    """How a flight was stopped."""

    KILL = "kill"                # kill switch / manual lockdown / actuator kill
    LOCKDOWN = "lockdown"        # actuator_armed.lockdown (e.g. HITL, flight termination)
    TERMINATION = "termination"  # nav_state TERMINATION (flight termination)
    ABORT = "abort"              # a logged message that states an abort or kill


@dataclass(frozen=True)
class Interval:
    """One interval ``[t_start_s, t_end_s)`` in which ``value`` held (trial clock, s).

    The last interval of a log ends at the source's last sample of ``topic``.
    """

    kind: SegmentKind
    value: str
    t_start_s: float
    t_end_s: float
    source: str
    topic: str

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass(frozen=True)
class Abort:
    """A kill, lockdown, flight termination or logged abort at ``t_s`` (trial clock, s)."""

    kind: AbortKind
    t_s: float
    reason: str
    source: str
    topic: str


@dataclass(frozen=True)
class FlightSegments:
    """The segments of a trial (all sources), each naming where it came from.

    Attributes:
        intervals: arming, flight-mode, DuctAM-mode and landed intervals, in time order per kind.
        aborts: kills, lockdowns, terminations and logged aborts, in time order.
        missing: one sentence per thing a source could not say (e.g. ``"flight.ulg: no
            vehicle_status topic: arming and flight mode unknown"``).
    """

    intervals: tuple[Interval, ...] = ()
    aborts: tuple[Abort, ...] = ()
    missing: tuple[str, ...] = ()

    def of(self, kind: SegmentKind | str) -> tuple[Interval, ...]:
        """The intervals of ``kind``, in time order."""
        k = SegmentKind(kind)
        return tuple(sorted((i for i in self.intervals if i.kind is k),
                            key=lambda i: i.t_start_s))

    def known(self, kind: SegmentKind | str) -> bool:
        """True when some source logged ``kind``."""
        return bool(self.of(kind))

    def armed(self) -> tuple[Interval, ...]:
        """The armed intervals (empty both when never armed and when not logged: see
        :meth:`known`)."""
        return tuple(i for i in self.of(SegmentKind.ARMING) if i.value == "armed")

    def value_at(self, kind: SegmentKind | str, t_s: float) -> str | None:
        """The value of ``kind`` at ``t_s``, or None when no interval covers it."""
        for i in self.of(kind):
            if i.t_start_s <= t_s < i.t_end_s or (t_s == i.t_end_s == i.t_start_s):
                return i.value
        return None

    def first_abort(self) -> Abort | None:
        """The earliest abort, or None."""
        return min(self.aborts, key=lambda a: a.t_s, default=None)

    def mask(self, kind: SegmentKind | str, value: str,
             t: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Which of the times ``t`` (s) fall in an interval of ``kind`` with ``value``."""
        times = np.asarray(t, dtype=np.float64)
        out = np.zeros(times.shape, dtype=bool)
        for i in self.of(kind):
            if i.value == value:
                out |= (times >= i.t_start_s) & (times <= i.t_end_s)
        return out

    @property
    def empty(self) -> bool:
        return not self.intervals and not self.aborts

    def shifted(self, source: str, delta_s: float) -> FlightSegments:
        """The same segments with ``delta_s`` added to the times of ``source``'s entries."""
        return FlightSegments(
            intervals=tuple(replace(i, t_start_s=i.t_start_s + delta_s,
                                    t_end_s=i.t_end_s + delta_s) if i.source == source else i
                            for i in self.intervals),
            aborts=tuple(replace(a, t_s=a.t_s + delta_s) if a.source == source else a
                         for a in self.aborts),
            missing=self.missing)


def merge_segments(parts: Sequence[FlightSegments]) -> FlightSegments:
    """The segments of several sources in one (aborts sorted by time)."""
    return FlightSegments(
        intervals=tuple(i for p in parts for i in p.intervals),
        aborts=tuple(sorted((a for p in parts for a in p.aborts), key=lambda a: a.t_s)),
        missing=tuple(m for p in parts for m in p.missing),
    )


def intervals_from_samples(kind: SegmentKind, t_s: npt.ArrayLike, values: Sequence[str],
                           source: str, topic: str) -> tuple[Interval, ...]:
    """Intervals of constant value from time-ordered samples: a new interval at each change;
    the last one ends at the last sample."""
    t = np.asarray(t_s, dtype=np.float64)
    if t.size == 0:
        return ()
    if t.size != len(values):
        raise ValueError(f"{source}:{topic}: {t.size} times but {len(values)} values")
    starts = [0] + [k for k in range(1, t.size) if values[k] != values[k - 1]]
    out = []
    for j, k in enumerate(starts):
        end = t[starts[j + 1]] if j + 1 < len(starts) else t[-1]
        out.append(Interval(kind, values[k], float(t[k]), float(end), source, topic))
    return tuple(out)
