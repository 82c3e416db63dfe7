"""Reading a PX4 ULog file with pyulog, and checking how its last message ends.

:func:`read_ulog` reads the file once into memory (the bytes also give the size and sha256 of
the source), lets pyulog parse the wanted topics from memory, turns every pyulog failure into a
one-line :class:`~ductam_logs.errors.ParseError`, captures what pyulog prints about corruption
(instead of letting it reach stdout) and finds where the last complete message ends, so that a
truncated file can be reported with the number of bytes lost.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import struct
import sys
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from ductam_logs.errors import ParseError

__all__ = ["ULOG_MAGIC", "TailCheck", "ULogRead", "find_tail", "has_ulog_magic", "read_ulog"]

#: The first 7 bytes of every ULog file ("ULog" + 0x01 0x12 0x35).
ULOG_MAGIC: Final = b"ULog\x01\x12\x35"
#: Header length: magic, version byte, uint64 start timestamp (us).
HEADER_BYTES: Final = 16

#: pyulog prints to stdout; its output is captured by swapping ``sys.stdout`` for a proxy that
#: keeps the parsing thread's writes and passes every other thread's on; parses take turns.
_PYULOG_LOCK: Final = threading.Lock()
#: Message types of the definitions section (before the first data-section message).
_DEFINITION_TYPES: Final = frozenset(b"BFIMPQ")
#: ULog message types of the specification (B, F, I, M, P, Q, A, R, D, L, C, S, O).
_KNOWN_TYPES: Final = frozenset(b"BFIMPQARDLCSO")
_SYNC_MAGIC: Final = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
_HEADER = struct.Struct("<HB")
#: Messages a tail anchor must be followed by (or the end) to count as a real message start.
_ANCHOR_MESSAGES: Final = 8
_ANCHOR_TRIES: Final = 40
#: How far from the end anchors are looked for (bytes); beyond it the whole file is walked.
_ANCHOR_WINDOW: Final = 1 << 18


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
        last_type: type letter of the incomplete last message (``""`` if complete).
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
    """A parsed ULog and facts about the file.

    Attributes:
        ulog: the :class:`pyulog.ULog` object (only the wanted topics are loaded).
        size_bytes / sha256: of the whole file.
        tail: where the last complete message ends.
        pyulog_output: what pyulog printed while parsing (corruption warnings), one line each.
        stopped_at: byte offset where pyulog stopped reading (the file size unless it gave up
            early, e.g. on a data message it cannot place in time).
    """

    ulog: Any
    size_bytes: int
    sha256: str
    tail: TailCheck
    pyulog_output: tuple[str, ...]
    stopped_at: int

    @property
    def unread_bytes(self) -> int:
        """Bytes after the point where pyulog stopped (0 when it read to the end)."""
        return max(0, self.size_bytes - self.stopped_at)


def _walk(buf: bytes, start: int) -> tuple[int, int, str] | None:
    """Follow message headers from ``start``: (end of the last complete message, complete
    messages walked, type letter of an incomplete last message or ``""``).

    Returns None when a header with an unknown type or zero size is met (then ``start`` is not
    a message boundary, or the file is corrupt there).
    """
    n = len(buf)
    pos = start
    count = 0
    unpack = _HEADER.unpack_from
    while pos + 3 <= n:
        size, msg_type = unpack(buf, pos)
        if msg_type not in _KNOWN_TYPES or size == 0:
            return None
        if pos + 3 + size > n:
            return (pos, count, chr(msg_type))
        pos += 3 + size
        count += 1
    if pos < n:  # 1 or 2 stray bytes: a header cut short
        return (pos, count, "?")
    return (pos, count, "")


def _appended_offset(buf: bytes) -> int:
    """The last appended-data offset of the flag-bits message, or 0 (none / no B message)."""
    if len(buf) < HEADER_BYTES + 3 + 40:
        return 0
    size, msg_type = _HEADER.unpack_from(buf, HEADER_BYTES)
    if msg_type != ord("B") or size < 40:
        return 0
    offsets = struct.unpack_from("<3Q", buf, HEADER_BYTES + 3 + 16)
    valid = [o for o in offsets if HEADER_BYTES < o < len(buf)]
    return max(valid, default=0)


def _anchors(buf: bytes, pattern: bytes, offset: int) -> list[int]:
    """Up to a few message starts near the end: occurrences of ``pattern`` minus ``offset``
    within the last :data:`_ANCHOR_WINDOW` bytes."""
    found: list[int] = []
    end = len(buf)
    lowest = max(HEADER_BYTES, end - _ANCHOR_WINDOW)
    while len(found) < _ANCHOR_TRIES:
        idx = buf.rfind(pattern, lowest, end)
        if idx < 0:
            break
        if idx - offset >= HEADER_BYTES:
            found.append(idx - offset)
        end = idx + len(pattern) - 1
    return found


def find_tail(buf: bytes, data_msg_ids: Sequence[int]) -> TailCheck:
    """Where the last complete ULog message of ``buf`` ends.

    Walking every header from the start costs about a third of pyulog's own parse, so the walk
    starts from an anchor near the end: the last data message of one of ``data_msg_ids``, or
    the last sync message (a candidate counts when at least 8 well-formed messages follow it).
    Without a usable anchor the file is walked from its start (or from the last appended-data
    offset). When the walk meets bytes that are not messages (corruption that pyulog
    resynchronised over) nothing is claimed.
    """
    n = len(buf)
    floor = _appended_offset(buf)
    patterns = [(b"D" + struct.pack("<H", msg_id), 2) for msg_id in data_msg_ids[:2]]
    patterns.append((b"\x08\x00S" + _SYNC_MAGIC, 0))
    for pattern, offset in patterns:
        for start in _anchors(buf, pattern, offset):
            if start < floor:
                break
            walked = _walk(buf, start)
            if walked is not None and walked[1] >= _ANCHOR_MESSAGES:
                return TailCheck(True, walked[0], n, walked[2])
    walked = _walk(buf, floor or HEADER_BYTES)
    if walked is None:
        return TailCheck(False, n, n)
    return TailCheck(True, walked[0], n, walked[2])


def definitions_end(buf: bytes) -> int | None:
    """Byte offset where the definitions section stops being well-formed, or None when it is.

    pyulog's definition reader resynchronises byte by byte over junk (about 1 s per MB: a
    1 GB file of zeros after the magic takes 20 minutes), so the section is walked here first
    (a few microseconds per message) and pyulog is given only the bytes before the first header
    with an unknown type or zero size. None: the walk reached a data-section message (the
    section is fine) or the end of the file.
    """
    n = len(buf)
    pos = HEADER_BYTES
    unpack = _HEADER.unpack_from
    while pos + 3 <= n:
        size, msg_type = unpack(buf, pos)
        if msg_type not in _KNOWN_TYPES or size == 0:
            return pos
        if msg_type not in _DEFINITION_TYPES:
            return None
        pos += 3 + size
    return None


class _ThreadStdout:
    """``sys.stdout`` while pyulog parses: the parsing thread's writes go to ``capture``, every
    other thread's to the real stdout (nothing another thread prints is swallowed)."""

    def __init__(self, real: Any, capture: io.StringIO) -> None:
        self._real = real
        self._capture = capture
        self._owner = threading.get_ident()

    def write(self, text: str) -> int:
        if threading.get_ident() == self._owner:
            return self._capture.write(text)
        return int(self._real.write(text))

    def flush(self) -> None:
        if threading.get_ident() != self._owner:
            self._real.flush()

    def isatty(self) -> bool:
        return bool(self._real.isatty())

    def __getattr__(self, name: str) -> Any:  # encoding, fileno, ... of the real stdout
        return getattr(self._real, name)


@contextlib.contextmanager
def _stdout_of_this_thread(capture: io.StringIO) -> Iterator[None]:
    real = sys.stdout
    sys.stdout = _ThreadStdout(real, capture)
    try:
        yield
    finally:
        sys.stdout = real


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split())[:300]


class _Capture(io.StringIO):
    """Collects pyulog's prints."""


class _TrackedBytes(io.BytesIO):
    """The file's bytes for pyulog; remembers where pyulog stopped reading when it closes."""

    stopped_at: int = -1

    def close(self) -> None:
        if not self.closed:
            self.stopped_at = self.tell()
        super().close()


def read_ulog(path: Path, topics: Sequence[str]) -> ULogRead:
    """Parse ``path`` with pyulog, loading only ``topics``.

    Raises:
        ParseError: the file cannot be opened, is empty, is not a ULog, or pyulog fails on it.
    """
    from pyulog import ULog
    from pyulog.exceptions import ULogException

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
    out = _Capture()
    junk_at = definitions_end(buf)
    handle = _TrackedBytes(buf if junk_at is None else buf[:junk_at])
    try:
        with _PYULOG_LOCK, _stdout_of_this_thread(out):
            ulog = ULog(handle, message_name_filter_list=list(topics),
                        disable_str_exceptions=True)
    except ULogException as err:
        raise ParseError(path, f"pyulog cannot read it: {_one_line(err)}") from err
    except RecursionError as err:
        raise ParseError(path, "a message format contains itself (nested types recurse)") from err
    except (struct.error, ValueError, KeyError, IndexError, TypeError, OverflowError,
            AttributeError, UnicodeDecodeError, EOFError) as err:
        raise ParseError(path, f"pyulog failed ({type(err).__name__}: {_one_line(err)})") from err
    ids = sorted(((len(d.data["timestamp"]), d.msg_id) for d in ulog.data_list
                  if "timestamp" in d.data), reverse=True)
    tail = find_tail(buf, [msg_id for _, msg_id in ids])
    lines = tuple(dict.fromkeys(line.strip() for line in out.getvalue().splitlines()
                                if line.strip()))
    stopped = handle.stopped_at if handle.stopped_at >= 0 else len(buf)
    if junk_at is not None:
        stopped = min(stopped, junk_at)
        lines = (*lines, f"definitions section: no valid message header at byte {junk_at}; "
                 f"the {len(buf) - junk_at} bytes from there are not read")
    return ULogRead(ulog, len(buf), hashlib.sha256(buf).hexdigest(), tail, lines,
                    stopped)
