"""One wide CSV per trial on one uniform time axis: ``DIR/<trial>.csv`` and
``DIR/<trial>.columns.csv`` (what each column is).

Time axis: ``t_s`` = k / rate for every integer k with the time inside the span of the trial's
numeric streams (default 100 Hz; multiples of the step, so a 100 Hz source on a 10 ms grid keeps
its values exactly). Every numeric column of every numeric stream (not ``markers``, which are
long format, and not ``events``, which are text: both are in the MCAP and Parquet exports) is
resampled onto it under the rule of :mod:`ductam_logs.export.resample`; no value -> empty cell.
Numbers are written by pyarrow in the shortest form that reads back to the same float64.

Column names: ``<body>/<kind>/<source>/<column>_<frame>_<unit>`` (frame and unit left out when
they do not apply), e.g. ``vehicle/position/mocap/x_W_m``, ``vehicle/attitude/fcu/qw_B2W``,
``vehicle/attitude/fcu/pitch_ZYX_rad``, ``vehicle/rpm/fcu/rpm5_rpm``. Frames: ``W`` world (z up),
``B`` body FLU, ``B2W`` quaternion body to world, ``ZYX`` Euler angles (roll, pitch, yaw),
``S`` the force sensor's axes. Units: ``m``, ``m_s`` (m/s), ``m_s2`` (m/s^2), ``rad``, ``rad_s``
(rad/s), ``rpm``, ``N``, ``Nm``; none = dimensionless.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
import numpy.typing as npt
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv

from ductam_logs.atomic import write_atomic
from ductam_logs.export.base import ExportFormat, FormatResult, safe_name, stream_keys
from ductam_logs.export.prepare import PreparedTrial
from ductam_logs.export.resample import interp_angle, interp_gapped, slerp_gapped
from ductam_logs.model.schema import COLUMNS, StreamKind
from ductam_logs.model.trial import Stream

__all__ = ["CsvColumn", "csv_columns", "time_axis", "write_csv"]

FloatArray = npt.NDArray[np.float64]

_UNITS: Mapping[str, str] = MappingProxyType({
    "m": "m", "m/s": "m_s", "m/s^2": "m_s2", "rad": "rad", "rad/s": "rad_s", "rpm": "rpm",
    "N": "N", "N m": "Nm", "": "", "s": "s"})
_SKIPPED = (StreamKind.MARKERS, StreamKind.EVENTS)
_QUAT = ("qw", "qx", "qy", "qz")
_ANGLES = ("roll", "pitch", "yaw")


def _frame(kind: StreamKind, column: str) -> str:
    if column in _QUAT:
        return "B2W"
    if column in _ANGLES:
        return "ZYX"
    if kind in (StreamKind.POSITION, StreamKind.REFERENCE):
        return "W"
    if kind in (StreamKind.ANGULAR_VELOCITY, StreamKind.ACCELERATION):
        return "B"
    if kind is StreamKind.ATTITUDE_REFERENCE:
        return "B"
    if kind is StreamKind.FORCE:
        return "S"
    return ""


@dataclass(frozen=True)
class CsvColumn:
    """One CSV column: its name, unit, frame token, the stream it comes from, its meaning."""

    name: str
    unit: str
    frame: str
    body: str
    kind: str
    source: str
    topic: str
    meaning: str


def csv_columns(stream: Stream, key: str) -> tuple[CsvColumn, ...]:
    """The CSV columns of one stream (``key`` from :func:`stream_keys`)."""
    out = []
    for col in COLUMNS[stream.kind][1:]:
        frame = _frame(stream.kind, col.name)
        suffix = "".join(f"_{p}" for p in (frame, _UNITS.get(col.unit, col.unit)) if p)
        name = f"{stream.body or 'trial'}/{stream.kind.value}/{key}/{col.name}{suffix}"
        name = name.replace(",", "_").replace('"', "_").replace("\n", "_")
        out.append(CsvColumn(name, col.unit, frame, stream.body, stream.kind.value,
                             stream.source, stream.topic, col.doc))
    return tuple(out)


def time_axis(streams: tuple[Stream, ...], rate_hz: float) -> FloatArray:
    """Times k / rate_hz (s) inside the span of ``streams``; empty without samples."""
    starts = [float(s.data["t"].iloc[0]) for s in streams if s.samples]
    ends = [float(s.data["t"].iloc[-1]) for s in streams if s.samples]
    if not starts:
        return np.zeros(0)
    k0 = int(np.ceil(min(starts) * rate_hz - 1e-9))
    k1 = int(np.floor(max(ends) * rate_hz + 1e-9))
    return np.arange(k0, k1 + 1, dtype=np.float64) / rate_hz


def _resampled(stream: Stream, grid: FloatArray, max_gap_s: float) -> list[FloatArray]:
    t = stream.data["t"].to_numpy(np.float64)
    names = [c.name for c in COLUMNS[stream.kind][1:]]
    values: dict[str, FloatArray] = {}
    if "qw" in names:
        q = slerp_gapped(grid, t, stream.data[list(_QUAT)].to_numpy(np.float64), max_gap_s)
        values.update({c: q[:, i] for i, c in enumerate(_QUAT)})
    for c in names:
        if c in values:
            continue
        v = stream.data[c].to_numpy(np.float64)
        values[c] = (interp_angle if c in _ANGLES else interp_gapped)(grid, t, v, max_gap_s)
    return [values[c] for c in names]


def write_csv(prepared: PreparedTrial, out_dir: Path, rate_hz: float,
              max_gap_s: float) -> FormatResult:
    """Write the wide CSV of one trial and its column list (see module doc)."""
    trial = prepared.trial
    streams = tuple(s for s in trial.streams if s.kind not in _SKIPPED and s.samples)
    grid = time_axis(streams, rate_hz)
    columns: list[CsvColumn] = [CsvColumn("t_s", "s", "", "", "", "", "",
                                          f"trial clock, uniform at {rate_hz:g} Hz")]
    data: list[FloatArray] = [grid]
    for stream, key in zip(streams, stream_keys(streams), strict=True):
        columns.extend(csv_columns(stream, key))
        data.extend(_resampled(stream, grid, max_gap_s))
    names = [c.name for c in columns]
    table = pa.table([pa.array(col, from_pandas=True) for col in data], names=names)
    base = safe_name(trial.meta.name)
    path = out_dir / f"{base}.csv"

    def write(tmp: Path) -> None:
        with tmp.open("wb") as fh:   # header unquoted (names hold no comma or quote)
            fh.write((",".join(names) + "\n").encode("utf-8"))
            pa_csv.write_csv(table, fh, pa_csv.WriteOptions(include_header=False))

    write_atomic(path, write)
    doc = pd.DataFrame([vars(c) for c in columns])
    doc_path = write_atomic(out_dir / f"{base}.columns.csv",
                            lambda tmp: doc.to_csv(tmp, index=False))
    warnings = []
    skipped = [s for s in trial.streams if s.kind in _SKIPPED and s.samples]
    if skipped:
        warnings.append(f"{trial.meta.name}: CSV: {len(skipped)} text/long-format stream(s) "
                        f"({', '.join(sorted({s.kind.value for s in skipped}))}) not in the "
                        "CSV (they are in the MCAP and Parquet exports)")
    if not streams:
        warnings.append(f"{trial.meta.name}: CSV: no numeric stream: header only")
    return FormatResult(ExportFormat.CSV, (path, doc_path), tuple(warnings))
