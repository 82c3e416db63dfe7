"""ULog ``F`` (format) messages and the flattened row layout of a logged topic.

A format is ``name:type field;type[n] field;...``; a type is a scalar of
:data:`~ductam_logs.parsers.ulog.wire.BASIC_TYPES` or the name of another format (nested).
A topic's rows are flattened as pyulog names them: arrays ``q[0]`` .. ``q[3]``, nested fields
dotted (``esc[0].esc_rpm``); trailing ``_padding`` fields are dropped (PX4's logger does not
write them), inner ones kept. Sizes are bounded: a row longer than a message can carry is never
flattened (a hostile ``uint8_t[65535]`` nested in ``[65535]`` costs nothing).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np

from ductam_logs.parsers.ulog.wire import BASIC_TYPES, MAX_PAYLOAD

__all__ = ["FormatError", "Layout", "MessageFormat", "NestingError", "layout_of",
           "logged_size", "parse_format", "row_size"]

#: Largest array size a format may declare (as pyulog: beyond it the format is corrupt).
MAX_ARRAY: Final = 0xFFFF
#: Largest row a data message can hold (payload minus the uint16 msg_id).
MAX_ROW: Final = MAX_PAYLOAD - 2


class FormatError(ValueError):
    """A format message or a topic's layout that cannot be used (the message is left out)."""


class NestingError(ValueError):
    """A format that contains itself (directly or through others): the log cannot be read."""


@dataclass(frozen=True)
class MessageFormat:
    """One ``F`` message: the format's name and its fields as (type, array size or 0, name)."""

    name: str
    fields: tuple[tuple[str, int, str], ...]


def _field(text: str) -> tuple[str, int, str]:
    parts = text.split(" ")
    if len(parts) < 2:
        raise FormatError(f"field without a name: {text!r}")
    type_str, name = parts[0], parts[1]
    open_at = type_str.find("[")
    if open_at < 0:
        return type_str, 0, name
    close_at = type_str.find("]")
    try:
        size = int(type_str[open_at + 1:close_at])
    except ValueError as err:
        raise FormatError(f"bad array size in {text!r}") from err
    if not 0 <= size <= MAX_ARRAY:
        raise FormatError(f"array size {size} out of range in {text!r}")
    return type_str[:open_at], size, name


def parse_format(payload: bytes) -> MessageFormat:
    """An ``F`` payload (``name:fields``), decoded as UTF-8 (undecodable bytes dropped)."""
    text = payload.decode("utf-8", "ignore")
    name, sep, body = text.partition(":")
    if not sep:
        raise FormatError(f"format without ':' ({text[:40]!r})")
    return MessageFormat(name, tuple(_field(t) for t in body.split(";") if t))


def row_size(formats: Mapping[str, MessageFormat], name: str,
             memo: dict[str, int] | None = None) -> int:
    """Bytes of one row of format ``name`` (trailing padding included), capped just above
    :data:`MAX_ROW` (a larger row can never be logged).

    Raises:
        FormatError: a nested type is not defined. NestingError: a format contains itself.
    """
    memo = {} if memo is None else memo
    active: set[str] = set()

    def size_of(fmt_name: str) -> int:
        if fmt_name in memo:
            return memo[fmt_name]
        if fmt_name in active:
            raise NestingError(f"format {fmt_name} contains itself")
        fmt = formats.get(fmt_name)
        if fmt is None:
            raise FormatError(f"no format {fmt_name!r}")
        active.add(fmt_name)
        total = 0
        for type_name, count, _ in fmt.fields:
            basic = BASIC_TYPES.get(type_name)
            one = basic[1] if basic is not None else size_of(type_name)
            total = min(total + one * max(count, 1), MAX_ROW + 1)
        active.discard(fmt_name)
        memo[fmt_name] = total
        return total

    return size_of(name)


def logged_size(formats: Mapping[str, MessageFormat], name: str) -> int:
    """Bytes of one row of topic ``name`` as data messages carry it: :func:`row_size` without
    the trailing top-level ``_padding`` fields (the flattened layout's size, without
    flattening). Capped just above :data:`MAX_ROW`; raises as :func:`row_size`."""
    memo: dict[str, int] = {}
    total = row_size(formats, name, memo)
    if total > MAX_ROW:
        return total
    for type_name, count, field_name in reversed(formats[name].fields):
        if not field_name.startswith("_padding"):
            break
        basic = BASIC_TYPES.get(type_name)
        total -= (basic[1] if basic is not None else memo[type_name]) * max(count, 1)
    return total


@dataclass(frozen=True, eq=False)
class Layout:
    """The flattened row of one topic.

    Attributes:
        fields: (flattened name, ULog scalar type) in row order, trailing padding dropped.
        dtype: packed little-endian structured dtype of those fields.
        timestamp_offset: byte offset of the ``timestamp`` field, or -1 without one (or when
            fewer than 8 bytes follow it: it cannot be read as uint64).
    """

    fields: tuple[tuple[str, str], ...]
    dtype: np.dtype[np.void]
    timestamp_offset: int

    @property
    def itemsize(self) -> int:
        return int(self.dtype.itemsize)


def _flatten(formats: Mapping[str, MessageFormat], fmt_name: str, prefix: str,
             out: list[tuple[str, str]]) -> None:
    for type_name, count, name in formats[fmt_name].fields:
        if type_name in BASIC_TYPES:
            if count:
                out.extend((f"{prefix}{name}[{i}]", type_name) for i in range(count))
            else:
                out.append((prefix + name, type_name))
        elif count:
            for i in range(count):
                _flatten(formats, type_name, f"{prefix}{name}[{i}].", out)
        else:
            _flatten(formats, type_name, f"{prefix}{name}.", out)


def layout_of(formats: Mapping[str, MessageFormat], name: str) -> Layout | None:
    """The flattened layout of topic ``name``; None when its row is longer than a message
    can carry (no data message of it can be valid).

    Raises:
        FormatError: an undefined nested type or two fields of one name.
        NestingError: a format that contains itself.
    """
    if row_size(formats, name) > MAX_ROW:
        return None
    fields: list[tuple[str, str]] = []
    _flatten(formats, name, "", fields)
    while fields and fields[-1][0].startswith("_padding"):
        fields.pop()
    try:
        dtype = np.dtype([(f, BASIC_TYPES[t][2]) for f, t in fields])
    except ValueError as err:  # e.g. a field name given twice
        raise FormatError(f"topic {name}: {err}") from err
    offset = 0
    ts_offset = -1
    for field_name, type_name in fields:
        if field_name == "timestamp":
            ts_offset = offset if offset + 8 <= dtype.itemsize else -1
            break
        offset += BASIC_TYPES[type_name][1]
    return Layout(tuple(fields), dtype, ts_offset)
