"""Constants of the PX4 ULog file format (PX4 docs, "ULog File Format"), shared by the reader.

A file is a 16-byte header (magic ``ULog\\x01\\x12\\x35``, version byte, uint64 start time in
us) followed by messages, each ``uint16 size`` (payload bytes, little-endian), ``uint8 type``
and the payload. The definitions section holds ``B`` (flag bits, first), ``F`` (formats), ``I``
(info), ``M`` (info multiple), ``P`` (parameters) and ``Q`` (parameter defaults); it ends at
the first ``A`` (add logged topic), ``L`` or ``C`` (logged strings). The data section adds
``R`` (remove logged topic), ``D`` (data), ``S`` (sync) and ``O`` (dropout).
"""

from __future__ import annotations

import struct
from types import MappingProxyType
from typing import Final

__all__ = [
    "BASIC_TYPES", "DATA_TYPES", "DEFINITION_TYPES", "HEADER_BYTES", "KNOWN_TYPES",
    "MAX_PAYLOAD", "SECTION_END_TYPES", "SYNC_MAGIC", "ULOG_MAGIC",
]

#: The first 7 bytes of every ULog file ("ULog" + 0x01 0x12 0x35).
ULOG_MAGIC: Final = b"ULog\x01\x12\x35"
#: Header length: magic, version byte, uint64 start timestamp (us).
HEADER_BYTES: Final = 16
#: Payload of a sync ``S`` message.
SYNC_MAGIC: Final = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
#: Largest payload a message can carry (its size field is a uint16).
MAX_PAYLOAD: Final = 0xFFFF

#: Message types of the specification (B, F, I, M, P, Q, A, R, D, L, C, S, O).
KNOWN_TYPES: Final = frozenset(b"BFIMPQARDLCSO")
#: Types of the definitions section.
DEFINITION_TYPES: Final = frozenset(b"BFIMPQ")
#: Types that end the definitions section (the first data-section message).
SECTION_END_TYPES: Final = frozenset(b"ALC")
#: Types handled in the data section.
DATA_TYPES: Final = frozenset(b"IMPQARDLCSO")

#: ULog scalar type -> (struct code, size in bytes, numpy dtype string). ``bool`` and
#: ``char`` fields of data messages are int8 columns (pyulog's convention, kept so that
#: callers see the same arrays).
BASIC_TYPES: Final = MappingProxyType({
    "int8_t": ("b", 1, "i1"), "uint8_t": ("B", 1, "u1"),
    "int16_t": ("h", 2, "<i2"), "uint16_t": ("H", 2, "<u2"),
    "int32_t": ("i", 4, "<i4"), "uint32_t": ("I", 4, "<u4"),
    "int64_t": ("q", 8, "<i8"), "uint64_t": ("Q", 8, "<u8"),
    "float": ("f", 4, "<f4"), "double": ("d", 8, "<f8"),
    "bool": ("?", 1, "i1"), "char": ("c", 1, "i1"),
})

HEADER: Final = struct.Struct("<HB")
U16: Final = struct.Struct("<H")
U64: Final = struct.Struct("<Q")
