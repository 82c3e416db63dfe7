"""File-level data-quality issues of a ULog: dropouts, corruption, truncation, empty topics."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any

import numpy as np

from ductam_logs.model.trial import DataQualityIssue, IssueKind
from ductam_logs.parsers.ulog.read import ULogRead
from ductam_logs.parsers.ulog.topics import ULogContext

__all__ = ["file_issues"]


def _dropouts(ctx: ULogContext, dropouts: Sequence[Any]) -> list[DataQualityIssue]:
    """One DROPOUT issue per logger 'O' message (duration in ms, at the last timestamp)."""
    if not dropouts:
        return []
    total_ms = sum(int(d.duration) for d in dropouts)
    t_us = np.array([int(d.timestamp) for d in dropouts], dtype=np.float64)
    t_s = ctx.trial_time(t_us)
    n = len(dropouts)
    return [
        ctx.issue(IssueKind.DROPOUT,
                  f"logger dropped data for {int(d.duration)} ms at t = {t:.3f} s "
                  f"(dropout {i} of {n}, {total_ms} ms in total)",
                  t_start_s=float(t), duration_s=int(d.duration) / 1000)
        for i, (d, t) in enumerate(zip(dropouts, t_s, strict=True), start=1)
    ]


def file_issues(ctx: ULogContext, read: ULogRead, wanted: Sequence[str],
                loaded: Collection[str]) -> list[DataQualityIssue]:
    """Dropouts, corruption, a cut-off end, and wanted topics that are logged (have a format)
    but hold no message."""
    ulog = read.ulog
    issues = _dropouts(ctx, ulog.dropouts)
    if ulog.file_corruption:
        said = "; ".join(read.pyulog_output)[:300]
        issues.append(ctx.issue(
            IssueKind.CORRUPTION, "pyulog found corrupt bytes and skipped them"
            + (f" ({said})" if said else "") + "; the readable messages are kept"))
    if read.unread_bytes:
        issues.append(ctx.issue(
            IssueKind.CORRUPTION, f"pyulog stopped reading at byte {read.stopped_at} of "
            f"{read.size_bytes}: the last {read.unread_bytes} bytes are not read"))
    tail = read.tail
    if tail.truncated:
        what = f"a '{tail.last_type}' message" if tail.last_type not in ("", "?") else "a header"
        issues.append(ctx.issue(
            IssueKind.TRUNCATED, f"file ends inside {what}: the last {tail.bytes_lost} bytes "
            f"(after offset {tail.end_offset}) are lost; everything before is kept",
            count=1))
    formats = ulog.message_formats
    for name in wanted:
        if name in formats and name not in loaded:
            issues.append(ctx.issue(IssueKind.NO_DATA,
                                    f"topic {name} is logged but has no messages", name))
    return issues
