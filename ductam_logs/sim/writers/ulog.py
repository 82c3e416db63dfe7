"""A small PX4 ULog writer, written from PX4's "ULog File Format" specification.

pyulog can only re-serialise a log it has parsed; this module builds one from scratch. What it
writes (all little-endian, unaligned):

* the 16-byte header: magic ``ULog\\x01\\x12\\x35``, version 1, uint64 start time (us);
* a flag-bits message ``B`` (no compat / incompat flags, no appended data);
* one format message ``F`` per (nested) type: ``name:type field;type[n] field;...`` with
  ``uint64_t timestamp`` first in every logged topic;
* info ``I`` (``char[n] sys_name`` = value, or ``int32_t`` values) and parameter ``P`` messages
  (``int32_t`` or ``float``);
* one add-logged message ``A`` (multi_id, msg_id, name) per logged topic instance;
* data ``D`` (msg_id + packed payload), logged strings ``L`` (level char, uint64 timestamp,
  text) and dropouts ``O`` (uint16 ms), merged in time order.

As PX4's logger does, a topic's trailing ``_padding`` field is not written in data messages
(readers accept both). Every message is at most 65535 bytes long.

Two ways in:

* :func:`write_ulog` / :func:`ulog_bytes` take a :class:`ULogLog` whose topics are numpy
  structured arrays matching their :class:`ULogFormat` (``ULogFormat.dtype``);
* :func:`write_ulog_topics` (for test fixtures) takes ``(topic name, structured array or
  DataFrame)`` pairs and derives the formats itself, see its docstring.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from types import MappingProxyType

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import ReportError
from ductam_logs.sim.writers._files import write_bytes_atomic

__all__ = [
    "ULOG_MAGIC",
    "LogLevel",
    "ULogDropout",
    "ULogField",
    "ULogFormat",
    "ULogLog",
    "ULogMessage",
    "ULogTopic",
    "format_from_dtype",
    "padded_format",
    "structured_from_frame",
    "ulog_bytes",
    "write_ulog",
    "write_ulog_topics",
]

#: File magic (7 bytes) and format version (1 byte) of the header.
ULOG_MAGIC = b"ULog\x01\x12\x35"
_VERSION = 1
_MAX_MSG = 0xFFFF

#: ULog scalar type name -> (numpy dtype, size in bytes).
_TYPES: Mapping[str, tuple[str, int]] = MappingProxyType({
    "int8_t": ("i1", 1), "uint8_t": ("u1", 1), "int16_t": ("<i2", 2), "uint16_t": ("<u2", 2),
    "int32_t": ("<i4", 4), "uint32_t": ("<u4", 4), "int64_t": ("<i8", 8), "uint64_t": ("<u8", 8),
    "float": ("<f4", 4), "double": ("<f8", 8), "bool": ("?", 1), "char": ("S1", 1),
})
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class LogLevel(IntEnum):
    """Levels of logged strings: the ASCII digit PX4 writes (``'0'`` emergency ... ``'7'``)."""

    EMERGENCY = ord("0")
    ALERT = ord("1")
    CRITICAL = ord("2")
    ERROR = ord("3")
    WARNING = ord("4")
    NOTICE = ord("5")
    INFO = ord("6")
    DEBUG = ord("7")

    @classmethod
    def from_name(cls, name: str) -> LogLevel:
        """``"debug" | "info" | "notice" | "warning" | "error" | ...`` (case-insensitive)."""
        key = name.strip().upper()
        aliases = {"WARN": "WARNING", "ERR": "ERROR", "CRIT": "CRITICAL", "EMERG": "EMERGENCY"}
        key = aliases.get(key, key)
        try:
            return cls[key]
        except KeyError as err:
            valid = ", ".join(m.name.lower() for m in cls)
            raise ReportError("log level", f"{name!r} is not one of: {valid}") from err


@dataclass(frozen=True)
class ULogField:
    """One field of a format: ULog type name (scalar or a nested format's name), field name,
    and array length (0 = scalar)."""

    type_name: str
    name: str
    array_size: int = 0

    def text(self) -> str:
        arr = f"[{self.array_size}]" if self.array_size else ""
        return f"{self.type_name}{arr} {self.name}"


@dataclass(frozen=True)
class ULogFormat:
    """A (possibly nested) message type: ``name`` and its fields in order."""

    name: str
    fields: tuple[ULogField, ...]

    def text(self) -> str:
        """The body of the ``F`` message: ``name:type field;...;``."""
        return self.name + ":" + "".join(f.text() + ";" for f in self.fields)

    def dtype(self, formats: Mapping[str, ULogFormat] | None = None) -> np.dtype[np.void]:
        """The packed little-endian numpy dtype of one message (nested types from ``formats``).

        Raises:
            ReportError: a field's type is neither a ULog scalar nor a format in ``formats``.
        """
        items: list[tuple[str, object] | tuple[str, object, tuple[int, ...]]] = []
        for f in self.fields:
            base: object
            if f.type_name in _TYPES:
                base = _TYPES[f.type_name][0]
            elif formats is not None and f.type_name in formats:
                base = formats[f.type_name].dtype(formats)
            else:
                raise ReportError(f"ulog format {self.name}",
                                  f"field {f.name!r} has unknown type {f.type_name!r}")
            if f.type_name == "char" and f.array_size:
                items.append((f.name, f"S{f.array_size}"))
            elif f.array_size:
                items.append((f.name, base, (f.array_size,)))
            else:
                items.append((f.name, base))
        return np.dtype(items)

    @property
    def trailing_padding(self) -> int:
        """Bytes of a final ``_padding*`` scalar-byte field (not written in data messages)."""
        if self.fields and self.fields[-1].name.startswith("_padding") \
                and self.fields[-1].type_name == "uint8_t":
            return max(self.fields[-1].array_size, 1)
        return 0


def padded_format(name: str, fields: Sequence[ULogField],
                  formats: Mapping[str, ULogFormat] | None = None) -> ULogFormat:
    """``fields`` plus a ``uint8_t[n] _paddingK`` field that rounds the size up to 8 bytes,
    as PX4's generated uORB structs are (nothing is added when already aligned)."""
    fmt = ULogFormat(name, tuple(fields))
    size = fmt.dtype(formats).itemsize
    pad = (-size) % 8
    if not pad:
        return fmt
    k = sum(1 for f in fields if f.name.startswith("_padding"))
    return ULogFormat(name, (*fields, ULogField("uint8_t", f"_padding{k}", pad)))


@dataclass(frozen=True, eq=False)
class ULogTopic:
    """Samples of one logged topic instance: a structured array of ``format_name``'s dtype."""

    format_name: str
    data: npt.NDArray[np.void]
    multi_id: int = 0


@dataclass(frozen=True)
class ULogMessage:
    """A logged string (``L``): time since boot (us), level and text."""

    timestamp_us: int
    text: str
    level: LogLevel = LogLevel.INFO


@dataclass(frozen=True)
class ULogDropout:
    """A logger dropout (``O``) of ``duration_ms``, placed in the data after every sample at or
    before ``timestamp_us`` (the message has no time field: readers date it by the last data
    message before it)."""

    timestamp_us: int
    duration_ms: int


@dataclass(frozen=True, eq=False)
class ULogLog:
    """Everything a ULog file holds.

    Attributes:
        formats: every format used (topics and their nested types), by name.
        topics: the logged topic instances (written in this order of msg_id).
        start_us: header timestamp (us since boot); None = the earliest sample time.
        info: ``I`` messages; ``str`` values become ``char[n]``, ``int`` ``int32_t``,
            ``float`` ``float``.
        parameters: ``P`` messages; ``int`` -> ``int32_t``, ``float`` -> ``float``.
        messages: logged strings.
        dropouts: dropouts.
    """

    formats: Mapping[str, ULogFormat]
    topics: tuple[ULogTopic, ...]
    start_us: int | None = None
    info: Mapping[str, str | int | float] = field(default_factory=lambda: MappingProxyType({}))
    parameters: Mapping[str, int | float] = field(default_factory=lambda: MappingProxyType({}))
    messages: tuple[ULogMessage, ...] = ()
    dropouts: tuple[ULogDropout, ...] = ()


# ----------------------------------------------------------------------------- encoding
def _msg(msg_type: str, body: bytes, where: str) -> bytes:
    if len(body) > _MAX_MSG:
        raise ReportError(where, f"ULog message of {len(body)} bytes exceeds {_MAX_MSG}")
    return struct.pack("<HB", len(body), ord(msg_type)) + body


def _key_value(type_name: str, key: str, value: bytes, kind: str) -> bytes:
    k = f"{type_name} {key}".encode()
    if len(k) > 255:
        raise ReportError(f"ulog {kind} {key}", "key longer than 255 bytes")
    return struct.pack("<B", len(k)) + k + value


def _info_body(key: str, value: str | int | float) -> bytes:
    if isinstance(value, int):
        return _key_value("int32_t", key, struct.pack("<i", value), "info")
    if isinstance(value, float):
        return _key_value("float", key, struct.pack("<f", value), "info")
    raw = str(value).encode()
    return _key_value(f"char[{len(raw)}]", key, raw, "info")


def _param_body(key: str, value: int | float) -> bytes:
    if isinstance(value, int) and not isinstance(value, bool):
        return _key_value("int32_t", key, struct.pack("<i", value), "parameter")
    if isinstance(value, float):
        return _key_value("float", key, struct.pack("<f", value), "parameter")
    raise ReportError(f"ulog parameter {key}", f"value {value!r} is neither int nor float")


def _check_formats(log: ULogLog) -> None:
    for name, fmt in log.formats.items():
        if name != fmt.name or not _NAME_RE.match(name):
            raise ReportError(f"ulog format {name}", "format name is not a valid identifier")
        for f in fmt.fields:
            if not _NAME_RE.match(f.name):
                raise ReportError(f"ulog format {name}", f"field name {f.name!r} is invalid")
    for topic in log.topics:
        tfmt = log.formats.get(topic.format_name)
        if tfmt is None:
            raise ReportError(f"ulog topic {topic.format_name}", "has no format")
        if not tfmt.fields or tfmt.fields[0] != ULogField("uint64_t", "timestamp"):
            raise ReportError(f"ulog topic {topic.format_name}",
                              "first field must be 'uint64_t timestamp'")
        expected = tfmt.dtype(log.formats)
        if topic.data.dtype != expected:
            raise ReportError(f"ulog topic {topic.format_name}",
                              f"data dtype {topic.data.dtype} != format dtype {expected}")


def _data_records(msg_id: int, topic: ULogTopic, fmt: ULogFormat,
                  ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint64]]:
    """(n, record length) bytes of the ``D`` messages of one topic, and their timestamps."""
    arr = np.ascontiguousarray(topic.data)
    n = arr.shape[0]
    size = arr.dtype.itemsize - fmt.trailing_padding
    payload = np.frombuffer(arr.tobytes(), dtype=np.uint8).reshape(n, arr.dtype.itemsize)
    head = np.frombuffer(struct.pack("<HBH", size + 2, ord("D"), msg_id), dtype=np.uint8)
    records = np.empty((n, 5 + size), dtype=np.uint8)
    records[:, :5] = head
    records[:, 5:] = payload[:, :size]
    return records, arr["timestamp"].astype(np.uint64)


def ulog_bytes(log: ULogLog) -> bytes:
    """The complete ULog file of ``log``.

    Raises:
        ReportError: an invalid format or name, a dtype that does not match its format, a
            topic whose first field is not ``uint64_t timestamp``, or an oversized message.
    """
    _check_formats(log)
    starts = [int(t.data["timestamp"].min()) for t in log.topics if t.data.size]
    starts += [m.timestamp_us for m in log.messages]
    start = log.start_us if log.start_us is not None else (min(starts) if starts else 0)

    out = bytearray(ULOG_MAGIC + bytes([_VERSION]) + struct.pack("<Q", start))
    out += _msg("B", bytes(16) + struct.pack("<3Q", 0, 0, 0), "ulog flag bits")
    for key, value in log.info.items():
        out += _msg("I", _info_body(key, value), f"ulog info {key}")
    for fmt in log.formats.values():
        out += _msg("F", fmt.text().encode(), f"ulog format {fmt.name}")
    for key, pvalue in log.parameters.items():
        out += _msg("P", _param_body(key, pvalue), f"ulog parameter {key}")
    for msg_id, topic in enumerate(log.topics):
        body = struct.pack("<BH", topic.multi_id, msg_id) + topic.format_name.encode()
        out += _msg("A", body, f"ulog topic {topic.format_name}")

    # data section: D records of all topics plus L and O messages, merged by timestamp
    chunks: list[npt.NDArray[np.uint8]] = []
    lengths: list[npt.NDArray[np.int64]] = []
    stamps: list[npt.NDArray[np.uint64]] = []
    for msg_id, topic in enumerate(log.topics):
        if not topic.data.size:
            continue
        records, ts = _data_records(msg_id, topic, log.formats[topic.format_name])
        chunks.append(records.ravel())
        lengths.append(np.full(records.shape[0], records.shape[1], dtype=np.int64))
        stamps.append(ts)
    extras: list[tuple[int, bytes]] = []
    for m in log.messages:
        body = struct.pack("<BQ", int(m.level), m.timestamp_us) + m.text.encode()
        extras.append((m.timestamp_us, _msg("L", body, "ulog logged message")))
    for d in log.dropouts:
        if not 0 <= d.duration_ms <= 0xFFFF:
            raise ReportError("ulog dropout", f"duration {d.duration_ms} ms is not a uint16")
        extras.append((d.timestamp_us, _msg("O", struct.pack("<H", d.duration_ms),
                                             "ulog dropout")))
    for ts_us, raw in extras:
        chunks.append(np.frombuffer(raw, dtype=np.uint8))
        lengths.append(np.array([len(raw)], dtype=np.int64))
        stamps.append(np.array([ts_us], dtype=np.uint64))
    if chunks:
        buffer = np.concatenate(chunks)
        lens = np.concatenate(lengths)
        ts_all = np.concatenate(stamps)
        offsets = np.concatenate([[0], np.cumsum(lens)[:-1]])
        order = np.argsort(ts_all, kind="stable")
        lens_sorted = lens[order]
        out_starts = np.concatenate([[0], np.cumsum(lens_sorted)[:-1]])
        within = np.arange(int(lens_sorted.sum())) - np.repeat(out_starts, lens_sorted)
        index = np.repeat(offsets[order], lens_sorted) + within
        out += buffer[index].tobytes()
    return bytes(out)


def write_ulog(path: Path, log: ULogLog) -> Path:
    """Write ``log`` to ``path`` atomically (temporary file, then rename); returns ``path``."""
    return write_bytes_atomic(Path(path), ulog_bytes(log))


# ----------------------------------------------------------------------------- fixtures helper
def _ulog_type(dt: np.dtype[np.generic], where: str) -> str:
    if dt.kind == "b":
        return "bool"
    if dt.kind == "S" and dt.itemsize == 1:
        return "char"
    table = {("i", 1): "int8_t", ("u", 1): "uint8_t", ("i", 2): "int16_t", ("u", 2): "uint16_t",
             ("i", 4): "int32_t", ("u", 4): "uint32_t", ("i", 8): "int64_t",
             ("u", 8): "uint64_t", ("f", 4): "float", ("f", 8): "double"}
    try:
        return table[(dt.kind, dt.itemsize)]
    except KeyError as err:
        raise ReportError(where, f"dtype {dt} has no ULog type") from err


def format_from_dtype(name: str, dtype: np.dtype[np.void],
                      nested_names: Mapping[str, str] | None = None) -> tuple[ULogFormat, ...]:
    """ULog formats of a numpy structured dtype: the topic's own format last, nested ones first.

    Sub-arrays of one dimension become arrays (``float[4] q``), ``S<n>`` fields ``char[n]``,
    structured fields nested types named ``nested_names[field]`` (default ``<name>_<field>``).
    No padding is added (ULog data is unaligned).
    """
    nested_names = nested_names or {}
    out: list[ULogFormat] = []
    fields: list[ULogField] = []
    if dtype.names is None:
        raise ReportError(f"ulog topic {name}", "data is not a numpy structured array")
    for fname in dtype.names:
        fdt = dtype.fields[fname][0]  # type: ignore[index]
        size = 0
        if fdt.subdtype is not None:
            base, shape = fdt.subdtype
            if len(shape) != 1:
                raise ReportError(f"ulog topic {name}", f"field {fname!r} has shape {shape}")
            size, fdt = int(shape[0]), base
        if fdt.names is not None:
            sub = nested_names.get(fname, f"{name}_{fname}")
            out.extend(format_from_dtype(sub, fdt, nested_names))
            fields.append(ULogField(sub, fname, size))
        elif fdt.kind == "S" and fdt.itemsize > 1 and not size:
            fields.append(ULogField("char", fname, fdt.itemsize))
        else:
            fields.append(ULogField(_ulog_type(fdt, f"ulog topic {name}.{fname}"), fname, size))
    out.append(ULogFormat(name, tuple(fields)))
    return tuple(out)


_ARRAY_COL = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)\[(?P<i>\d+)\]$")


def structured_from_frame(name: str, frame: pd.DataFrame) -> npt.NDArray[np.void]:
    """A structured array from a DataFrame whose columns are pyulog-style field names.

    ``timestamp`` (us) becomes ``uint64``; columns ``q[0]``, ``q[1]``, ... are grouped into one
    array field ``q`` (indices must be 0..n-1); other columns keep their dtype (float64 ->
    ``double``; cast to float32 first for ``float``). Nested types need a structured array.
    """
    groups: dict[str, list[tuple[int, str]]] = {}
    order: list[str] = []
    for col in frame.columns:
        m = _ARRAY_COL.match(str(col))
        key = m.group("name") if m else str(col)
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append((int(m.group("i")) if m else -1, str(col)))
    if "timestamp" not in groups:
        raise ReportError(f"ulog topic {name}", "frame has no 'timestamp' column")
    order.remove("timestamp")
    order.insert(0, "timestamp")
    items: list[tuple[str, object] | tuple[str, object, tuple[int, ...]]] = []
    for key in order:
        cols = groups[key]
        if key == "timestamp":
            items.append((key, "<u8"))
            continue
        first = np.asarray(frame[cols[0][1]]).dtype
        if first.kind in "OUTSVM":
            raise ReportError(f"ulog topic {name}.{key}", f"column dtype {first} is not numeric")
        if cols[0][0] < 0:
            items.append((key, first.newbyteorder("<")))
        else:
            idx = sorted(i for i, _ in cols)
            if idx != list(range(len(idx))):
                raise ReportError(f"ulog topic {name}.{key}", f"array indices {idx} not 0..n-1")
            items.append((key, first.newbyteorder("<"), (len(idx),)))
    dtype = np.dtype(items)
    arr = np.zeros(len(frame), dtype=dtype)
    for key in order:
        cols = groups[key]
        if key == "timestamp":
            ts = np.asarray(frame["timestamp"])
            if ts.size and (np.any(~np.isfinite(ts.astype(np.float64))) or ts.min() < 0):
                raise ReportError(f"ulog topic {name}", "timestamp must be finite and >= 0 us")
            arr["timestamp"] = ts.astype(np.uint64)
        elif cols[0][0] < 0:
            arr[key] = np.asarray(frame[cols[0][1]])
        else:
            for i, col in cols:
                arr[key][:, i] = np.asarray(frame[col])
    return arr


def write_ulog_topics(
    path: Path,
    topics: Iterable[tuple[str, npt.NDArray[np.void] | pd.DataFrame]],
    *,
    messages: Iterable[ULogMessage] = (),
    dropouts: Iterable[ULogDropout] = (),
    info: Mapping[str, str | int | float] | None = None,
    parameters: Mapping[str, int | float] | None = None,
    nested_names: Mapping[str, str] | None = None,
    start_us: int | None = None,
) -> Path:
    """Write a ULog from ``(topic name, data)`` pairs: a helper to build parser-test fixtures.

    Each ``data`` is a numpy structured array whose first field is ``timestamp`` (uint64, us
    since boot), or a DataFrame with pyulog-style columns (see :func:`structured_from_frame`).
    A topic name given twice becomes instances 0, 1, ... (``multi_id``). Formats are derived
    from the dtypes (:func:`format_from_dtype`); a nested field's type is named
    ``nested_names[field]`` or ``<topic>_<field>``.

    Example::

        q = np.zeros(3, dtype=[("timestamp", "<u8"), ("q", "<f4", (4,))])
        q["timestamp"] = [1000, 2000, 3000]; q["q"][:, 0] = 1
        write_ulog_topics(tmp_path / "x.ulg", [("vehicle_attitude", q)],
                          messages=[ULogMessage(1500, "hello", LogLevel.WARNING)],
                          dropouts=[ULogDropout(2500, 40)])

    Raises:
        ReportError: a dtype with no ULog equivalent, a missing or misplaced timestamp, two
            different dtypes under one topic name, or a file that cannot be written.
    """
    formats: dict[str, ULogFormat] = {}
    out_topics: list[ULogTopic] = []
    instances: dict[str, int] = {}
    for name, data in topics:
        arr = structured_from_frame(name, data) if isinstance(data, pd.DataFrame) else data
        if arr.dtype.names is None or arr.dtype.names[0] != "timestamp":
            raise ReportError(f"ulog topic {name}", "first field must be 'timestamp'")
        if arr.dtype.fields is not None and arr.dtype.fields["timestamp"][0] != np.dtype("<u8"):
            arr = _with_uint64_timestamp(arr)
        for fmt in format_from_dtype(name, arr.dtype, nested_names):
            if fmt.name in formats and formats[fmt.name] != fmt:
                raise ReportError(f"ulog topic {name}", f"format {fmt.name!r} given twice, "
                                  "with different fields")
            formats[fmt.name] = fmt
        expected = formats[name].dtype(formats)
        if arr.dtype != expected:
            arr = arr.astype(expected)
        multi_id = instances.get(name, 0)
        instances[name] = multi_id + 1
        out_topics.append(ULogTopic(name, arr, multi_id))
    log = ULogLog(
        formats=MappingProxyType(formats), topics=tuple(out_topics), start_us=start_us,
        info=MappingProxyType(dict(info or {})),
        parameters=MappingProxyType(dict(parameters or {})),
        messages=tuple(messages), dropouts=tuple(dropouts),
    )
    return write_ulog(path, log)


def _with_uint64_timestamp(arr: npt.NDArray[np.void]) -> npt.NDArray[np.void]:
    ts = np.asarray(arr["timestamp"])
    if ts.size and ((ts.dtype.kind == "f" and not np.all(np.isfinite(ts))) or ts.min() < 0):
        raise ReportError("ulog topic", "timestamp must be finite and >= 0 us")
    if ts.dtype.kind == "f" and ts.size and not np.all(ts == np.round(ts)):
        raise ReportError("ulog topic", "timestamp must be whole microseconds")
    assert arr.dtype.names is not None and arr.dtype.fields is not None
    items = [(n, "<u8") if n == "timestamp" else (n, arr.dtype.fields[n][0])
             for n in arr.dtype.names]
    out = np.zeros(arr.shape, dtype=np.dtype(items))
    for n in arr.dtype.names:
        out[n] = arr[n]
    return out
