"""Payloads of the ULog key/value and text messages (``I``, ``M``, ``P``, ``Q``, ``L``, ``C``,
``O``, ``A``, ``B``), decoded to Python values.

A key/value payload is ``uint8 key_len``, ``key`` (``"type name"``, e.g. ``"char[8] sys_name"``
or ``"float MPC_XY_P"``) and the value: text for ``char[n]`` (UTF-8, undecodable bytes
dropped), the scalar for a basic type (its exact size), the raw bytes for anything else.
Every decoder raises :class:`MalformedMessageError` for a payload that does not fit; the reader
leaves such a message out and counts it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Final

from ductam_logs.parsers.ulog.records import Value
from ductam_logs.parsers.ulog.wire import BASIC_TYPES, SYNC_MAGIC, U16, U64

__all__ = ["MAX_TIME_US", "AddLogged", "FlagBits", "KeyValue", "MalformedMessageError",
           "add_logged", "dropout", "flag_bits", "info_multiple", "key_value", "logged",
           "parameter_default", "sync", "text"]


#: Latest time a logged string may carry (us since boot, 285 years): a larger one is junk.
MAX_TIME_US: Final = 1 << 53


class MalformedMessageError(ValueError):
    """A message whose payload does not fit its type."""


def text(raw: bytes) -> str:
    """Bytes as UTF-8 text, undecodable bytes dropped."""
    return raw.decode("utf-8", "ignore")


@dataclass(frozen=True)
class KeyValue:
    """A decoded key/value payload: declared type, key, value."""

    type: str
    key: str
    value: Value


_SCALARS = {name: struct.Struct("<" + code) for name, (code, _, _) in BASIC_TYPES.items()}


def key_value(payload: bytes) -> KeyValue:
    """An ``I`` / ``P`` payload (also the tail of ``M`` and ``Q``)."""
    if not payload:
        raise MalformedMessageError("empty key/value message")
    key_len = payload[0]
    if 1 + key_len > len(payload):
        raise MalformedMessageError("key longer than the message")
    key_bytes = payload[1:1 + key_len]
    if not key_bytes.isascii() or not key_bytes.decode("ascii").isprintable():
        raise MalformedMessageError("key is not printable text")  # junk, not a key
    parts = key_bytes.decode("ascii").split(" ")
    if len(parts) < 2:
        raise MalformedMessageError("key without a type")
    type_name, key = parts[0], parts[1]
    raw = payload[1 + key_len:]
    value: Value
    if type_name.startswith("char["):
        value = text(raw)
    elif type_name in _SCALARS:
        scalar = _SCALARS[type_name]
        if len(raw) != scalar.size:
            raise MalformedMessageError(f"{type_name} {key}: {len(raw)} value bytes")
        value = scalar.unpack(raw)[0]
    else:
        value = bytes(raw)
    return KeyValue(type_name, key, value)


def info_multiple(payload: bytes) -> tuple[bool, KeyValue]:
    """An ``M`` payload: (continues the previous value list, key/value)."""
    if not payload:
        raise MalformedMessageError("empty info-multiple message")
    return bool(payload[0]), key_value(payload[1:])


def parameter_default(payload: bytes) -> tuple[int, KeyValue]:
    """A ``Q`` payload: (default-type bits, key/value)."""
    if not payload:
        raise MalformedMessageError("empty parameter-default message")
    return payload[0], key_value(payload[1:])


@dataclass(frozen=True)
class FlagBits:
    """The ``B`` message: 8 compat and 8 incompat flag bytes, appended-data offsets."""

    compat: tuple[int, ...]
    incompat: tuple[int, ...]
    appended_offsets: tuple[int, ...]


def flag_bits(payload: bytes) -> FlagBits:
    if len(payload) < 40:
        raise MalformedMessageError(f"flag bits message of {len(payload)} bytes (40 expected)")
    offsets = list(struct.unpack_from("<3Q", payload, 16))
    while offsets and offsets[-1] == 0:
        offsets.pop()
    return FlagBits(tuple(payload[0:8]), tuple(payload[8:16]), tuple(offsets))


@dataclass(frozen=True)
class AddLogged:
    """An ``A`` message: instance, message id, topic name."""

    multi_id: int
    msg_id: int
    name: str


def add_logged(payload: bytes) -> AddLogged:
    if len(payload) < 4:
        raise MalformedMessageError("add-logged message too short")
    return AddLogged(payload[0], U16.unpack_from(payload, 1)[0], text(payload[3:]))


def logged(payload: bytes, tagged: bool) -> tuple[int, int, int, str]:
    """An ``L`` (untagged) or ``C`` payload: (level, tag or -1, timestamp us, text)."""
    head = 11 if tagged else 9
    if len(payload) < head:
        raise MalformedMessageError("logged message too short")
    tag = U16.unpack_from(payload, 1)[0] if tagged else -1
    t_us = U64.unpack_from(payload, head - 8)[0]
    if t_us >= MAX_TIME_US:
        raise MalformedMessageError("logged message dated beyond 2**53 us")  # junk
    return payload[0], tag, t_us, text(payload[head:])


def sync(payload: bytes) -> None:
    """An ``S`` payload: the sync magic."""
    if payload != SYNC_MAGIC:
        raise MalformedMessageError("sync message without the sync magic")


def dropout(payload: bytes) -> int:
    """An ``O`` payload: the duration in ms."""
    if len(payload) != 2:
        raise MalformedMessageError("dropout message not 2 bytes")
    return int(U16.unpack(payload)[0])
