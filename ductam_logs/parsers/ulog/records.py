"""What the ULog reader gives: typed, frozen records of one file.

Times are PX4 microseconds since boot (Python ints). Values of info and parameter messages are
what their declared type gives: ``int`` / ``float`` / ``bool`` for scalars, ``str`` for
``char[n]``, ``bytes`` for anything else (arrays of other types, unknown types).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy.typing as npt

from ductam_logs.parsers.ulog.formats import MessageFormat

__all__ = ["Dropout", "LoggedMessage", "ParameterChange", "Skipped", "TopicData", "ULogFile",
           "Value", "frozen_map"]

Value = int | float | bool | str | bytes


@dataclass(frozen=True, eq=False)
class TopicData:
    """The rows of one logged topic instance.

    Attributes:
        name: topic name; multi_id: instance; msg_id: the id its data messages carry.
        fields: (flattened field name, ULog scalar type) in row order (``q[0]``, ``a.b``).
        data: flattened field name -> numpy array (one entry per data message).
    """

    name: str
    multi_id: int
    msg_id: int
    fields: tuple[tuple[str, str], ...]
    data: Mapping[str, npt.NDArray[Any]]

    def __len__(self) -> int:
        first = next(iter(self.data.values()), None)
        return 0 if first is None else int(first.shape[0])


@dataclass(frozen=True)
class LoggedMessage:
    """An ``L`` (tag -1) or ``C`` logged string: level byte (ASCII '0'..'7'), time, text."""

    timestamp: int
    log_level: int
    message: str
    tag: int = -1


@dataclass(frozen=True)
class Dropout:
    """An ``O`` message: ``duration`` ms lost, dated by the largest data timestamp before it."""

    timestamp: int
    duration: int


@dataclass(frozen=True)
class ParameterChange:
    """A ``P`` message of the data section, dated like a dropout."""

    timestamp: int
    name: str
    value: Value


@dataclass(frozen=True)
class Skipped:
    """Bytes that are not readable messages: ``length`` bytes from ``offset``.

    ``zeros``: all of them are zero (e.g. space a logger reserved and never wrote);
    ``to_end``: they run to the end of the file.
    """

    offset: int
    length: int
    zeros: bool = False
    to_end: bool = False


def frozen_map(mapping: Mapping[Any, Any]) -> Mapping[Any, Any]:
    """A read-only copy of ``mapping``."""
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True, eq=False)
class ULogFile:
    """One ULog file as read.

    Attributes:
        version: header version byte; start_timestamp: header time (us).
        last_timestamp: largest timestamp of a read data message (at least the start).
        compat_flags / incompat_flags: the flag-bits message's 8 bytes each.
        appended_offsets: appended-data offsets (trailing zeros dropped).
        formats: format name -> :class:`MessageFormat`.
        topics: the wanted topic instances that have data, by (name, multi_id).
        info: ``I`` messages (key -> value; a later one wins); info_types: key -> type.
        info_multiple: ``M`` messages: key -> list of lists of values (a new list unless
            the message continues the previous one).
        initial_parameters: ``P`` messages of the definitions section.
        default_parameters: ``Q`` messages: bit (0 system, 1 current airframe) -> name ->
            value.
        changed_parameters / dropouts / logged: in file order.
        sync_count: ``S`` messages read.
        skipped: byte ranges that are not messages (corruption), in file order.
        bad_messages: messages left out because they are malformed (a data message of an
            unknown id or of the wrong size, a format that cannot be read, ...).
        end_offset: where the last complete message ends; last_type: type letter of an
            incomplete last message (``"?"`` for a cut header), ``""`` if complete.
        file_size: bytes of the file.
    """

    version: int
    start_timestamp: int
    last_timestamp: int
    compat_flags: tuple[int, ...]
    incompat_flags: tuple[int, ...]
    appended_offsets: tuple[int, ...]
    formats: Mapping[str, MessageFormat]
    topics: tuple[TopicData, ...]
    info: Mapping[str, Value]
    info_types: Mapping[str, str]
    info_multiple: Mapping[str, tuple[tuple[Value, ...], ...]]
    initial_parameters: Mapping[str, Value]
    default_parameters: Mapping[int, Mapping[str, Value]]
    changed_parameters: tuple[ParameterChange, ...]
    dropouts: tuple[Dropout, ...]
    logged: tuple[LoggedMessage, ...]
    sync_count: int
    skipped: tuple[Skipped, ...]
    bad_messages: int
    end_offset: int
    last_type: str
    file_size: int

    @property
    def has_data_appended(self) -> bool:
        return bool(self.incompat_flags[0] & 1)

    @property
    def corrupt(self) -> bool:
        """True when bytes were skipped or messages left out."""
        return bool(self.skipped) or self.bad_messages > 0

    @property
    def skipped_bytes(self) -> int:
        return sum(s.length for s in self.skipped)

    @property
    def logged_untagged(self) -> tuple[LoggedMessage, ...]:
        return tuple(m for m in self.logged if m.tag < 0)

    @property
    def logged_tagged(self) -> Mapping[int, tuple[LoggedMessage, ...]]:
        """Tagged messages by tag, tags in order of first appearance."""
        out: dict[int, list[LoggedMessage]] = {}
        for m in self.logged:
            if m.tag >= 0:
                out.setdefault(m.tag, []).append(m)
        return frozen_map({k: tuple(v) for k, v in out.items()})

    def version_release(self) -> str | None:
        """``ver_sw_release`` as ``v1.2.3`` (with `` (alpha)`` / `` (beta)`` / `` (RC)``),
        None when absent or a development build (type byte below 64)."""
        value = self.info.get("ver_sw_release")
        if not isinstance(value, int) or isinstance(value, bool):
            return None
        kind = value & 0xFF
        if kind < 64:
            return None
        suffix = (" (alpha)" if kind < 128 else " (beta)" if kind < 192
                  else " (RC)" if kind < 255 else "")
        return f"v{(value >> 24) & 0xFF}.{(value >> 16) & 0xFF}.{(value >> 8) & 0xFF}{suffix}"

