"""File-level data-quality issues of a ULog: dropouts, corruption, truncation, empty topics."""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Final

import numpy as np
import numpy.typing as npt

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import FlightSegments, SegmentKind
from ductam_logs.model.trial import DataQualityIssue, IssueKind, Stream
from ductam_logs.parsers.ulog.read import ULogRead
from ductam_logs.parsers.ulog.records import Dropout, ULogFile
from ductam_logs.parsers.ulog.topics import ULogContext

__all__ = ["DuctIdle", "duct_idle", "file_issues"]

#: A duct command above this magnitude (normalized, -1..1) counts as "commanded".
COMMANDED: Final = 0.05
#: Skipped byte ranges named one by one in the corruption issue (the rest are summed).
_SHOWN_RANGES: Final = 5


@dataclass(frozen=True)
class DuctIdle:
    """What the duct-ESC check found: warnings, and facts for ``SourceInfo.details``."""

    issues: tuple[DataQualityIssue, ...] = ()
    facts: Mapping[str, str] = field(default_factory=dict)


def _armed_mask(segments: FlightSegments, t: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    if not segments.known(SegmentKind.ARMING):
        return np.ones(t.shape, dtype=bool)
    return segments.mask(SegmentKind.ARMING, "armed", t)


def duct_idle(ctx: ULogContext, streams: Sequence[Stream],
              segments: FlightSegments) -> DuctIdle:
    """Duct ESCs (rpm5, rpm6) that read 0 in every message.

    A duct that was never commanded (its ``u5`` / ``u6`` within +-0.05, NaN, or beyond +-1 -
    a PWM outside the output range, e.g. PX4's disarmed 900 us of an unused output - while
    armed, the whole log when arming is not logged) is idle by design, e.g. a quad-mode flight: that
    is a fact (``details["ducts_idle"]``), not a warning. A duct commanded while it reads 0 is
    a ``no_data`` warning.
    """
    issues: list[DataQualityIssue] = []
    idle: list[str] = []
    commands = [s for s in streams if s.kind is StreamKind.ACTUATORS]
    for rpm in (s for s in streams if s.kind is StreamKind.RPM):
        for i, ch in zip((5, 6), ctx.vehicle.duct_channels, strict=True):
            col = rpm.data[f"rpm{i}"].to_numpy(np.float64)
            ok = np.isfinite(col)
            if not ok.any() or np.any(col[ok] != 0):
                continue
            peak = 0.0
            where = ""
            for act in commands:
                u = act.data[f"u{i}"].to_numpy(np.float64)
                u = u[_armed_mask(segments, act.data["t"].to_numpy(np.float64))]
                u = u[np.isfinite(u) & (np.abs(u) <= 1.0 + 1e-9)]  # beyond: output off
                if u.size and float(np.max(np.abs(u))) > abs(peak):
                    peak = float(u[np.argmax(np.abs(u))])
                    where = act.topic
            if abs(peak) > COMMANDED:
                issues.append(ctx.issue(
                    IssueKind.NO_DATA, f"{rpm.topic}: ESC {ch} (rpm{i}) reads 0 in every "
                    f"message although duct {i} was commanded up to {peak:+.2f} ({where})",
                    StreamKind.RPM.value, int(ok.sum())))
            else:
                idle.append(f"ESC {ch} (rpm{i})")
    facts = ({"ducts_idle": f"{', '.join(idle)} read 0 rpm in every message and were not "
              "commanded (ducts idle)"} if idle else {})
    return DuctIdle(tuple(issues), facts)


def _dropouts(ctx: ULogContext, dropouts: Sequence[Dropout]) -> list[DataQualityIssue]:
    """One DROPOUT issue per logger 'O' message of 1 ms or more (duration, at the last
    timestamp); 0 ms messages lose nothing and are only counted in the others' message (and in
    ``details["dropouts"]``)."""
    lossy = [d for d in dropouts if int(d.duration) > 0]
    if not lossy:
        return []
    total_ms = sum(int(d.duration) for d in lossy)
    zero = len(dropouts) - len(lossy)
    t_s = [ctx.trial_time_or_nan(float(d.timestamp)) for d in lossy]
    n = len(lossy)
    extra = f"; {zero} more of 0 ms" if zero else ""
    return [
        ctx.issue(IssueKind.DROPOUT,
                  f"logger dropped data for {int(d.duration)} ms "
                  + (f"at t = {t:.3f} s" if np.isfinite(t) else
                     "at an unknown time (dated after an impossible timestamp)")
                  + f" (dropout {i} of {n}, {total_ms} ms in total{extra})",
                  t_start_s=float(t) if np.isfinite(t) else None,
                  duration_s=int(d.duration) / 1000)
        for i, (d, t) in enumerate(zip(lossy, t_s, strict=True), start=1)
    ]


def _skipped_text(log: ULogFile) -> str:
    """The corruption issue's text: where bytes were skipped, how many malformed messages."""
    ranges = []
    for s in log.skipped[:_SHOWN_RANGES]:
        ranges.append(f"{s.length} bytes from byte {s.offset}"
                      + (" to the end of the file" if s.to_end else "")
                      + (" (all zeros)" if s.zeros else ""))
    if len(log.skipped) > _SHOWN_RANGES:
        rest = log.skipped[_SHOWN_RANGES:]
        ranges.append(f"{sum(s.length for s in rest)} bytes in {len(rest)} more places")
    parts = []
    if ranges:
        parts.append("skipped bytes holding no valid message: " + "; ".join(ranges))
    if log.bad_messages:
        parts.append(f"left out {log.bad_messages} malformed messages (a data message of an "
                     "unknown id or of the wrong size, or a message that does not fit its type)")
    return "the ULog reader " + "; ".join(parts) + "; the readable messages are kept"


def file_issues(ctx: ULogContext, read: ULogRead, wanted: Sequence[str],
                loaded: Collection[str], quiet: Collection[str] = ()) -> list[DataQualityIssue]:
    """Dropouts, corruption (bytes skipped, malformed messages left out), a cut-off end, and
    wanted topics that are logged (have a format) but hold no message (except the ``quiet``
    ones)."""
    log = read.log
    issues = _dropouts(ctx, log.dropouts)
    if log.corrupt:
        issues.append(ctx.issue(IssueKind.CORRUPTION, _skipped_text(log)))
    tail = read.tail
    if tail.truncated:
        what = f"a '{tail.last_type}' message" if tail.last_type not in ("", "?") else "a header"
        issues.append(ctx.issue(
            IssueKind.TRUNCATED, f"file ends inside {what}: the last {tail.bytes_lost} bytes "
            f"(after offset {tail.end_offset}) are lost; everything before is kept",
            count=1))
    formats = log.formats
    for name in wanted:
        if name in formats and name not in loaded and name not in quiet:
            issues.append(ctx.issue(IssueKind.NO_DATA,
                                    f"topic {name} is logged but has no messages", name))
    return issues
