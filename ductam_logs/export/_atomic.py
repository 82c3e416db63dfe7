"""Atomic output of the exporters: write a temporary file next to the target, then rename it.

Kept local (the export layer may not import the reports layer) with the same signature as the
reports' helper, so the exporters can switch to a model-level helper with one import line.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from ductam_logs.errors import ReportError

__all__ = ["write_atomic"]


def write_atomic(path: Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` then rename ``tmp_path`` onto ``path``; returns ``path``.

    Raises:
        ReportError: the directory cannot be created or the file cannot be written.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.close(fd)
    except OSError as err:
        raise ReportError(path, f"cannot create output: {err.strerror or err}") from err
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as err:
        raise ReportError(path, f"cannot write output: {err.strerror or err}") from err
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
