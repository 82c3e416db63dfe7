"""Reading a PX4 ULog file with our reader, and how its last message ends.

:func:`read_ulog` reads the file once into memory (the bytes also give the size and sha256 of
the source), reads the wanted topics with :func:`~ductam_logs.parsers.ulog.reader.read_ulog_bytes`
and turns every failure into a one-line :class:`~ductam_logs.errors.ParseError`. The reader
walks every message header, so it knows where the last complete message ends: a truncated
file is reported with the number of bytes lost (:class:`TailCheck`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.parsers.ulog.formats import NestingError
from ductam_logs.parsers.ulog.reader import ULogError, read_ulog_bytes
from ductam_logs.parsers.ulog.records import ULogFile
from ductam_logs.parsers.ulog.wire import HEADER_BYTES, ULOG_MAGIC

__all__ = ["HEADER_BYTES", "ULOG_MAGIC", "TailCheck", "ULogRead", "has_ulog_magic",
           "read_ulog"]


def has_ulog_magic(path: Path) -> bool:
    """True when ``path`` is a readable file starting with the ULog magic bytes."""
    try:
        with path.open("rb") as fh:
            return fh.read(len(ULOG_MAGIC)) == ULOG_MAGIC
    except OSError:
        return False


@dataclass(frozen=True)
class TailCheck:
    """How the message sequence ends.

    Attributes:
        checked: False when no reliable message boundary could be found (then nothing is said).
        end_offset: byte offset just after the last complete message.
        file_size: size of the file in bytes.
        last_type: type letter of the incomplete last message (``""`` if complete, ``"?"``
            for a header cut short).
    """

    checked: bool
    end_offset: int
    file_size: int
    last_type: str = ""

    @property
    def truncated(self) -> bool:
        return self.checked and self.end_offset < self.file_size

    @property
    def bytes_lost(self) -> int:
        return self.file_size - self.end_offset if self.truncated else 0


@dataclass(frozen=True, eq=False)
class ULogRead:
    """A read ULog and facts about the file.

    Attributes:
        log: what the reader read (only the wanted topics' rows are gathered).
        size_bytes / sha256: of the whole file.
        tail: where the last complete message ends.
    """

    log: ULogFile
    size_bytes: int
    sha256: str
    tail: TailCheck

    @property
    def skipped_bytes(self) -> int:
        """Bytes that are not readable messages (skipped while resynchronising)."""
        return self.log.skipped_bytes


def read_ulog(path: Path, topics: Sequence[str]) -> ULogRead:
    """Read ``path``, gathering only ``topics``.

    Raises:
        ParseError: the file cannot be opened, is empty, is not a ULog, or cannot be read at
            all (an unknown incompatible flag, a format that contains itself).
    """
    try:
        buf = path.read_bytes()
    except OSError as err:
        raise ParseError(path, f"cannot read file ({err.strerror or err})") from err
    if not buf:
        raise ParseError(path, "file is empty")
    if not buf.startswith(ULOG_MAGIC):
        raise ParseError(path, "not a ULog file (no 'ULog' magic bytes at the start)")
    if len(buf) < HEADER_BYTES:
        raise ParseError(path, f"ULog header cut short ({len(buf)} of {HEADER_BYTES} bytes)")
    try:
        log = read_ulog_bytes(buf, topics)
    except NestingError as err:
        raise ParseError(path, "a message format contains itself (nested types recurse)"
                         ) from err
    except ULogError as err:
        raise ParseError(path, f"cannot read it: {err}") from err
    tail = TailCheck(True, log.end_offset, len(buf), log.last_type)
    return ULogRead(log, len(buf), hashlib.sha256(buf).hexdigest(), tail)
