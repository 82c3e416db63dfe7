"""Atomic file output for every writer of the package (reports, trial storage, simulator files).

A file is written to a temporary name in its target's directory, flushed to disk (``fsync``) and
renamed onto the target with :func:`os.replace`, so a reader (a browser, the next campaign run, a
loader) sees the old file or the complete new one, never half of one. On any failure, the
temporary file (or directory) is removed and the target is left untouched.

Temporary names are ``.NAME.HOST-PID.RANDOM.tmp`` (:func:`temp_prefix`), so a later run can tell
the leftovers of a killed process (its PID gone on this host) from a live writer's and remove
them (``campaign.remove_stale_temp_files``); a normal failure removes its own temporary at once.

The error raised for an ``OSError`` is the caller's choice (the simulator passes ``SimError``);
the default is :class:`~ductam_logs.errors.OutputError`. Exceptions other than ``OSError`` (a bug
in a write callback) propagate unchanged after the clean-up.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from ductam_logs.errors import DuctamError, OutputError

__all__ = ["atomic_dir", "atomic_path", "temp_host", "temp_prefix", "write_atomic",
           "write_bytes_atomic", "write_text_atomic"]

#: Mode of written files: ``mkstemp`` makes 0600 files; outputs are meant to be shared.
FILE_MODE = 0o644


def temp_host() -> str:
    """This host's name as it appears in temporary file names (letters, digits, ``_``)."""
    return "".join(c if c.isascii() and c.isalnum() else "_" for c in socket.gethostname()
                   ) or "host"


def temp_prefix(name: str) -> str:
    """Prefix of the temporary file or directory for output ``name``: ``.NAME.HOST-PID.``."""
    return f".{name}.{temp_host()}-{os.getpid()}."


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _reason(err: OSError) -> str:
    return str(err.strerror or err)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str],
                error: type[DuctamError] = OutputError) -> Iterator[Path]:
    """Yield a temporary path next to ``target``; when the block ends without an exception the
    file is synced and renamed onto ``target``. Any exception removes the temporary file.

    Raises:
        error: the directory cannot be created or the file cannot be written (naming ``target``
            and the system's reason).
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=temp_prefix(target.name),
                                        suffix=".tmp")
        os.close(fd)
    except OSError as err:
        raise error(target, f"cannot create output: {_reason(err)}") from err
    tmp = Path(tmp_name)
    try:
        try:
            yield tmp
            os.chmod(tmp, FILE_MODE)
            _fsync(tmp)
            os.replace(tmp, target)
        except OSError as err:
            raise error(target, f"cannot write output: {_reason(err)}") from err
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_dir(target: str | os.PathLike[str],
               error: type[DuctamError] = OutputError) -> Iterator[Path]:
    """Yield a temporary directory next to ``target``, filled by the block; on success an
    existing ``target`` directory is removed and the temporary one renamed onto it.

    Raises:
        error: the parent cannot be written or the rename fails.
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=temp_prefix(target.name),
                                    suffix=".tmp"))
    except OSError as err:
        raise error(target, f"cannot create output: {_reason(err)}") from err
    try:
        try:
            yield tmp
            os.chmod(tmp, 0o755)
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            os.replace(tmp, target)
        except OSError as err:
            raise error(target, f"cannot write output: {_reason(err)}") from err
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_atomic(target: str | os.PathLike[str], write: Callable[[Path], None],
                 error: type[DuctamError] = OutputError) -> Path:
    """Call ``write(tmp_path)``, then move ``tmp_path`` onto ``target``; returns ``target``."""
    with atomic_path(target, error) as tmp:
        write(tmp)
    return Path(target)


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes,
                       error: type[DuctamError] = OutputError) -> Path:
    """Write ``data`` to ``target`` atomically; returns ``target``."""
    def write(tmp: Path) -> None:
        tmp.write_bytes(data)

    return write_atomic(target, write, error)


def write_text_atomic(target: str | os.PathLike[str], text: str,
                      error: type[DuctamError] = OutputError) -> Path:
    """Write ``text`` as UTF-8 to ``target`` atomically (line ends as given); returns ``target``."""
    return write_bytes_atomic(target, text.encode("utf-8"), error)
