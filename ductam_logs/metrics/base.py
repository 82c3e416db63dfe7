"""Shared pieces of the metrics layer: time windows, "not applicable" results, stream choice.

Every metric function returns either its typed result or :class:`NotApplicable` carrying the
reason (a missing stream, too few samples, ...). Metrics never raise on bad *data*; they raise
:class:`~ductam_logs.errors.MetricsError` only for arguments that make no sense (a window whose
end precedes its start, a negative threshold).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import MetricsError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = [
    "MIN_SAMPLES",
    "NotApplicable",
    "PositionPreference",
    "SourceRole",
    "Window",
    "finite_rows",
    "select_stream",
    "source_role",
]

FloatArray = npt.NDArray[np.float64]

#: Fewest samples a statistic is computed from; fewer gives :class:`NotApplicable`.
MIN_SAMPLES = 3


@dataclass(frozen=True)
class NotApplicable:
    """A metric that does not apply to a trial, and why (one sentence naming the value)."""

    reason: str

    def __bool__(self) -> bool:  # so ``if result:`` reads naturally
        return False


@dataclass(frozen=True)
class Window:
    """A closed time interval on the trial clock, s. ``None`` ends are open."""

    start_s: float | None = None
    end_s: float | None = None

    def __post_init__(self) -> None:
        if (self.start_s is not None and self.end_s is not None
                and not self.end_s >= self.start_s):
            raise MetricsError("window", f"end {self.end_s} s precedes start {self.start_s} s")

    @staticmethod
    def of(window: Window | tuple[float | None, float | None] | None) -> Window:
        """Accept a :class:`Window`, a ``(start, end)`` pair or None (everything)."""
        if window is None:
            return Window()
        if isinstance(window, Window):
            return window
        if len(window) != 2:
            raise MetricsError("window", f"expected (start_s, end_s), got {window!r}")
        return Window(window[0], window[1])

    def mask(self, t: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Boolean mask of the times ``t`` (s) inside the window."""
        tt = np.asarray(t, dtype=np.float64)
        m = np.ones(tt.shape, dtype=bool)
        if self.start_s is not None:
            m &= tt >= self.start_s
        if self.end_s is not None:
            m &= tt <= self.end_s
        return m

    def clip(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The rows of a stream frame inside the window (the frame itself when it is open)."""
        if self.start_s is None and self.end_s is None:
            return frame
        return frame.loc[self.mask(frame["t"].to_numpy())]

    def intersect(self, other: Window) -> Window:
        starts = [s for s in (self.start_s, other.start_s) if s is not None]
        ends = [e for e in (self.end_s, other.end_s) if e is not None]
        start = max(starts) if starts else None
        end = min(ends) if ends else None
        if start is not None and end is not None and end < start:
            end = start
        return Window(start, end)

    def describe(self) -> str:
        a = "-inf" if self.start_s is None else f"{self.start_s:.3f}"
        b = "+inf" if self.end_s is None else f"{self.end_s:.3f}"
        return f"[{a}, {b}] s"


class SourceRole(StrEnum):
    """Roles of a trial's sources (``SourceInfo.role``, from the manifest)."""

    FLIGHT_LOG = "flight_log"
    MOCAP = "mocap"
    ONBOARD = "onboard"
    RIG = "rig"


class PositionPreference(StrEnum):
    """Which vehicle position stream tracking uses.

    ``AUTO`` (the default): the motion capture's vehicle pose (it measures the truth the paper
    reports; after time alignment it is on the flight log's clock), else the flight log's
    estimate, else any vehicle position stream. ``MOCAP`` / ``FLIGHT_LOG`` / ``ONBOARD`` force one
    role (not applicable when the trial has none).
    """

    AUTO = "auto"
    MOCAP = "mocap"
    FLIGHT_LOG = "flight_log"
    ONBOARD = "onboard"


def source_role(trial: Trial, source_id: str) -> str:
    """The role of a source (``""`` when unknown); sniffed from its format when not given."""
    for info in trial.sources:
        if info.id == source_id:
            if info.role:
                return info.role
            fmt = info.format.lower()
            if "ulog" in fmt:
                return SourceRole.FLIGHT_LOG.value
            if "vicon" in fmt or "motive" in fmt or "mocap" in fmt:
                return SourceRole.MOCAP.value
            if "force" in fmt:
                return SourceRole.RIG.value
            if "mcap" in fmt or "bag" in fmt:
                return SourceRole.ONBOARD.value
            return ""
    return ""


def select_stream(
    trial: Trial,
    kind: StreamKind,
    roles: Sequence[str],
    body: str | None = None,
) -> Stream | NotApplicable:
    """The first non-empty stream of ``kind`` for ``body`` (default: the vehicle) whose source has
    the first matching role in ``roles``; ``"*"`` in ``roles`` matches any source."""
    target = trial.meta.vehicle_body if body is None else body
    candidates = [s for s in trial.find(kind, target) if s.samples > 0]
    if not candidates:
        return NotApplicable(f"no {kind.value} stream for body {target!r}")
    for role in roles:
        for s in candidates:
            if role == "*" or source_role(trial, s.source) == role:
                return s
    have = sorted({source_role(trial, s.source) or "?" for s in candidates})
    return NotApplicable(
        f"no {kind.value} stream of {target!r} from a source with role {list(roles)}; have {have}")


def finite_rows(frame: pd.DataFrame, columns: Sequence[str]) -> npt.NDArray[np.bool_]:
    """Mask of the rows whose ``columns`` are all finite."""
    arr = frame.loc[:, list(columns)].to_numpy(dtype=np.float64)
    return np.all(np.isfinite(arr), axis=1)
