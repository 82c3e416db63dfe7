"""The typed trial model: metadata, sources, streams and data-quality issues.

A :class:`Trial` is what every parser produces and every metric and report reads. It is
immutable: operations such as applying a clock offset return a new trial.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import ModelError
from ductam_logs.model.parameters import ParameterSet, parameters_of
from ductam_logs.model.schema import (
    COLUMNS,
    StreamKind,
    check_times,
    make_frame,
    validate_frame,
)
from ductam_logs.model.segments import FlightSegments
from ductam_logs.model.vehicle import VehicleParams

__all__ = [
    "VEHICLE",
    "Clock",
    "DataQualityIssue",
    "IssueKind",
    "Mode",
    "SourceData",
    "SourceInfo",
    "Stream",
    "Task",
    "Trial",
    "TrialMeta",
    "VehicleParams",
]

#: Name of the vehicle's body in every trial (mocap subjects are mapped onto it).
VEHICLE = "vehicle"


class Task(StrEnum):
    """The experiment a trial belongs to (paper Sec. IV)."""

    FIGURE8 = "figure8"
    FORCE_RIG = "force-rig"
    CART = "cart"
    DOOR = "door"
    DRAWER = "drawer"
    CRATE = "crate"
    UNKNOWN = "unknown"


class Mode(StrEnum):
    """Flight mode: quad (ducts idle), duct (decoupled longitudinal force), or both in one log."""

    DUCT = "duct"
    QUAD = "quad"
    MIXED = "mixed"
    UNKNOWN = "unknown"


class IssueKind(StrEnum):
    """Kinds of data-quality issue."""

    GAP = "gap"                      # missing samples inside a stream (mocap occlusion, NaN)
    DROPOUT = "dropout"              # logger dropped data (ULog 'O' messages)
    CORRUPTION = "corruption"        # unreadable bytes; what precedes them is kept
    TRUNCATED = "truncated"          # file ends mid-record
    SAMPLES_LOST = "samples_lost"    # messages or rows that could not be decoded
    NON_MONOTONIC = "non_monotonic"  # time/frame numbers going backwards (rows kept sorted)
    NO_DATA = "no_data"              # a topic/field is present but holds no usable values
    MISSING = "missing"              # an expected topic, column or stream is absent
    UNITS = "units"                  # odd or unknown units, assumed and said so
    CLOCK = "clock"                  # clock problems (jumps, unknown epoch)
    OTHER = "other"


@dataclass(frozen=True)
class DataQualityIssue:
    """One problem found in a source. ``count`` is the number of samples affected or lost."""

    kind: IssueKind
    source: str
    message: str
    stream: str | None = None
    count: int = 0
    t_start_s: float | None = None
    duration_s: float | None = None

    def __str__(self) -> str:
        where = f"{self.source}" + (f" [{self.stream}]" if self.stream else "")
        return f"{where}: {self.kind.value}: {self.message}"


@dataclass(frozen=True)
class Clock:
    """How a stream's times came onto the trial clock: ``t_trial = t_source_s + offset_s``.

    Attributes:
        source_clock: the source's own time base, e.g. ``"px4_boot_us"``, ``"vicon_frame"``,
            ``"ros_header_stamp_ns"``, ``"ros_log_time_ns"``, ``"csv_seconds"``.
        offset_s: offset added to the source time converted to seconds.
    """

    source_clock: str
    offset_s: float = 0.0


@dataclass(frozen=True)
class SourceInfo:
    """Provenance of one input file (or bag directory)."""

    id: str
    path: str
    format: str
    role: str = ""
    size_bytes: int = 0
    sha256: str = ""
    clock: Clock = Clock("unknown")
    details: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # a plain dict of str keeps the object picklable (process pools, Dask)
        object.__setattr__(self, "details", {str(k): str(v) for k, v in self.details.items()})


@dataclass(frozen=True, eq=False)
class Stream:
    """One time series: ``data`` has exactly the columns of ``kind`` (see schema).

    ``nominal_rate_hz`` is the rate the format states for this stream (a Vicon section's or
    Motive's export frame rate), None when the file states none. An ``events`` frame is always
    in time order (sorted here when it is not).
    """

    kind: StreamKind
    body: str
    data: pd.DataFrame
    source: str
    topic: str = ""
    clock: Clock = Clock("unknown")
    nominal_rate_hz: float | None = None

    def __post_init__(self) -> None:
        if (self.kind is StreamKind.EVENTS and "t" in self.data and len(self.data) > 1
                and not self.data["t"].is_monotonic_increasing):
            ordered = self.data.sort_values("t", kind="stable").reset_index(drop=True)
            object.__setattr__(self, "data", ordered)
        validate_frame(self.kind, self.data, f"{self.source}:{self.topic or self.kind.value}")

    @classmethod
    def of_columns(cls, kind: StreamKind, body: str, t: npt.ArrayLike,
                   columns: Mapping[str, npt.ArrayLike], source: str, topic: str = "",
                   clock: Clock = Clock("unknown"), nominal_rate_hz: float | None = None
                   ) -> Stream:
        """``Stream(kind, body, make_frame(kind, t, columns), source, ...)``, the same stream
        built faster: the time rule (:func:`~ductam_logs.model.schema.check_times`) is checked
        on ``t`` before the frame is built instead of on the frame's ``t`` column afterwards
        (reading a column back out of a frame costs pandas a Series, about 40 us: more than a
        small stream's data), and :func:`~ductam_logs.model.schema.make_frame` gives exactly
        the columns of ``kind``. Kinds with text columns take the constructor's path.

        Raises:
            ModelError: as the constructor (``t`` decreasing, unknown columns, lengths).
        """
        t_arr = np.asarray(t, dtype=np.float64).ravel()
        frame = make_frame(kind, t_arr, columns)
        if kind is StreamKind.EVENTS or any(c.is_text for c in COLUMNS[kind]):
            return cls(kind, body, frame, source, topic, clock, nominal_rate_hz)
        check_times(t_arr, f"{source}:{topic or kind.value}")
        stream = cls.__new__(cls)
        values = {"kind": kind, "body": body, "data": frame, "source": source, "topic": topic,
                  "clock": clock, "nominal_rate_hz": nominal_rate_hz}
        for name, value in values.items():
            object.__setattr__(stream, name, value)
        return stream

    @property
    def samples(self) -> int:
        return len(self.data)

    def shifted(self, delta_s: float) -> Stream:
        """The same stream with ``delta_s`` added to its times (and to its clock offset)."""
        data = self.data.copy()
        data["t"] = data["t"] + delta_s
        clock = Clock(self.clock.source_clock, self.clock.offset_s + delta_s)
        return replace(self, data=data, clock=clock)


@dataclass(frozen=True)
class TrialMeta:
    """What a trial is: name, task, mode, vehicle and the names of its bodies.

    Attributes:
        seed: the random seed of a simulated trial (``seed`` in ``trial.toml``, written by the
            simulator); None for a real flight. Never parsed from the trial's name.
        vehicle_stated: the :class:`VehicleParams` fields the manifest states (or the log,
            where it says so); every other field is DuctAM's default, an assumption the metrics
            that use it say so.
    """

    name: str
    task: Task = Task.UNKNOWN
    mode: Mode = Mode.UNKNOWN
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    vehicle_body: str = VEHICLE
    objects: tuple[str, ...] = ()
    notes: str = ""
    extra: Mapping[str, str] = field(default_factory=dict)
    seed: int | None = None
    vehicle_stated: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "extra", {str(k): str(v) for k, v in self.extra.items()})


@dataclass(frozen=True, eq=False)
class SourceData:
    """What one parser returns for one file: its provenance, streams and issues."""

    info: SourceInfo
    streams: tuple[Stream, ...]
    issues: tuple[DataQualityIssue, ...] = ()
    segments: FlightSegments = field(default_factory=FlightSegments)
    parameters: ParameterSet | None = None


@dataclass(frozen=True, eq=False)
class Trial:
    """One normalized trial: metadata, sources, streams on one clock, data-quality issues,
    flight segments (:mod:`ductam_logs.model.segments`) and per-source parameters
    (:mod:`ductam_logs.model.parameters`)."""

    meta: TrialMeta
    sources: tuple[SourceInfo, ...]
    streams: tuple[Stream, ...]
    issues: tuple[DataQualityIssue, ...] = ()
    segments: FlightSegments = field(default_factory=FlightSegments)
    parameters: tuple[ParameterSet, ...] = ()

    # ----------------------------------------------------------------- look-ups
    def __iter__(self) -> Iterator[Stream]:
        return iter(self.streams)

    def find(
        self, kind: StreamKind | str, body: str | None = None, source: str | None = None
    ) -> tuple[Stream, ...]:
        """All streams of ``kind`` (optionally of one body and/or source), in source order."""
        k = StreamKind(kind)
        return tuple(
            s for s in self.streams
            if s.kind is k and (body is None or s.body == body)
            and (source is None or s.source == source)
        )

    def stream(
        self, kind: StreamKind | str, body: str | None = None, source: str | None = None
    ) -> Stream | None:
        """The preferred stream of ``kind``: the first match by source order, or None.

        With ``body=None`` the vehicle's stream is preferred for per-body kinds.
        """
        if body is None:
            found = self.find(kind, self.meta.vehicle_body, source) or self.find(kind, None, source)
        else:
            found = self.find(kind, body, source)
        return found[0] if found else None

    def frame(
        self, kind: StreamKind | str, body: str | None = None, source: str | None = None
    ) -> pd.DataFrame | None:
        """The data of :meth:`stream`, or None."""
        s = self.stream(kind, body, source)
        return None if s is None else s.data

    def require(self, kind: StreamKind | str, body: str | None = None) -> Stream:
        """Like :meth:`stream` but raises :class:`ModelError` naming what is missing."""
        s = self.stream(kind, body)
        if s is None:
            raise ModelError(self.meta.name, f"no {StreamKind(kind).value} stream"
                             + (f" for body {body!r}" if body else ""))
        return s

    def bodies(self, kind: StreamKind | str) -> tuple[str, ...]:
        """Distinct body names that have a stream of ``kind``."""
        return tuple(dict.fromkeys(s.body for s in self.find(kind)))

    def source(self, source_id: str) -> SourceInfo:
        for info in self.sources:
            if info.id == source_id:
                return info
        raise ModelError(self.meta.name, f"no source {source_id!r}")

    def parameters_of(self, source_id: str) -> ParameterSet:
        """The parameters of one source (an empty set when it logged none)."""
        return parameters_of(self.parameters, source_id)

    def events(self) -> pd.DataFrame:
        """Every source's events in one frame sorted by time (stable): the ``events`` columns
        plus ``source``."""
        frames = [s.data.assign(source=s.source) for s in self.find(StreamKind.EVENTS)
                  if s.samples]
        if not frames:
            cols = [c for c in ("t", "kind", "level", "text", "source")]
            return pd.DataFrame({c: pd.Series([], dtype="float64" if c == "t" else "string")
                                 for c in cols})
        out = pd.concat(frames, ignore_index=True)
        out["source"] = out["source"].astype("string")
        return out.sort_values("t", kind="stable").reset_index(drop=True)

    def time_span(self) -> tuple[float, float]:
        """(first, last) sample time over all streams, s; (nan, nan) for an empty trial."""
        times = [s.data["t"].to_numpy() for s in self.streams if s.samples]
        if not times:
            return (float("nan"), float("nan"))
        return (min(float(t[0]) for t in times), max(float(t[-1]) for t in times))

    # ----------------------------------------------------------------- changes
    def with_source_offset(self, source_id: str, delta_s: float) -> Trial:
        """A new trial with ``delta_s`` added to the times of every stream of one source."""
        self.source(source_id)
        streams = tuple(s.shifted(delta_s) if s.source == source_id else s for s in self.streams)
        sources = tuple(
            replace(i, clock=Clock(i.clock.source_clock, i.clock.offset_s + delta_s))
            if i.id == source_id else i
            for i in self.sources
        )
        segments = self.segments.shifted(source_id, delta_s)
        params = tuple(p.shifted(delta_s) if p.source == source_id else p
                       for p in self.parameters)
        return replace(self, streams=streams, sources=sources, segments=segments,
                       parameters=params)

    def with_streams(self, streams: tuple[Stream, ...]) -> Trial:
        return replace(self, streams=streams)

    def with_issues(self, *issues: DataQualityIssue) -> Trial:
        return replace(self, issues=self.issues + tuple(issues))
