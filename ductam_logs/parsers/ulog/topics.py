"""Typed access to one logged topic instance, and the context the ULog stream builders share.

The reader gives each topic instance as a dict of flat numpy arrays (``q[0]``..``q[3]``,
``esc[0].esc_rpm``). :class:`TopicTable` hides that layout: float64 columns by name, vectors by
base name, and the sample times on the trial clock. Builders never touch reader records.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.model.frames import FrameConversion
from ductam_logs.model.schema import COLUMNS, StreamKind, make_frame
from ductam_logs.model.trial import (
    VEHICLE,
    Clock,
    DataQualityIssue,
    IssueKind,
    Stream,
    VehicleParams,
)
from ductam_logs.parsers.ulog.timecheck import TimeWindow, impossible_times

__all__ = ["PX4_BOOT_CLOCK", "Built", "TopicTable", "ULogContext"]

FloatArray = npt.NDArray[np.float64]

#: The source clock of every ULog stream: PX4 microseconds since boot.
PX4_BOOT_CLOCK: Final = "px4_boot_us"


@dataclass(frozen=True, eq=False)
class TopicTable:
    """One instance of one logged topic.

    Attributes:
        name: topic name, e.g. ``"actuator_outputs"``.
        multi_id: instance number (0 = the main instance).
        columns: the flattened field arrays (pyulog's names; read only here).
        field_counts: array sizes of the topic's top-level fields from the log's format, e.g.
            ``{"esc": 8}`` for ``esc_report[8] esc`` (0 for scalars).
    """

    name: str
    multi_id: int
    columns: Mapping[str, npt.NDArray[Any]]
    field_counts: Mapping[str, int]

    @property
    def topic(self) -> str:
        """``name`` for instance 0, else ``name[multi_id]``."""
        return self.name if self.multi_id == 0 else f"{self.name}[{self.multi_id}]"

    def __len__(self) -> int:
        return int(self.columns["timestamp"].shape[0])

    def has(self, field: str) -> bool:
        return field in self.columns

    def has_vector(self, base: str, size: int) -> bool:
        return all(f"{base}[{i}]" in self.columns for i in range(size))

    def raw(self, field: str) -> npt.NDArray[Any]:
        """The field's array as logged (its own dtype)."""
        return self.columns[field]

    def col(self, field: str) -> FloatArray:
        """The field as float64; all-NaN when the field is absent."""
        arr = self.columns.get(field)
        if arr is None:
            return np.full(len(self), np.nan)
        return arr.astype(np.float64)

    def first_col(self, *fields: str) -> FloatArray | None:
        """The first of ``fields`` that exists, as float64, or None."""
        for f in fields:
            if f in self.columns:
                return self.columns[f].astype(np.float64)
        return None

    def vector(self, base: str, size: int) -> FloatArray:
        """``base[0]..base[size-1]`` stacked to (N, size) float64; NaN for absent entries."""
        out = np.full((len(self), size), np.nan)
        for i in range(size):
            arr = self.columns.get(f"{base}[{i}]")
            if arr is not None:
                out[:, i] = arr
        return out

    def scalars(self, names: Sequence[str]) -> FloatArray | None:
        """Fields ``names`` stacked to (N, len(names)) float64 when all exist, else None."""
        if not all(n in self.columns for n in names):
            return None
        return np.stack([self.columns[n].astype(np.float64) for n in names], axis=1)

    def timestamps_us(self, field: str = "timestamp") -> FloatArray:
        """The field (us since boot) as float64: exact for any time below 2**53 us (285
        years); corrupt huge values stay huge instead of wrapping. ``timestamp`` is converted
        once per table and shared (read-only: derive, never write into it)."""
        if field == "timestamp":
            return self._timestamp_us
        return self.columns[field].astype(np.float64)

    @cached_property
    def _timestamp_us(self) -> FloatArray:
        t: FloatArray = self.columns["timestamp"].astype(np.float64)
        t.flags.writeable = False
        return t


def _text_frame(kind: StreamKind, t: FloatArray, columns: Mapping[str, npt.ArrayLike]
                ) -> pd.DataFrame:
    """:func:`~ductam_logs.model.schema.make_frame`'s frame of a kind with text columns, built
    directly: text columns straight to the ``string`` dtype (a third of the time);
    :class:`Stream` validates the result the same way."""
    spec = COLUMNS[kind]
    if not set(columns) <= {c.name for c in spec}:
        return make_frame(kind, t, columns)  # its error names the unknown columns
    n = t.shape[0]
    data: dict[str, Any] = {"t": t}
    for col in spec[1:]:
        value = columns.get(col.name)
        if col.is_text:
            text = (np.full(n, "", dtype=object) if value is None
                    else np.asarray(value, dtype=object))
            data[col.name] = pd.array(text, dtype=pd.StringDtype())  # = "string"
        else:
            data[col.name] = (np.full(n, np.nan) if value is None
                              else np.asarray(value, dtype=np.float64))
    return pd.DataFrame(data)


@dataclass(frozen=True)
class ULogContext:
    """What every builder needs: axes, clock, vehicle channel mapping, source id.

    Attributes:
        source: the source id of the streams and issues.
        conversion: source axes (NED/FRD) to trial axes (z-up / FLU).
        start_us: the log's start timestamp (us since boot).
        offset_s: ``t_trial = t_boot_s + offset_s``.
        vehicle: channel mapping and PWM settings.
        bodies: topic (``name`` or ``name[i]``) to body name; unlisted topics are the
            vehicle's (e.g. ``{"vehicle_mocap_odometry": "mocap"}``).
        window: plausible sample times (see :mod:`~ductam_logs.parsers.ulog.timecheck`);
            samples outside it are left out of every stream and counted.
    """

    source: str
    conversion: FrameConversion
    start_us: int
    offset_s: float
    vehicle: VehicleParams
    bodies: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    window: TimeWindow = field(default_factory=TimeWindow)

    def body_for(self, topic: str) -> str:
        """The body of a stream from ``topic``: the ``bodies`` entry of the topic (with or
        without its ``[instance]``), else :data:`VEHICLE`."""
        if topic in self.bodies:
            return self.bodies[topic]
        return self.bodies.get(topic.partition("[")[0], VEHICLE)

    @property
    def clock(self) -> Clock:
        return Clock(PX4_BOOT_CLOCK, self.offset_s)

    def trial_time(self, t_us: FloatArray) -> FloatArray:
        """Microseconds since boot (float64, integral) to the trial clock in s; the
        difference to the log start is taken first, so it is exact."""
        rel = (np.asarray(t_us, dtype=np.float64) - float(self.start_us)) * 1e-6
        return rel + (self.start_us * 1e-6 + self.offset_s)

    def span_text(self) -> str:
        """The plausible window on the trial clock, for messages."""
        if not np.isfinite(self.window.lo_us) or not np.isfinite(self.window.hi_us):
            return "any time"
        lo, hi = self.trial_time(np.array([self.window.lo_us, self.window.hi_us]))
        return f"{lo:.3f} .. {hi:.3f} s"

    def trial_time_or_nan(self, t_us: float) -> float:
        """One time (us since boot) on the trial clock, NaN when it is impossible."""
        arr = np.array([t_us], dtype=np.float64)
        return float(self.trial_time(arr)[0]) if self.keep_mask(arr)[0] else float("nan")

    def keep_mask(self, t_us: FloatArray) -> npt.NDArray[np.bool_]:
        """True for samples whose time is possible."""
        return ~impossible_times(np.asarray(t_us, dtype=np.float64), self.window)

    def issue(self, kind: IssueKind, message: str, stream: str | None = None, count: int = 0,
              t_start_s: float | None = None, duration_s: float | None = None
              ) -> DataQualityIssue:
        return DataQualityIssue(kind, self.source, message, stream, count, t_start_s,
                                duration_s)

    def stream(self, kind: StreamKind, topic: str, t_us: FloatArray,
               columns: Mapping[str, npt.ArrayLike], body: str | None = None) -> Built:
        """A stream on the trial clock (body: ``body``, else :meth:`body_for` the topic); rows
        are sorted by time when the log's were not; samples with impossible times are left
        out and counted (one ``clock`` issue)."""
        issues: tuple[DataQualityIssue, ...] = ()
        t_us = np.asarray(t_us, dtype=np.float64)
        bad = impossible_times(t_us, self.window)
        if bad.any():
            n_bad = int(bad.sum())
            shown = ", ".join(f"{x:.6g} s" for x in self.trial_time(t_us[bad][:3]))
            issues += (self.issue(
                IssueKind.CLOCK, f"{topic} ({kind.value}): {n_bad} of {t_us.size} samples "
                f"have impossible times (e.g. {shown}; possible: {self.span_text()}): left out",
                kind.value, n_bad),)
            keep = ~bad
            t_us = t_us[keep]
            columns = {k: (np.asarray(v)[keep] if np.ndim(v) else v)
                       for k, v in columns.items()}
        t = self.trial_time(t_us)
        if t.size > 1:
            backwards = int(np.count_nonzero(np.diff(t) < 0))
            if backwards:
                order = np.argsort(t, kind="stable")
                t = t[order]
                columns = {k: np.asarray(v)[order] for k, v in columns.items()}
                issues += (self.issue(IssueKind.NON_MONOTONIC,
                                     f"{topic}: timestamp goes backwards {backwards} times; "
                                     "rows sorted by time", kind.value, backwards),)
        owner = self.body_for(topic) if body is None else body
        if any(c.is_text for c in COLUMNS[kind]):
            stream = Stream(kind, owner, _text_frame(kind, t, columns), self.source, topic,
                            self.clock)
        else:  # one float64 block, the time rule checked on ``t`` (not read back)
            stream = Stream.of_columns(kind, owner, t, columns, self.source, topic, self.clock)
        return Built((stream,), issues)


@dataclass(frozen=True, eq=False)
class Built:
    """Streams and data-quality issues produced by one builder."""

    streams: tuple[Stream, ...] = ()
    issues: tuple[DataQualityIssue, ...] = ()

    def __add__(self, other: Built) -> Built:
        return Built(self.streams + other.streams, self.issues + other.issues)

    @staticmethod
    def of_issue(issue: DataQualityIssue) -> Built:
        return Built((), (issue,))
