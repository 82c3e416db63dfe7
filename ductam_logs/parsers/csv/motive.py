"""OptiTrack Motive CSV exports (format 1.2x: 1.21, 1.22, 1.23 and later) to trial streams.

File layout:

1. ``Format Version,1.21,Take Name,...`` key/value pairs: ``Capture Frame Rate``,
   ``Export Frame Rate`` (the rate of the rows, preferred), ``Rotation Type`` (``Quaternion``
   or an Euler order ``XYZ``/``ZYX``/...), ``Length Units`` (``Meters``, ``Centimeters``,
   ``Millimeters``), ``Coordinate Space`` (``Global``/``Local``); values may be empty (1.23's
   ``Take Notes``);
2. a blank line;
3. header rows, one cell per column: ``Type`` (``Rigid Body``, ``Rigid Body Marker``,
   ``Marker``, ``Bone``, ``Bone Marker``...), ``Name``, ``ID``, optionally ``Parent``, then the
   component row (``Rotation``, ``Position``, ``Marker Quality``, ``Mean Marker Error``...).
   Format 1.21 leaves the first two cells empty; 1.23 labels the rows in the second cell
   (``,Type,Rigid Body,...``); the component row is unlabelled in both. Rows are recognised by
   their label when present, else by position (Type, Name, ID, [Parent], component);
4. ``Frame,Time,X,Y,Z,W,...`` (1.23: ``Frame,Time (Seconds),...``), then the data rows.

Streams (``topic`` = the Motive type):

* ``Rigid Body`` and ``Bone`` -> ``position`` and ``attitude`` per body. Quaternions are
  written X,Y,Z,W and become our (w, x, y, z). Euler rotation types are read as intrinsic
  rotations in the named order, in degrees (Motive does not document the convention in the
  file; an OTHER issue says so). Quality columns (marker quality, mean error) are skipped and
  listed in ``SourceInfo.details``.
* ``Marker`` (``Owner:Marker`` -> body ``Owner``, marker ``Marker``; ``Unlabeled:108`` and
  names without an owner -> body ``unlabeled``) -> one ``markers`` stream per body (topic
  ``Marker``); ``Rigid Body Marker`` / ``Bone Marker`` (the solver's expected marker positions,
  ``Rigid Body 1_1``) -> a ``markers`` stream of the owning body (from the ``Parent`` row, or
  the longest pose-body name the marker name starts with), marker names as in the file.
* Other types are skipped with an OTHER issue.

Body names: as in the file, through ``options.bodies``; a file with exactly one pose body maps
it to ``"vehicle"`` unless ``options.bodies`` names it or maps another name to ``"vehicle"``.

Frames, units, clock: Motive's world (and rigid-body axes) are Y up, so the default convention
is :attr:`FrameConvention.Y_UP` (``options.frame`` overrides); lengths go to metres from
``Length Units`` (absent: metres, with a UNITS issue). The time column is the source clock
(``source_clock = "motive_seconds"``; frame / rate when a time cell is empty); the offset is
``options.clock_offset_s`` or minus the first time. Gaps (empty cells) are NaN and reported
per body and marker; garbage cells, backwards frames and a truncated last row as for Vicon.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Final

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import (
    FrameConvention,
    conversion_for,
    normalize_quat,
)
from ductam_logs.model.trial import (
    Clock,
    DataQualityIssue,
    IssueKind,
    SourceData,
    SourceInfo,
)
from ductam_logs.parsers.base import ParseOptions, source_id_for
from ductam_logs.parsers.csv.common import (
    head_text,
    length_scale,
    line_cells,
    order_issue,
    stable_order,
)
from ductam_logs.parsers.csv.mocap import (
    BodyNaming,
    MocapBuild,
    sole_pose_body,
    sole_vehicle_fact,
    unlabeled_body,
)
from ductam_logs.parsers.csv.stream import (
    CHUNK_BYTES,
    CsvFile,
    LineReader,
    NumericBlock,
    open_csv,
    read_block,
)

__all__ = ["MotiveCsvParser"]

FloatArray = npt.NDArray[np.float64]

_POSE_TYPES: Final = ("Rigid Body", "Bone")
_MARKER_TYPES: Final = ("Marker",)
_OWNED_MARKER_TYPES: Final = ("Rigid Body Marker", "Bone Marker")
_ROW_LABELS: Final = ("Type", "Name", "ID", "Parent")
_EULER_ORDERS: Final = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_CLOCK: Final = "motive_seconds"
_MAX_HEADER_ROWS: Final = 12


@dataclass(frozen=True)
class _Column:
    index: int
    type: str
    name: str
    parent: str
    component: str
    axis: str


@dataclass(frozen=True)
class _Rows:
    """The data rows: trial times ``t`` (s) and the cell values (rows x columns)."""

    t: FloatArray
    values: FloatArray


def _metadata(line: str, sep: str) -> dict[str, str]:
    cells = line_cells(line, sep)
    return {cells[i]: cells[i + 1] for i in range(0, len(cells) - 1, 2) if cells[i]}


def _header_lines(reader: LineReader, sep: str) -> tuple[list[list[str]], list[str] | None]:
    """The header rows' cells up to the ``Frame`` row, and that row's cells (None if it is not
    within :data:`_MAX_HEADER_ROWS` rows); the reader is left at the first data row."""
    rows: list[list[str]] = []
    while len(rows) <= _MAX_HEADER_ROWS:
        line = reader.text_line()
        if line is None:
            break
        raw = line.rstrip("\r")
        if not raw.strip(" ,;\t"):
            continue
        cells = line_cells(raw, sep)
        if cells[0] == "Frame":
            return rows, cells
        rows.append(cells)
    return rows, None


def _header_rows(path: Path, rows: list[list[str]]) -> dict[str, list[str]]:
    """Type / Name / ID / Parent / component rows by label (1.23) or position (1.21)."""
    named: dict[str, list[str]] = {}
    unlabelled: list[list[str]] = []
    for cells in rows:
        label = next((c for c in cells[:2] if c), "")
        if label in _ROW_LABELS and not (cells[0] and cells[1]):
            named[label] = cells
        else:
            unlabelled.append(cells)
    if unlabelled:
        named["component"] = unlabelled.pop()
    for label in _ROW_LABELS:
        if label not in named and unlabelled:
            named[label] = unlabelled.pop(0)
    for needed in ("Type", "Name", "component"):
        if needed not in named:
            raise ParseError(path, f"Motive header has no {needed} row (found {len(rows)} "
                                   "header rows before 'Frame')")
    return named


def _cell(row: list[str] | None, i: int) -> str:
    return row[i] if row is not None and i < len(row) else ""


def _owner(col: _Column, pose_names: list[str]) -> str:
    if col.parent:
        return col.parent
    for name in sorted(pose_names, key=len, reverse=True):
        if col.name.startswith(name + "_") or col.name.startswith(name + ":"):
            return name
    return col.name.rsplit("_", 1)[0] if "_" in col.name else col.name


class MotiveCsvParser:
    """OptiTrack Motive CSV export (format 1.21, 1.23+); see the module docstring."""

    name = "motive-csv"
    description = "OptiTrack Motive CSV export (format 1.21, 1.23+)"
    suffixes: tuple[str, ...] = (".csv",)

    def __init__(self, chunk_bytes: int = CHUNK_BYTES) -> None:
        #: bytes of data rows parsed at a time (the result does not depend on it)
        self.chunk_bytes = chunk_bytes

    def sniff(self, path: Path) -> bool:
        """True when the first line starts with ``Format Version``."""
        head = head_text(path, 1024)
        return head is not None and head.lstrip('"').startswith("Format Version")

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        """Read rigid bodies, bones and markers; see the module docstring."""
        source = source_id_for(path, options)
        file = open_csv(path, "Motive CSV")
        with LineReader(file) as reader:
            first_line = reader.text_line() or ""
            if not first_line.lstrip('"').startswith("Format Version"):
                raise ParseError(path, "line 1 does not start with 'Format Version': not a "
                                       "Motive CSV export")
            sep = ";" if first_line.count(";") > first_line.count(",") else ","
            meta = _metadata(first_line, sep)
            version = meta.get("Format Version", "")
            try:
                ver = tuple(int(p) for p in version.split(".")[:2])
            except ValueError as err:
                raise ParseError(path, f"Format Version {version!r} is not a version "
                                       "number") from err
            if ver < (1, 2):
                raise ParseError(path, f"Motive CSV format version {version} is not supported "
                                       "(1.2 and later)")
            rows, labels = _header_lines(reader, sep)
            if labels is None:
                raise ParseError(path, "no 'Frame,Time,...' row within the first "
                                       f"{_MAX_HEADER_ROWS} header rows")
            header = _header_rows(path, rows)
            decimal = "," if sep == ";" and "," in reader.peek(512) else "."
            block = read_block(reader, len(labels), sep, decimal, chunk_bytes=self.chunk_bytes)
        return self._build(path, options, source, meta, header, labels, block, sep, file)

    def _build(self, path: Path, options: ParseOptions, source: str, meta: dict[str, str],
               header: dict[str, list[str]], labels: list[str], block: NumericBlock,
               sep: str, file: CsvFile) -> SourceData:
        issues: list[DataQualityIssue] = []
        values = block.values
        rate = _rate(meta)
        if block.garbage:
            shown = ", ".join(f"line {g.line} column {g.column + 1} {g.text[:20]!r}"
                              for g in block.garbage[:5])
            more = f" and {len(block.garbage) - 5} more" if len(block.garbage) > 5 else ""
            issues.append(DataQualityIssue(
                IssueKind.CORRUPTION, source,
                f"{len(block.garbage)} unreadable cell(s) set to NaN: {shown}{more}",
                count=len(block.garbage)))
        if block.short_last_row:
            issues.append(DataQualityIssue(
                IssueKind.TRUNCATED, source,
                "the last row is cut short (file truncated); its missing cells are NaN", count=1))
        if block.extra_cells:
            issues.append(DataQualityIssue(
                IssueKind.OTHER, source,
                f"{block.extra_cells} cell(s) beyond the {len(labels)} labelled columns ignored",
                count=block.extra_cells))
        frame = values[:, 0].copy()
        has_time = len(labels) > 1 and labels[1].lower().startswith("time")
        t_src = values[:, 1].copy() if has_time else np.full(len(frame), np.nan)
        no_time = ~np.isfinite(t_src)
        if no_time.any() and rate is not None:
            t_src[no_time] = frame[no_time] / rate
        bad = ~np.isfinite(t_src)
        if bad.any():
            issues.append(DataQualityIssue(
                IssueKind.SAMPLES_LOST, source,
                f"{int(bad.sum())} row(s) without a time or frame number dropped",
                count=int(bad.sum())))
            keep = ~bad
            values, frame, t_src = values[keep], frame[keep], t_src[keep]
        key = np.where(np.isfinite(frame), frame, t_src * (rate or 1.0))
        ordered = order_issue(source, "Frame", key, "frame number")
        if ordered is not None:
            issues.append(ordered)
        order = stable_order([key])
        if order is not None:
            values, frame, t_src = values[order], frame[order], t_src[order]
        if options.clock_offset_s is not None:
            offset = options.clock_offset_s
        else:
            offset = 0.0 - float(t_src[0]) if t_src.size else 0.0
        clock = Clock(_CLOCK, offset)
        conv = conversion_for(options.frame if options.frame is not None
                              else FrameConvention.Y_UP)
        b = MocapBuild(source, conv, clock, issues=issues)
        rows = _Rows(t_src + offset, values)
        units = meta.get("Length Units", "")
        scale = length_scale(units)
        if scale is None:
            scale = 1.0
            b.issues.append(DataQualityIssue(
                IssueKind.UNITS, source,
                f"Length Units {units!r} unknown or absent; metres assumed"))
        if meta.get("Coordinate Space", "Global").lower() not in ("global", ""):
            b.issues.append(DataQualityIssue(
                IssueKind.OTHER, source,
                f"Coordinate Space {meta['Coordinate Space']!r}: poses are relative to their "
                "parents, not the world; read as if global"))
        columns = [
            _Column(i, _cell(header.get("Type"), i), _cell(header.get("Name"), i),
                    _cell(header.get("Parent"), i), _cell(header.get("component"), i),
                    labels[i] if i < len(labels) else "")
            for i in range(2, len(labels))
        ]
        skipped = self._streams(b, rows, columns, meta, scale, options)
        if values.shape[0] == 0:
            b.issues.append(DataQualityIssue(IssueKind.NO_DATA, source, "no data rows"))
        details = {
            "format_version": meta.get("Format Version", ""),
            "rate_hz": f"{rate:g}" if rate is not None else "",
            "rotation_type": meta.get("Rotation Type", ""),
            "length_units": units,
            "coordinate_space": meta.get("Coordinate Space", ""),
            "frames": (f"{int(np.nanmin(frame))}-{int(np.nanmax(frame))} ({len(frame)} rows)"
                       if np.isfinite(frame).any() else f"{len(frame)} rows"),
            "skipped_columns": skipped,
            "delimiter": sep,
            "frame": str(conv.convention),
        }
        if b.vehicle_choice:
            details["vehicle_choice"] = b.vehicle_choice
        info = SourceInfo(id=source, path=str(path), format=self.name, role=options.role,
                          size_bytes=file.size_bytes, sha256=file.sha256, clock=clock,
                          details=MappingProxyType(details))
        streams = tuple(replace(st, nominal_rate_hz=rate) for st in b.streams)
        return SourceData(info, streams, tuple(b.issues))

    @staticmethod
    def _streams(b: MocapBuild, rows: _Rows, columns: list[_Column], meta: dict[str, str],
                 scale: float, options: ParseOptions) -> str:
        """Add all streams; returns a summary of the skipped (quality) columns."""
        pose: dict[str, list[_Column]] = {}
        markers: dict[tuple[str, str], dict[str, list[_Column]]] = {}
        skipped: dict[str, int] = {}
        other: dict[str, int] = {}
        pose_names = list(dict.fromkeys(c.name for c in columns if c.type in _POSE_TYPES))
        for c in columns:
            if c.component not in ("Position", "Rotation") or not c.axis:
                if c.type or c.axis or c.component:
                    label = c.component or c.axis or "unlabelled"
                    skipped[label] = skipped.get(label, 0) + 1
                continue
            if options.topics and not ({c.type, c.name, c.parent} & set(options.topics)):
                continue
            if c.type in _POSE_TYPES:
                pose.setdefault(c.name, []).append(c)
            elif c.type in _MARKER_TYPES and c.component == "Position":
                owner, _, mk = c.name.partition(":")
                if not mk or owner.lower() == "unlabeled":  # no owner in the name
                    owner, mk = "", c.name
                markers.setdefault(("Marker", owner), {}).setdefault(mk, []).append(c)
            elif c.type in _OWNED_MARKER_TYPES and c.component == "Position":
                owner = _owner(c, pose_names)
                markers.setdefault((c.type, owner), {}).setdefault(c.name, []).append(c)
            else:
                other[c.type or "untyped"] = other.get(c.type or "untyped", 0) + 1
        auto = pose_names[0] if sole_pose_body(pose_names, pose_names, options.bodies) else None
        naming = BodyNaming(dict(options.bodies), auto)
        if auto is not None:
            b.vehicle_choice = sole_vehicle_fact(auto, "rigid body")
        rot_type = meta.get("Rotation Type", "Quaternion")
        for name, cols in pose.items():
            _pose_stream(b, rows, name, naming.name(name), cols, scale, rot_type)
        for (typ, owner), by_marker in markers.items():
            _markers_stream(b, rows, typ, naming.name(owner) if owner else
                            unlabeled_body(options.bodies), by_marker, scale)
        if other:
            n = sum(other.values())
            b.issues.append(DataQualityIssue(
                IssueKind.OTHER, b.source,
                f"{n} column(s) of types not read skipped: "
                + ", ".join(f"{k} ({v})" for k, v in other.items()), count=n))
        return ", ".join(f"{k}={v}" for k, v in skipped.items())


def _rate(meta: dict[str, str]) -> float | None:
    for key in ("Export Frame Rate", "Capture Frame Rate"):
        try:
            rate = float(meta.get(key, ""))
        except ValueError:
            continue
        if np.isfinite(rate) and rate > 0:
            return rate
    return None


def _pick(cols: list[_Column], component: str, axes: str) -> list[int] | None:
    found = {c.axis.upper(): c.index for c in cols if c.component == component}
    if all(a in found for a in axes):
        return [found[a] for a in axes]
    return None


def _pose_stream(b: MocapBuild, rows: _Rows, raw: str, body: str, cols: list[_Column],
                 scale: float, rot_type: str) -> None:
    v = rows.values
    pos_idx = _pick(cols, "Position", "XYZ")
    xyz = v[:, pos_idx] * scale if pos_idx is not None else None
    q = _quaternions(b, v, raw, cols, rot_type)
    idx = [c.index for c in cols]
    b.add_pose(body, cols[0].type, rows.t, xyz, q, label=f"{cols[0].type} {raw!r}",
               cells=int(np.count_nonzero(~np.isfinite(v[:, idx]))))


def _quaternions(b: MocapBuild, v: FloatArray, raw: str, cols: list[_Column],
                 rot_type: str) -> FloatArray | None:
    quat_idx = _pick(cols, "Rotation", "XYZW")
    if quat_idx is not None:
        xyzw = v[:, quat_idx]
        return normalize_quat(xyzw[:, [3, 0, 1, 2]])
    eul_idx = _pick(cols, "Rotation", "XYZ")
    if eul_idx is None:
        return None
    order = rot_type.strip().upper()
    if order not in _EULER_ORDERS:
        b.issues.append(DataQualityIssue(
            IssueKind.OTHER, b.source,
            f"Rotation Type {rot_type!r} of {raw!r} not understood; attitude skipped",
            stream=f"attitude/{raw}"))
        return None
    angles = {a: v[:, i] for a, i in zip("XYZ", eul_idx, strict=True)}
    ordered = np.radians(np.stack([angles[a] for a in order], axis=1))
    out = np.full((len(v), 4), np.nan)
    ok = np.all(np.isfinite(ordered), axis=1)
    if ok.any():
        # here, not at the top: the Euler exports only need scipy.spatial (about 0.4 s of CPU
        # to import); a campaign's parent imports this module before forking its workers
        from scipy.spatial.transform import Rotation

        out[ok] = Rotation.from_euler(order, ordered[ok]).as_quat(scalar_first=True)
    b.issues.append(DataQualityIssue(
        IssueKind.OTHER, b.source,
        f"Rotation Type {order}: {raw!r} Euler angles read as intrinsic {order} rotations in "
        "degrees (the file does not state the convention); check against a known pose",
        stream=f"attitude/{raw}"))
    return out


def _markers_stream(b: MocapBuild, rows: _Rows, typ: str, body: str,
                    by_marker: dict[str, list[_Column]], scale: float) -> None:
    names: list[str] = []
    idx: list[int] = []
    for mk, cols in by_marker.items():
        pick = _pick(cols, "Position", "XYZ")
        if pick is None:
            continue
        names.append(mk)
        idx += pick
    if not names:
        return
    n, m = len(rows.t), len(names)
    xyz = (rows.values[:, idx] * scale).reshape(n, m, 3)
    b.add_markers(body, typ, rows.t, names, xyz, label=typ)
