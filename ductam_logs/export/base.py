"""Shared types of the exporters: formats, options, results, file-name rules."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from ductam_logs.errors import UsageError
from ductam_logs.model.trial import Stream

__all__ = [
    "ExportFormat",
    "ExportOptions",
    "FormatResult",
    "parse_formats",
    "safe_name",
    "stream_keys",
]


class ExportFormat(StrEnum):
    """The export formats (see docs/export.md)."""

    TUM = "tum"
    CSV = "csv"
    MCAP = "mcap"
    PARQUET = "parquet"


@dataclass(frozen=True)
class ExportOptions:
    """Choices of :func:`~ductam_logs.export.export_trial`.

    Attributes:
        align: estimate and apply the sources' clock offsets first (as ``metrics`` does), so
            every exported time is on the flight log's clock.
        position: vehicle position stream of the TUM / MCAP pose: ``auto`` (mocap, else flight
            log, else onboard), ``mocap``, ``flight_log`` or ``onboard`` (as ``metrics``).
        csv_rate_hz: rate of the CSV's uniform time axis, Hz.
        max_gap_s: no interpolation across two samples further apart than this, s (CSV cells
            empty; TUM / MCAP poses whose attitude would need it are left out and counted).
    """

    align: bool = True
    position: str = "auto"
    csv_rate_hz: float = 100.0
    max_gap_s: float = 0.2

    def __post_init__(self) -> None:
        if not self.csv_rate_hz > 0:
            raise UsageError("--rate", f"must be > 0 Hz, got {self.csv_rate_hz}")
        if not self.max_gap_s > 0:
            raise UsageError("--max-gap", f"must be > 0 s, got {self.max_gap_s}")
        if self.position not in ("auto", "mocap", "flight_log", "onboard"):
            raise UsageError("--position", f"unknown choice {self.position!r}; valid: auto, "
                             "mocap, flight_log, onboard")


@dataclass(frozen=True)
class FormatResult:
    """What one exporter wrote for one trial: the files and the warnings (one line each)."""

    format: ExportFormat
    files: tuple[Path, ...]
    warnings: tuple[str, ...] = ()


def parse_formats(formats: str | Iterable[str]) -> tuple[ExportFormat, ...]:
    """``"tum,csv"`` or ``["tum", "csv"]`` to formats, in the given order, without repeats.

    Raises:
        UsageError: an unknown or empty format list (the message lists the valid ones).
    """
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    names = [str(f).strip().lower() for f in items if str(f).strip()]
    valid = ", ".join(f.value for f in ExportFormat)
    unknown = [n for n in names if n not in {f.value for f in ExportFormat}]
    if unknown:
        raise UsageError("--to", f"unknown format(s) {', '.join(unknown)}; valid: {valid}")
    if not names:
        raise UsageError("--to", f"no format given; valid: {valid}")
    return tuple(dict.fromkeys(ExportFormat(n) for n in names))


def safe_name(name: str) -> str:
    """A file-name-safe version of a trial, body or source name (letters, digits, ``-_.``)."""
    out = "".join(c if c.isalnum() or c in "-_." else "_" for c in name).strip(".")
    return out or "_"


def stream_keys(streams: Iterable[Stream]) -> tuple[str, ...]:
    """A key per stream that makes ``(body, kind, key)`` unique: the source id, with the topic
    appended (``source:topic``, slashes as ``_``) where one source has several such streams."""
    items = list(streams)
    triples = [(s.body, s.kind, s.source) for s in items]
    out = []
    for s, triple in zip(items, triples, strict=True):
        key = s.source
        if triples.count(triple) > 1:
            key = f"{key}:{s.topic.strip('/').replace('/', '_') or 'stream'}"
        out.append(key)
    return tuple(out)
