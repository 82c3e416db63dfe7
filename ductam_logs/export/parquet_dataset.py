"""A Parquet dataset partitioned by trial and stream (hive layout), for pandas, DuckDB, Spark.

Layout, one file per stream::

    DIR/trial=<trial>/stream=<kind>.<body>/source=<source>/part-<i>.parquet
    DIR/trial=<trial>/trial.json

``<body>`` is the stream's body (``trial`` for trial-level events); ``<i>`` counts the streams
of one kind, body and source (usually only ``part-0``; the topic of each is in ``trial.json``
and in the file's key-value metadata ``ductam``). Each file holds the stream's columns exactly
as the trial schema (docs/schema.md): ``t`` (trial clock, s, after the clock alignment) and the
kind's columns in SI units and the model's frames (world z up, body FLU, quaternions w first).
The partition keys ``trial``, ``stream`` and ``source`` are not stored in the files: readers
with hive partitioning (DuckDB ``read_parquet(..., hive_partitioning = true)``, pyarrow,
``pandas.read_parquet(DIR)``) add them as columns. Re-exporting a trial replaces its files and
removes its part files that the new export does not write.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ductam_logs import __version__
from ductam_logs.atomic import write_atomic
from ductam_logs.export.base import ExportFormat, FormatResult, safe_name
from ductam_logs.export.prepare import PreparedTrial
from ductam_logs.model.schema import COLUMNS
from ductam_logs.model.trial import Stream

__all__ = ["stream_partition", "write_parquet_dataset"]


def stream_partition(stream: Stream) -> str:
    """The ``stream=`` value of a stream: ``<kind>.<body>``."""
    return f"{stream.kind.value}.{safe_name(stream.body) if stream.body else 'trial'}"


def _table(stream: Stream) -> pa.Table:
    table = pa.Table.from_pandas(stream.data, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"ductam"] = json.dumps({
        "kind": stream.kind.value, "body": stream.body, "source": stream.source,
        "topic": stream.topic, "clock": stream.clock.source_clock,
        "clock_offset_s": stream.clock.offset_s,
        "units": {c.name: c.unit for c in COLUMNS[stream.kind]}}).encode("utf-8")
    return table.replace_schema_metadata(meta)


def _table_writer(table: pa.Table) -> Callable[[Path], None]:
    def write(tmp: Path) -> None:
        pq.write_table(table, tmp)

    return write


def write_parquet_dataset(prepared: PreparedTrial, out_dir: Path) -> FormatResult:
    """Write (or replace) one trial's partition of the dataset under ``out_dir``."""
    trial = prepared.trial
    root = out_dir / f"trial={safe_name(trial.meta.name)}"
    counts: dict[tuple[str, str], int] = {}
    files: list[Path] = []
    index = []
    for s in trial.streams:
        part = (stream_partition(s), safe_name(s.source))
        i = counts.get(part, 0)
        counts[part] = i + 1
        path = root / f"stream={part[0]}" / f"source={part[1]}" / f"part-{i}.parquet"
        write_atomic(path, _table_writer(_table(s)))
        files.append(path)
        index.append({"file": str(path.relative_to(root)), "kind": s.kind.value,
                      "body": s.body, "source": s.source, "topic": s.topic,
                      "samples": s.samples, "clock": s.clock.source_clock,
                      "clock_offset_s": s.clock.offset_s})
    written = set(files)
    stale = [p for p in root.rglob("part-*.parquet") if p not in written]
    for p in stale:
        p.unlink()
    doc = {"writer": f"ductam-logs {__version__}", "trial": trial.meta.name,
           "task": trial.meta.task.value, "mode": trial.meta.mode.value,
           "vehicle_body": trial.meta.vehicle_body, "objects": list(trial.meta.objects),
           "extra": dict(trial.meta.extra),
           "sources": [{"id": s.id, "path": s.path, "format": s.format, "role": s.role,
                        "sha256": s.sha256} for s in trial.sources],
           "clock_shifts_s": {c.source: c.offset_s for c in prepared.shifts},
           "issues": [str(i) for i in trial.issues], "streams": index}
    text = json.dumps(doc, indent=1)

    def write_doc(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    files.append(write_atomic(root / "trial.json", write_doc))
    warnings = ([f"{trial.meta.name}: Parquet: removed {len(stale)} part file(s) of an earlier "
                 "export that this one does not write"] if stale else [])
    return FormatResult(ExportFormat.PARQUET, tuple(files), tuple(warnings))
