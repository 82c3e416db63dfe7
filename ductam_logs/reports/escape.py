"""Escaping of every string that reaches a report, and safe output file names.

Everything read from a file (topic, subject, marker and file names, log messages, manifest fields)
is data: it goes through :func:`esc` before it is put into HTML, and through :func:`mpl_text`
before it becomes a matplotlib label (where ``$`` would start mathtext).
"""

from __future__ import annotations

import html
import re
from pathlib import Path

from ductam_logs.errors import ReportError, excerpt, terminal_text

__all__ = ["esc", "excerpt", "inside", "mpl_text", "safe_name", "terminal_text"]

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
#: Control characters other than tab / LF / CR: never put into a page (NUL, ESC, C1 codes).
_HTML_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def esc(value: object) -> str:
    """``str(value)`` escaped for HTML text and double- or single-quoted attributes."""
    text = _HTML_CONTROL.sub(lambda m: f"\\x{ord(m.group(0)):02x}", str(value))
    return html.escape(text, quote=True)


def mpl_text(value: object, limit: int = 80) -> str:
    """A file string made safe for a matplotlib label: no mathtext, bounded length."""
    text = str(value).replace("\n", " ").replace("\r", " ")
    if len(text) > limit:
        text = text[: limit - 1] + "…"
    return text.replace("\\", "\\\\").replace("$", r"\$")


def safe_name(name: str, limit: int = 120) -> str:
    """A file-name stem from a trial name: ASCII letters, digits, ``. _ -`` only.

    Path separators, ``..`` and control characters cannot survive, so the result always names a
    file directly inside the output directory. Never empty.
    """
    stem = _UNSAFE.sub("_", name).strip("._") or "trial"
    return stem[:limit]


def inside(out_dir: Path, relative: str) -> Path:
    """``out_dir / relative``, refusing any path that would leave ``out_dir``.

    Raises:
        ReportError: the resolved path is not inside ``out_dir``.
    """
    root = out_dir.resolve()
    target = (root / relative).resolve()
    if target != root and root not in target.parents:
        raise ReportError(relative, f"output path leaves the output directory {root}")
    return target
