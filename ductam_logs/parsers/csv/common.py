"""Helpers shared by the CSV parsers (Vicon, Motive, force rigs).

The CSV parsers read their header lines themselves and hand each numeric block to
:func:`pandas.read_csv` (C engine) once, with the right delimiter and decimal mark. This module
holds the pieces they share: reading a text file safely (empty files and binary junk are
:class:`~ductam_logs.errors.ParseError`), cheap sniffing of the first lines, the numeric block
reader that turns garbage cells into NaN and reports where they were, and the gap / ordering
issue builders. Units: times in seconds, lengths converted to metres by :data:`LENGTH_TO_M`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import DataQualityIssue, IssueKind

__all__ = [
    "LENGTH_TO_M",
    "BinaryMagic",
    "Cell",
    "NumericBlock",
    "TextFile",
    "gap_issue",
    "head_text",
    "is_binary",
    "length_scale",
    "line_cells",
    "order_issue",
    "read_numeric_block",
    "read_text",
    "stable_order",
]

FloatArray = npt.NDArray[np.float64]

#: Magic numbers of binary formats we also read, so a ULog or MCAP named .csv is never CSV.
BinaryMagic: Final[tuple[bytes, ...]] = (
    b"ULog\x01\x12\x35",   # PX4 ULog
    b"\x89MCAP",           # MCAP
    b"#ROSBAG",            # ROS 1 bag
    b"SQLite format 3\x00",
    b"PAR1",               # parquet
    b"PK\x03\x04",         # zip / xlsx
    b"\x1f\x8b",           # gzip
)

#: Length units (lower case, as in Vicon units rows and Motive's ``Length Units``) to metres.
LENGTH_TO_M: Final = {
    "mm": 1e-3, "millimeters": 1e-3, "millimetres": 1e-3, "millimeter": 1e-3,
    "cm": 1e-2, "centimeters": 1e-2, "centimetres": 1e-2, "centimeter": 1e-2,
    "m": 1.0, "meters": 1.0, "metres": 1.0, "meter": 1.0,
}

#: Spellings of "not a number" seen in Windows exports (MSVC runtime) besides pandas' defaults.
_EXTRA_NA: Final = ["1.#QNAN", "-1.#QNAN", "1.#IND", "-1.#IND", "nan(ind)", "-nan(ind)"]

_SNIFF_BYTES: Final = 4096
#: Largest CSV file read (MiB) unless ``DUCTAM_MAX_CSV_MB`` says otherwise. A CSV is read
#: whole: peak memory is about 9 times the file (bytes, text, parsed block), so this bounds a
#: CSV read to about 4.5 GiB (docs/bounds.md).
MAX_CSV_MB: Final = 512


def is_binary(head: bytes) -> bool:
    """True when ``head`` (the first bytes of a file) is not CSV text."""
    if any(head.startswith(m) for m in BinaryMagic):
        return True
    if b"\x00" in head:
        return True
    sample = head[:1024]
    # control bytes other than tab / CR / LF / form feed are never in an export
    bad = sum(1 for b in sample if b < 32 and b not in (9, 10, 12, 13))
    return bad > 0


def _utf16(raw: bytes) -> str | None:
    """The text of a UTF-16 file with a byte-order mark (Excel "Unicode text"), else None."""
    if not raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return None
    text = raw[: len(raw) // 2 * 2].decode("utf-16", errors="replace")
    return None if "\x00" in text else text


def _decode(raw: bytes) -> str:
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        # Windows exports (Vicon, Tyto) may be in the ANSI code page; latin-1 never fails
        return raw.decode("cp1252", errors="replace")


def head_text(path: Path, size: int = _SNIFF_BYTES) -> str | None:
    """The first ``size`` bytes of ``path`` as text, or None for binary / unreadable files.

    Never raises (for :meth:`Parser.sniff`). A multi-byte character cut at the end is dropped.
    """
    try:
        if not path.is_file():
            return None
        with path.open("rb") as fh:
            head = fh.read(size)
    except OSError:
        return None
    wide = _utf16(head)
    if wide is not None:
        return wide
    if not head or is_binary(head):
        return None
    if head.startswith(b"\xef\xbb\xbf"):
        head = head[3:]
    try:
        return head.decode("utf-8")
    except UnicodeDecodeError as err:
        if err.start >= len(head) - 3:
            return head[: err.start].decode("utf-8", errors="replace")
        return head.decode("cp1252", errors="replace")


@dataclass(frozen=True)
class TextFile:
    """A CSV file read once: its text (BOM removed), size in bytes and sha256 of the bytes."""

    text: str
    size_bytes: int
    sha256: str


def read_text(path: Path, what: str) -> TextFile:
    """The whole file as text, with its size and digest (the file is read only once).

    Raises:
        ParseError: missing, unreadable, empty, only whitespace, or binary (naming ``what``,
            the format the caller expected).
    """
    limit = max_csv_bytes()
    try:
        size = path.stat().st_size
        if size > limit:
            raise ParseError(path, f"{what} file is {size / 2**20:.0f} MiB, above the "
                             f"{limit / 2**20:.0f} MiB limit for text logs (read whole: about "
                             "9x its size in memory); set DUCTAM_MAX_CSV_MB to raise it")
        raw = path.read_bytes()
    except OSError as err:
        raise ParseError(path, f"cannot read file: {err.strerror or err}") from err
    if not raw.strip():
        raise ParseError(path, "file is empty")
    wide = _utf16(raw)
    if wide is not None:
        if not wide.strip():
            raise ParseError(path, "file is empty")
        return TextFile(wide, len(raw), hashlib.sha256(raw).hexdigest())
    if is_binary(raw[:_SNIFF_BYTES]):
        raise ParseError(path, f"binary data, not a {what} text file")
    return TextFile(_decode(raw), len(raw), hashlib.sha256(raw).hexdigest())


def max_csv_bytes() -> int:
    """The CSV size limit in bytes: ``DUCTAM_MAX_CSV_MB`` (MiB) when set, else MAX_CSV_MB."""
    text = os.environ.get("DUCTAM_MAX_CSV_MB", "")
    try:
        mb = float(text) if text else float(MAX_CSV_MB)
    except ValueError:
        mb = float(MAX_CSV_MB)
    return int(max(mb, 0.0) * 2**20)


def line_cells(line: str, sep: str = ",") -> list[str]:
    """Cells of one header line (quotes honoured, surrounding spaces and CR stripped)."""
    line = line.rstrip("\r\n")
    if '"' not in line:
        return [c.strip() for c in line.split(sep)]
    return [c.strip() for c in next(csv.reader([line], delimiter=sep))]


@dataclass(frozen=True)
class Cell:
    """One unreadable cell: 1-based file line, 0-based column index, its text."""

    line: int
    column: int
    text: str


@dataclass(frozen=True)
class NumericBlock:
    """A numeric data block: values (rows, columns) float64, NaN for empty or bad cells.

    Attributes:
        values: the cells as float64; empty cells, ``NaN`` spellings and garbage are NaN.
        garbage: cells that were not empty and not a number (set to NaN).
        extra_cells: non-empty cells beyond the expected width (padding is not counted).
        short_last_row: the last row has fewer cells than expected (a truncated file).
    """

    values: FloatArray
    garbage: tuple[Cell, ...]
    extra_cells: int
    short_last_row: bool


def _line_width(line: str, sep: str) -> int:
    return line.count(sep) + 1


def read_numeric_block(
    path: Path, text: str, width: int, first_line: int, sep: str = ",", decimal: str = ".",
    only: Sequence[int] | None = None,
) -> NumericBlock:
    """Parse ``text`` (data rows only) into a ``(rows, width)`` float array with pandas.

    Args:
        path: the file (for error messages).
        text: the data rows.
        width: expected number of cells per row (the column header's width).
        first_line: 1-based line number of the first row in the file (for messages).
        sep / decimal: delimiter and decimal mark.
        only: if given, only these columns are converted (and checked for garbage); the
            others are NaN.

    Rows with more cells than ``width`` (comma padding) are read in a second, slower pass;
    non-empty cells beyond ``width`` are counted in :attr:`NumericBlock.extra_cells`.
    """
    end = len(text)
    while end and text[end - 1].isspace():  # trailing blank lines (no copy of the text)
        end -= 1
    if not end:
        return NumericBlock(np.zeros((0, width)), (), 0, False)
    raw = text.encode("utf-8")  # the C parser reads bytes faster than a StringIO
    # pandas turns extra leading cells of the first row into an index: size names by it
    newline = text.find("\n")
    n_wide = max(width, _line_width(text if newline < 0 else text[:newline], sep))
    try:
        frame = _read_csv(raw, n_wide, sep, decimal)
    except pd.errors.ParserError:
        n_wide = max(_line_width(ln, sep) for ln in text.splitlines())
        try:
            frame = _read_csv(raw, n_wide, sep, decimal)
        except (pd.errors.ParserError, ValueError) as err:
            raise ParseError(path, f"data rows from line {first_line} unreadable: "
                                   f"{_one_line(err)}") from err
    except ValueError as err:
        raise ParseError(path, f"data rows from line {first_line} unreadable: "
                               f"{_one_line(err)}") from err
    extra = 0
    if n_wide > width:
        extra = int(frame.iloc[:, width:].notna().to_numpy().sum())
        frame = frame.iloc[:, :width]
    cols = list(range(width)) if only is None else sorted(set(only))
    garbage: list[Cell] = []
    if only is None and all(dt.kind in "fiub" for dt in frame.dtypes):
        values = frame.to_numpy(dtype=np.float64, na_value=np.nan)
    else:
        values = np.full((len(frame), width), np.nan, dtype=np.float64)
        for j in cols:
            values[:, j] = _column_values(frame.iloc[:, j], j, first_line, decimal, garbage)
    # blank lines inside the block are not samples
    blank = np.isnan(values if only is None else values[:, cols]).all(axis=1)
    if blank.any():
        values = values[~blank]
    last = text[text.rfind("\n", 0, end) + 1:end]
    short = bool(last.strip()) and _line_width(last, sep) < width
    return NumericBlock(values, tuple(garbage), extra, short)


def _one_line(err: Exception) -> str:
    text = " ".join(str(err).split())
    return text[:200]


def _read_csv(raw: bytes, n_cols: int, sep: str, decimal: str) -> pd.DataFrame:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pd.errors.DtypeWarning)
        return pd.read_csv(io.BytesIO(raw), sep=sep, decimal=decimal, header=None,
                           names=list(range(n_cols)), engine="c", na_values=_EXTRA_NA,
                           skip_blank_lines=False)


def _column_values(col: pd.Series, j: int, first_line: int, decimal: str,
                   garbage: list[Cell]) -> FloatArray:
    """One column as float64; cells that are not numbers are NaN and appended to garbage."""
    if col.dtype.kind in "fiub":
        return col.to_numpy(dtype=np.float64, na_value=np.nan)
    text_col = col.astype("string").str.strip()
    if decimal != ".":
        text_col = text_col.str.replace(decimal, ".", regex=False)
    num = pd.to_numeric(text_col, errors="coerce")
    bad = (num.isna() & text_col.notna() & (text_col != "")).to_numpy(dtype=bool)
    for i in np.flatnonzero(bad):
        garbage.append(Cell(first_line + int(i), j, str(col.iloc[i])))
    return np.asarray(num.to_numpy(dtype=np.float64, na_value=np.nan), dtype=np.float64)


def length_scale(unit: str) -> float | None:
    """Metres per ``unit`` (``mm``, ``cm``, ``m`` or spelled out), None if unknown."""
    return LENGTH_TO_M.get(unit.strip().lower())


def gap_issue(
    source: str, stream: str, what: str, t: FloatArray, missing: npt.NDArray[np.bool_],
    cells: int | None = None,
) -> DataQualityIssue | None:
    """A GAP issue for the samples of ``what`` flagged ``missing``, or None if there are none.

    ``count`` is the number of samples (frames) missing; ``cells`` (empty cells) goes into the
    message when given. ``t_start_s`` is the first missing time, ``duration_s`` the span from
    the first to the last missing sample.
    """
    n = int(np.count_nonzero(missing))
    if n == 0:
        return None
    tm = t[missing]
    runs = int(np.count_nonzero(np.diff(np.concatenate(([0], missing.astype(np.int8)))) == 1))
    cell_txt = f" ({cells} empty cells)" if cells is not None else ""
    return DataQualityIssue(
        IssueKind.GAP, source,
        f"{what}: {n} of {missing.size} samples missing{cell_txt} in {runs} gap(s)",
        stream=stream, count=n, t_start_s=float(tm[0]), duration_s=float(tm[-1] - tm[0]),
    )


def order_issue(source: str, stream: str, key: FloatArray, what: str) -> DataQualityIssue | None:
    """A NON_MONOTONIC issue when ``key`` (frame numbers or times) goes backwards or repeats."""
    if key.size < 2:
        return None
    d = np.diff(key)
    back = int(np.count_nonzero(d < 0))
    dup = int(np.count_nonzero(d == 0))
    if back == 0 and dup == 0:
        return None
    parts = []
    if back:
        parts.append(f"goes backwards {back} time(s)")
    if dup:
        parts.append(f"repeats {dup} time(s)")
    note = "rows sorted by it (stable)" if back else "rows kept"
    return DataQualityIssue(IssueKind.NON_MONOTONIC, source,
                            f"{what} {' and '.join(parts)}; {note}", stream=stream,
                            count=back + dup)


def stable_order(keys: Sequence[FloatArray]) -> npt.NDArray[np.intp] | None:
    """Row order sorting by ``keys`` (last key primary, like :func:`numpy.lexsort`), or None
    when the rows are already in order."""
    primary = keys[-1]
    if primary.size < 2:
        return None
    d = np.diff(primary)
    if np.all(d > 0):
        return None
    if np.all(d >= 0) and len(keys) == 1:
        return None
    order = np.lexsort(tuple(keys))
    if np.array_equal(order, np.arange(primary.size)):
        return None
    return order

