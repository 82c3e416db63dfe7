"""Exports of a normalized trial to the formats other tools read (docs/export.md).

:func:`export_trial` writes one trial in any of :class:`ExportFormat`: TUM trajectories (evo),
a wide CSV on one time axis (spreadsheets, PlotJuggler), MCAP with Foxglove schemas (Foxglove),
a hive-partitioned Parquet dataset (pandas, DuckDB). The layer reads the model; it uses the
metrics layer for the clock alignment, the choice of the tracked pose and reference (as the
``metrics`` command makes them) and the contact intervals written to the MCAP.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ductam_logs.export.base import ExportFormat, ExportOptions, FormatResult, parse_formats
from ductam_logs.model.trial import Trial

__all__ = [
    "ExportFormat",
    "ExportOptions",
    "ExportResult",
    "FormatResult",
    "export_trial",
    "parse_formats",
]


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_trial` wrote for one trial, per format, and its warnings."""

    trial: str
    formats: tuple[FormatResult, ...]
    warnings: tuple[str, ...]

    @property
    def files(self) -> tuple[Path, ...]:
        return tuple(f for r in self.formats for f in r.files)


def export_trial(trial: Trial, formats: str | Iterable[str], out_dir: str | Path,
                 options: ExportOptions | None = None) -> ExportResult:
    """Write ``trial`` to ``out_dir`` (created) in each of ``formats`` (``"tum,csv"`` or a list).

    The clocks are aligned once (unless ``options.align`` is off) and every format is written
    from the same aligned trial. A format that has nothing to write (TUM without a position
    stream) gives a warning and the others are still written.

    Raises:
        UsageError: an unknown format (the message lists the valid ones) or bad options.
        OutputError: a file cannot be written; ReportError: the Foxglove SDK is missing for
            ``mcap``.
    """
    from ductam_logs.export.prepare import prepare

    chosen = parse_formats(formats)
    opt = options or ExportOptions()
    out = Path(out_dir)
    prepared = prepare(trial, opt)
    results: list[FormatResult] = []
    for fmt in chosen:
        if fmt is ExportFormat.TUM:
            from ductam_logs.export.tum import write_tum

            results.append(write_tum(prepared, out, opt.max_gap_s))
        elif fmt is ExportFormat.CSV:
            from ductam_logs.export.csv_wide import write_csv

            results.append(write_csv(prepared, out, opt.csv_rate_hz, opt.max_gap_s))
        elif fmt is ExportFormat.MCAP:
            from ductam_logs.export.mcap_foxglove import write_mcap

            results.append(write_mcap(prepared, out, opt.max_gap_s))
        else:
            from ductam_logs.export.parquet_dataset import write_parquet_dataset

            results.append(write_parquet_dataset(prepared, out))
    warnings = prepared.warnings + tuple(w for r in results for w in r.warnings)
    return ExportResult(trial.meta.name, tuple(results), warnings)
