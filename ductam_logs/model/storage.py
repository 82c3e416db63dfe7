"""Parquet storage of a trial: one file per stream plus ``trial.json`` (metadata, sources,
issues, and the index of stream files). Any parquet reader (pandas, DuckDB, Spark) can take the
stream files; :func:`read_parquet` rebuilds the :class:`~ductam_logs.model.trial.Trial`.

This module imports the trial model, never the other way round (``Trial`` has no storage
methods), so the model has no import circle."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import pandas as pd

from ductam_logs.atomic import write_atomic, write_text_atomic
from ductam_logs.errors import DuctamError, ModelError, OutputError
from ductam_logs.model.parameters import Parameter, ParameterChange, ParameterSet
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import Abort, AbortKind, FlightSegments, Interval, SegmentKind
from ductam_logs.model.trial import (
    Clock,
    DataQualityIssue,
    IssueKind,
    Mode,
    SourceInfo,
    Stream,
    Task,
    Trial,
    TrialMeta,
    VehicleParams,
)

__all__ = ["SCHEMA_VERSION", "read_parquet", "write_parquet"]

SCHEMA_VERSION = 1


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "_"


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, tuple | list):
        return [_jsonable(v) for v in obj]
    return obj


def _source_doc(info: SourceInfo) -> dict[str, Any]:
    doc = {f.name: getattr(info, f.name) for f in fields(info)}
    doc["clock"] = asdict(info.clock)
    doc["details"] = dict(info.details)
    return dict(_jsonable(doc))


def write_parquet(trial: Trial, directory: str | os.PathLike[str], *,
                  error: type[DuctamError] = OutputError) -> None:
    """Write ``trial`` to ``directory`` (created); every file is replaced atomically.

    Raises:
        error: a file cannot be written (no temporary file is left behind).
    """
    out = Path(directory)
    index = []
    for i, s in enumerate(trial.streams):
        fname = f"{i:03d}_{_safe(s.kind.value)}_{_safe(s.body)}.parquet"
        data = s.data

        def write(tmp: Path, data: pd.DataFrame = data) -> None:
            data.to_parquet(tmp, index=False)

        write_atomic(out / fname, write, error)
        index.append({"file": fname, "kind": s.kind.value, "body": s.body, "source": s.source,
                      "topic": s.topic, "clock": asdict(s.clock)})
    doc = {
        "schema_version": SCHEMA_VERSION,
        "meta": _jsonable({**{f.name: getattr(trial.meta, f.name) for f in fields(trial.meta)},
                           "vehicle": asdict(trial.meta.vehicle),
                           "extra": dict(trial.meta.extra)}),
        "sources": [_source_doc(s) for s in trial.sources],
        "issues": [_jsonable(asdict(i)) for i in trial.issues],
        "streams": index,
        "segments": _jsonable(asdict(trial.segments)),
        "parameters": [_jsonable({"source": p.source,
                                  "parameters": [asdict(x) for x in p.parameters],
                                  "changes": [asdict(c) for c in p.changes]})
                       for p in trial.parameters],
    }
    write_text_atomic(out / "trial.json", json.dumps(doc, indent=1), error)


def read_parquet(directory: str | os.PathLike[str]) -> Trial:
    """Rebuild a trial written by :func:`write_parquet`.

    Raises:
        ModelError: ``trial.json`` is missing, of another schema version, or inconsistent.
    """
    path = Path(directory) / "trial.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise ModelError(path, f"cannot read trial index: {err}") from err
    if doc.get("schema_version") != SCHEMA_VERSION:
        raise ModelError(path, f"schema_version {doc.get('schema_version')!r} != {SCHEMA_VERSION}")
    m = doc["meta"]
    v = m["vehicle"]
    vehicle_fields: dict[str, Any] = {
        k: tuple(x) if isinstance(x, list) else x for k, x in v.items()
    }
    vehicle = VehicleParams(**vehicle_fields)
    meta = TrialMeta(
        name=m["name"], task=Task(m["task"]), mode=Mode(m["mode"]), vehicle=vehicle,
        vehicle_body=m["vehicle_body"], objects=tuple(m["objects"]), notes=m["notes"],
        extra=dict(m["extra"]), seed=m.get("seed"),
        vehicle_stated=tuple(m.get("vehicle_stated", ())),
    )
    sources = tuple(
        SourceInfo(**{**s, "clock": Clock(**s["clock"]),
                      "details": dict(s["details"])})
        for s in doc["sources"]
    )
    issues = tuple(DataQualityIssue(**{**i, "kind": IssueKind(i["kind"])}) for i in doc["issues"])
    streams = []
    for entry in doc["streams"]:
        data = pd.read_parquet(Path(directory) / entry["file"])
        kind = StreamKind(entry["kind"])
        for col in data.columns:
            if data[col].dtype == object:
                data[col] = data[col].astype("string")
        streams.append(Stream(kind=kind, body=entry["body"], data=data, source=entry["source"],
                              topic=entry["topic"], clock=Clock(**entry["clock"])))
    seg = doc.get("segments") or {}
    segments = FlightSegments(
        intervals=tuple(Interval(**{**i, "kind": SegmentKind(i["kind"])})
                        for i in seg.get("intervals", ())),
        aborts=tuple(Abort(**{**a, "kind": AbortKind(a["kind"])}) for a in seg.get("aborts", ())),
        missing=tuple(seg.get("missing", ())))
    parameters = tuple(
        ParameterSet(p["source"], tuple(Parameter(**x) for x in p["parameters"]),
                     tuple(ParameterChange(**x) for x in p["changes"]))
        for p in doc.get("parameters", ()))
    return Trial(meta=meta, sources=sources, streams=tuple(streams), issues=issues,
                 segments=segments, parameters=parameters)
