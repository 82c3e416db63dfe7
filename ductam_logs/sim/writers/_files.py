"""The simulator's atomic file output: :mod:`ductam_logs.atomic` raising :class:`SimError`."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from ductam_logs import atomic
from ductam_logs.errors import SimError

__all__ = ["atomic_dir", "atomic_path", "write_bytes_atomic", "write_text_atomic"]


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """:func:`ductam_logs.atomic.atomic_path`; raises :class:`SimError` if it cannot write."""
    with atomic.atomic_path(target, SimError) as tmp:
        yield tmp


@contextlib.contextmanager
def atomic_dir(target: str | os.PathLike[str]) -> Iterator[Path]:
    """:func:`ductam_logs.atomic.atomic_dir`; raises :class:`SimError` if it cannot write."""
    with atomic.atomic_dir(target, SimError) as tmp:
        yield tmp


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically; returns ``target``.

    Raises:
        SimError: the file cannot be written.
    """
    return atomic.write_bytes_atomic(target, data, SimError)


def write_text_atomic(target: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8, line ends as given) to ``target`` atomically; returns ``target``.

    Raises:
        SimError: the file cannot be written.
    """
    return atomic.write_text_atomic(target, text, SimError)
