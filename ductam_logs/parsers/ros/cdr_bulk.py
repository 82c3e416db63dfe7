"""Decode many CDR messages of one topic at once: one numpy structured array per layout.

A ROS 2 message's CDR bytes (XCDR1, as rosbags and mcap_ros2 read them) are a 4-byte
encapsulation header (byte 1: 0 = big-, 1 = little-endian) and then the fields in order, each
primitive aligned to its own size (1, 2, 4 or 8 bytes) relative to the first byte after the
header. A string is a uint32 length (counting its NUL) and its bytes; a sequence a uint32 count
and its elements. So the offset of every field depends only on the lengths and counts before
it: two messages whose encapsulation header, total length and every length / count prefix are
equal have the same layout, and all of their fields sit at the same offsets.

:func:`compile_layout` walks one sample message with the type's field definitions (a rosbags
typestore's ``fielddefs``) and returns its :class:`Layout`: a numpy structured dtype over the
whole message (fields named by path, ``pose.position.x``, ``esc_status[2].rpm``) and the
``(offset, value)`` of every length / count prefix. :func:`decode_topic` then takes all raw
messages of a topic, groups those that match a layout (same length, header and prefixes,
checked vectorized), decodes each group with one ``np.frombuffer`` and turns the columns into
the rows the topic's :class:`~ductam_logs.parsers.ros.messages.MessageSpec` would produce
(:data:`BULK_ROWS`, one function per message type, value for value the same as ``spec.rows``
on the deserialized messages). Messages that match no layout (a string or sequence of another
length after the first few layouts) are left to the caller's per-message decoder.

Rows of a fixed width (every type but the ESC status ones, whose rows hold a tuple of rpm) are
one 2-D float64 array, ``np.asarray(rows, float64)`` of the spec's rows: what the type's
builder makes of them anyway (ints and bools as 1.0 / 0.0). 8 bytes a value instead of a
Python float and its tuple slot (about 32 bytes): the rows of an hour's IMU topic are 130 MB
instead of about 600.

Nothing here is ROS-1: ROS 1 serialization has no alignment and is not handled.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ductam_logs.parsers.ros.mcap_raw import PackedMessages

__all__ = [
    "BULK_ROWS",
    "BulkRows",
    "Layout",
    "LayoutError",
    "compile_layout",
    "decode_topic",
]

#: Layouts tried per topic before the rest is left to the per-message decoder.
MAX_LAYOUTS = 4
#: Below this many messages of a topic the per-message decoder is as fast.
MIN_MESSAGES = 8

_PRIMITIVES: Mapping[str, str] = {
    "bool": "u1", "byte": "u1", "char": "u1", "octet": "u1", "uint8": "u1", "int8": "i1",
    "uint16": "u2", "int16": "i2", "uint32": "u4", "int32": "i4", "uint64": "u8",
    "int64": "i8", "float32": "f4", "float64": "f8",
}
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4


class LayoutError(ValueError):
    """A sample message does not fit its field definitions (or uses what is not handled)."""


@dataclass(frozen=True)
class Layout:
    """The fixed layout of messages that share a sample's length and prefixes.

    Attributes:
        size: total message length in bytes (encapsulation header included).
        head: the 4 encapsulation header bytes.
        dtype: structured dtype over the whole message (offsets include the header).
        prefixes: ``(offset, value)`` of every string length and sequence count (uint32).
        strings: the field paths that are strings (their dtype is bytes without the NUL).
    """

    size: int
    head: bytes
    dtype: np.dtype[Any]
    prefixes: tuple[tuple[int, int], ...]
    strings: frozenset[str]


class _Walk:
    """State of one walk over a sample: position after the header, fields found so far."""

    def __init__(self, data: bytes, fielddefs: Mapping[str, Any], endian: str) -> None:
        self.data = data
        self.defs = fielddefs
        self.endian = endian
        self.pos = 0                      # relative to the first byte after the header
        self.names: list[str] = []
        self.formats: list[Any] = []
        self.offsets: list[int] = []
        self.prefixes: list[tuple[int, int]] = []
        self.strings: set[str] = set()

    def _align(self, size: int) -> None:
        self.pos += -self.pos % size

    def _u32(self) -> int:
        self._align(4)
        at = 4 + self.pos
        if at + 4 > len(self.data):
            raise LayoutError(f"message ends inside a length prefix at byte {at}")
        value = int.from_bytes(self.data[at:at + 4], "little" if self.endian == "<" else "big")
        self.prefixes.append((at, value))
        self.pos += 4
        return value

    def _field(self, path: str, fmt: Any, size: int) -> None:
        self.names.append(path)
        self.formats.append(fmt)
        self.offsets.append(4 + self.pos)
        self.pos += size
        if 4 + self.pos > len(self.data):
            raise LayoutError(f"message ends inside field {path} (length {len(self.data)})")

    def message(self, typename: str, prefix: str) -> None:
        try:
            _consts, fields = self.defs[typename]
        except KeyError as err:
            raise LayoutError(f"no definition of {typename}") from err
        for name, (node, detail) in fields:
            self.node(f"{prefix}{name}", int(node), detail)

    def node(self, path: str, node: int, detail: Any) -> None:
        if node == _BASE:
            self.base(path, str(detail[0]))
        elif node == _NAME:
            self.message(str(detail), f"{path}.")
        elif node in (_ARRAY, _SEQUENCE):
            (sub_node, sub_detail), length = detail
            count = int(length) if node == _ARRAY else self._u32()
            sub_node = int(sub_node)
            code = _PRIMITIVES.get(str(sub_detail[0])) if sub_node == _BASE else None
            if code is not None:
                if count:
                    size = int(code[1])
                    self._align(size)
                    self._field(path, (self.endian + code, (count,)), size * count)
                return
            for i in range(count):
                self.node(f"{path}[{i}]", sub_node, sub_detail)
        else:
            raise LayoutError(f"field {path}: node type {node} not handled")

    def base(self, path: str, typ: str) -> None:
        if typ == "string":
            length = self._u32()
            if length == 0:
                raise LayoutError(f"string {path} without its NUL")
            self.strings.add(path)
            # bytes without the NUL; an empty string is S1 over the NUL alone (reads b"")
            self._field(path, f"S{length - 1}" if length > 1 else "S1", length)
            return
        code = _PRIMITIVES.get(typ)
        if code is None:
            raise LayoutError(f"field {path}: type {typ} not handled")
        size = int(code[1])
        self._align(size)
        self._field(path, self.endian + code, size)


def compile_layout(sample: bytes, typename: str, fielddefs: Mapping[str, Any]) -> Layout:
    """The layout of ``sample`` (one CDR message of ``typename``, header included).

    Raises:
        LayoutError: the sample does not fit the definitions: it ends inside a field, or more
            than 3 bytes (the padding to 4) are left after the last field.
    """
    if len(sample) < 4 or sample[0] != 0 or sample[1] not in (0, 1):
        raise LayoutError(f"not a plain CDR encapsulation header: {bytes(sample[:4])!r}")
    walk = _Walk(bytes(sample), fielddefs, "<" if sample[1] == 1 else ">")
    walk.message(typename, "")
    left = len(sample) - 4 - walk.pos
    if not 0 <= left < 4:
        raise LayoutError(f"{left} bytes left after the last field of {typename}")
    dtype = np.dtype({"names": walk.names, "formats": walk.formats, "offsets": walk.offsets,
                      "itemsize": len(sample)})
    return Layout(len(sample), bytes(sample[:4]), dtype, tuple(walk.prefixes),
                  frozenset(walk.strings))


def _matches(block: npt.NDArray[np.uint8], layout: Layout) -> npt.NDArray[np.bool_]:
    """Rows of ``block`` (messages of the layout's size, one per row) with its header and
    prefixes."""
    ok = np.all(block[:, :4] == np.frombuffer(layout.head, np.uint8), axis=1)
    order = "<u4" if layout.head[1] == 1 else ">u4"
    for offset, value in layout.prefixes:
        ok &= block[:, offset:offset + 4].copy().view(order)[:, 0] == value
    return ok


#: Columns of one layout group: field path -> array (strings decoded to ``str`` objects).
Columns = Mapping[str, npt.NDArray[Any]]


@dataclass(frozen=True, eq=False)
class BulkRows:
    """Rows of the messages of one topic that were decoded in bulk.

    Attributes:
        index: positions (in the topic's message order) of the decoded messages.
        groups: each row's group ("" unless the type groups by a child frame).
        header_ns: header stamps, ns (-1 for types without a header).
        values: each row's values: as the spec's ``rows`` gives them, or (fixed-width types,
            see the module docstring) one (rows, values) float64 array of them.
    """

    index: npt.NDArray[np.intp]
    groups: tuple[str, ...]
    header_ns: npt.NDArray[np.int64]
    values: list[tuple[Any, ...]] | npt.NDArray[np.float64]

    def take(self, start: int, stop: int) -> BulkRows | None:
        """The rows of the messages at positions ``start <= i < stop`` (None if none)."""
        lo, hi = np.searchsorted(self.index, [start, stop])
        if hi <= lo:
            return None
        return BulkRows(self.index[lo:hi], self.groups[lo:hi], self.header_ns[lo:hi],
                        self.values[lo:hi])


def decode_topic(raws: Sequence[bytes], typename: str,
                 fielddefs: Mapping[str, Any]) -> BulkRows | None:
    """Bulk-decode the messages of one topic; None when the type has no bulk rows or too few
    messages. Messages not in ``BulkRows.index`` are left to the per-message decoder."""
    rows_fn = BULK_ROWS.get(_base(typename))
    if rows_fn is None or len(raws) < MIN_MESSAGES:
        return None
    packed = raws if isinstance(raws, PackedMessages) else None
    lengths = (packed.lengths if packed is not None
               else np.fromiter(map(len, raws), dtype=np.intp, count=len(raws)))
    todo = np.ones(len(raws), dtype=bool)
    parts: list[tuple[npt.NDArray[np.intp], _Out]] = []
    for _ in range(MAX_LAYOUTS):
        left = np.flatnonzero(todo)
        if left.size == 0:
            break
        first = int(left[0])
        try:
            layout = compile_layout(raws[first], typename, fielddefs)
        except LayoutError:
            break
        same = left[lengths[left] == layout.size]
        if packed is not None:
            block = packed.block(same, layout.size)
        else:
            joined = (b"".join(raws) if same.size == len(raws)
                      else b"".join([raws[i] for i in same.tolist()]))
            block = np.frombuffer(joined, np.uint8).reshape(same.size, layout.size)
        ok = _matches(block, layout)
        take = same[ok]
        records = np.frombuffer(block if ok.all() else np.ascontiguousarray(block[ok]),
                                dtype=layout.dtype)
        del block
        cols = _Columns(records, layout)
        try:
            out = rows_fn(cols, take.size)
        except KeyError:       # the bag's definition of the type lacks a field we read
            break
        todo[take] = False
        parts.append((take, out))
    if not parts:
        return None
    if len(parts) == 1:         # one layout: its rows are already in message order
        take, out = parts[0]
        return BulkRows(take, tuple(out.groups), out.header_ns,
                        out.values if isinstance(out.values, np.ndarray) else list(out.values))
    index = np.concatenate([p[0] for p in parts])
    order = np.argsort(index, kind="stable")
    groups = [g for _, o in parts for g in o.groups]
    header = np.concatenate([o.header_ns for _, o in parts])
    blocks = [o.values for _, o in parts]
    values: list[tuple[Any, ...]] | npt.NDArray[np.float64]
    if len(blocks) == 1 and isinstance(blocks[0], np.ndarray):
        values = blocks[0]             # one layout: its rows are in order already
    elif all(isinstance(b, np.ndarray) for b in blocks):
        values = np.concatenate(blocks)[order]
    else:
        rows = [v for b in blocks for v in _as_rows(b)]
        values = [rows[i] for i in order]
    return BulkRows(index[order], tuple(groups[i] for i in order), header[order], values)


def _as_rows(values: list[tuple[Any, ...]] | npt.NDArray[np.float64]) -> list[tuple[Any, ...]]:
    return [tuple(r) for r in values.tolist()] if isinstance(values, np.ndarray) else values


class _Columns(Mapping[str, npt.NDArray[Any]]):
    """The fields of a layout group's records by path, made when first read (strings decoded
    to ``str`` objects): a type's rows read a few of the fields, and a column of strings
    (``header.frame_id``) costs a Python object per message."""

    def __init__(self, records: npt.NDArray[Any], layout: Layout) -> None:
        self._records = records
        self._layout = layout
        self._names = tuple(layout.dtype.names or ())
        self._done: dict[str, npt.NDArray[Any]] = {}

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        if name not in self._done:
            if name not in self._names:
                raise KeyError(name)
            col = self._records[name]
            if name in self._layout.strings:   # few distinct strings (frame ids): each once
                distinct, inverse = np.unique(col, return_inverse=True)
                text = np.asarray([b.decode("utf-8", "replace") for b in distinct.tolist()],
                                  dtype=object)
                col = text[inverse.reshape(col.shape)]
            self._done[name] = np.asarray(col)
        return self._done[name]

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def _base(typename: str) -> str:
    parts = typename.strip().split("/")
    name = f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else typename.strip()
    if name.startswith("px4_msgs/"):
        name = re.sub(r"V\d+$", "", name)
    return name


# --------------------------------------------------------------------------- rows per type
@dataclass(frozen=True, eq=False)
class _Out:
    groups: Sequence[str]
    header_ns: npt.NDArray[np.int64]
    values: list[tuple[Any, ...]] | npt.NDArray[np.float64]


_RowsFn = Callable[[Columns, int], _Out]


def _stamp(c: Columns, prefix: str = "header.") -> npt.NDArray[np.int64]:
    sec = c[f"{prefix}stamp.sec"].astype(np.int64)
    return sec * 1_000_000_000 + c[f"{prefix}stamp.nanosec"].astype(np.int64)


def _f(c: Columns, *names: str) -> list[npt.NDArray[np.float64]]:
    """Columns as float64 (1-D); an array field ``name`` gives one column per element."""
    out: list[npt.NDArray[np.float64]] = []
    for name in names:
        a = c[name].astype(np.float64)
        out.extend([a] if a.ndim == 1 else list(a.T))
    return out


def _block(cols: Sequence[npt.NDArray[Any]], n: int) -> npt.NDArray[np.float64]:
    """The columns side by side as one (n, len(cols)) float64 array (the rows as the type's
    builder reads them: ``np.asarray(rows, float64)``)."""
    out = np.empty((n, len(cols)), dtype=np.float64)
    for j, col in enumerate(cols):
        out[:, j] = col
    return out


def _xyz(p: str) -> tuple[str, str, str]:
    return (f"{p}.x", f"{p}.y", f"{p}.z")


def _wxyz(p: str) -> tuple[str, str, str, str]:
    return (f"{p}.w", f"{p}.x", f"{p}.y", f"{p}.z")


def _plain(header: bool, names: Callable[[Columns], Sequence[str]]) -> _RowsFn:
    def rows(c: Columns, n: int) -> _Out:
        stamps = _stamp(c) if header else np.full(n, -1, np.int64)
        return _Out([""] * n, stamps, _block(_f(c, *names(c)), n))
    return rows


def _pose(p: str) -> tuple[str, ...]:
    return (*_xyz(f"{p}.position"), *_wxyz(f"{p}.orientation"))


def _rows_imu(c: Columns, n: int) -> _Out:
    cols = _f(c, *_xyz("linear_acceleration"), *_xyz("angular_velocity"),
              *_wxyz("orientation"))
    cols.append(c["orientation_covariance"][:, 0].astype(np.float64))
    return _Out([""] * n, _stamp(c), _block(cols, n))


def _rows_odometry(c: Columns, n: int) -> _Out:
    cols = _f(c, *_pose("pose.pose"), *_xyz("twist.twist.linear"), *_xyz("twist.twist.angular"))
    return _Out(list(c["child_frame_id"].tolist()), _stamp(c), _block(cols, n))


_BODY_FRAME = re.compile(r"body|base_link|imu", re.IGNORECASE)


def _rows_twist(c: Columns, n: int) -> _Out:
    cols = _f(c, *_xyz("twist.linear"), *_xyz("twist.angular"))
    frames = c["header.frame_id"]
    cols.append(np.asarray([1.0 if _BODY_FRAME.search(str(f)) else 0.0 for f in frames]))
    return _Out([""] * n, _stamp(c), _block(cols, n))


def _seq_field(c: Columns, seq: str, field: str) -> list[npt.NDArray[np.float64]]:
    out = []
    i = 0
    while f"{seq}[{i}].{field}" in c:
        out.append(c[f"{seq}[{i}].{field}"].astype(np.float64))
        i += 1
    return out


def _rows_mavros_esc(seq: str) -> _RowsFn:
    def rows(c: Columns, n: int) -> _Out:
        rpm = _seq_field(c, seq, "rpm")
        per = list(zip(*(r.tolist() for r in rpm), strict=True)) if rpm else [()] * n
        return _Out([""] * n, _stamp(c), [(p,) for p in per])
    return rows


def _rows_px4_esc(c: Columns, n: int) -> _Out:
    rpm = _seq_field(c, "esc", "esc_rpm")
    counts = c["esc_count"].astype(np.int64).tolist()
    per = list(zip(*(r.tolist() for r in rpm), strict=True)) if rpm else [()] * n
    return _Out([""] * n, np.full(n, -1, np.int64),
                [(tuple(p[:k]),) for p, k in zip(per, counts, strict=True)])


def _rows_actuator_outputs(c: Columns, n: int) -> _Out:
    out = c["output"].astype(np.float64)
    noutputs = c["noutputs"].astype(np.int64)
    out = np.where(np.arange(out.shape[1])[None, :] < noutputs[:, None], out, np.nan)
    return _Out([""] * n, np.full(n, -1, np.int64), _block(list(out.T), n))


def _rows_local_position(c: Columns, n: int) -> _Out:
    cols: list[npt.NDArray[Any]] = _f(c, "x", "y", "z", "vx", "vy", "vz")
    cols += [c[k].astype(bool) for k in ("xy_valid", "z_valid", "v_xy_valid", "v_z_valid")]
    return _Out([""] * n, np.full(n, -1, np.int64), _block(cols, n))


def _ints(c: Columns, *names: str) -> list[npt.NDArray[np.int64]]:
    return [c[k].astype(np.int64) for k in names]


def _rows_position_target(c: Columns, n: int) -> _Out:
    cols: list[npt.NDArray[Any]] = _f(c, *_xyz("position"), *_xyz("velocity"),
                                      *_xyz("acceleration_or_force"), "yaw", "yaw_rate")
    cols += _ints(c, "type_mask", "coordinate_frame")
    return _Out([""] * n, _stamp(c), _block(cols, n))


def _rows_attitude_target(c: Columns, n: int) -> _Out:
    cols: list[npt.NDArray[Any]] = _f(c, *_wxyz("orientation"), "thrust")
    cols += _ints(c, "type_mask")
    return _Out([""] * n, _stamp(c), _block(cols, n))


def _rows_vehicle_odometry(c: Columns, n: int) -> _Out:
    cols: list[npt.NDArray[Any]] = _f(c, "position", "q", "velocity", "angular_velocity")
    cols += _ints(c, "velocity_frame")
    return _Out([""] * n, np.full(n, -1, np.int64), _block(cols, n))


#: Bulk rows per message type (normalized name): the same rows as the type's
#: :class:`~ductam_logs.parsers.ros.messages.MessageSpec` gives message by message.
BULK_ROWS: Mapping[str, _RowsFn] = {
    "geometry_msgs/msg/PoseStamped": _plain(True, lambda c: _pose("pose")),
    "geometry_msgs/msg/PoseWithCovarianceStamped": _plain(True, lambda c: _pose("pose.pose")),
    "geometry_msgs/msg/WrenchStamped": _plain(
        True, lambda c: (*_xyz("wrench.force"), *_xyz("wrench.torque"))),
    "geometry_msgs/msg/TwistStamped": _rows_twist,
    "nav_msgs/msg/Odometry": _rows_odometry,
    "sensor_msgs/msg/Imu": _rows_imu,
    "mavros_msgs/msg/ESCStatus": _rows_mavros_esc("esc_status"),
    "mavros_msgs/msg/ESCTelemetry": _rows_mavros_esc("esc_telemetry"),
    "mavros_msgs/msg/PositionTarget": _rows_position_target,
    "mavros_msgs/msg/AttitudeTarget": _rows_attitude_target,
    "px4_msgs/msg/VehicleOdometry": _rows_vehicle_odometry,
    "px4_msgs/msg/VehicleAttitude": _plain(False, lambda c: ("q",)),
    "px4_msgs/msg/VehicleLocalPosition": _rows_local_position,
    "px4_msgs/msg/TrajectorySetpoint": _plain(
        False, lambda c: ("position", "velocity", "acceleration", "yaw", "yawspeed")),
    "px4_msgs/msg/VehicleAttitudeSetpoint": _plain(False, lambda c: ("q_d", "thrust_body")),
    "px4_msgs/msg/ActuatorMotors": _plain(False, lambda c: ("control",)),
    "px4_msgs/msg/ActuatorOutputs": _rows_actuator_outputs,
    "px4_msgs/msg/EscStatus": _rows_px4_esc,
}
