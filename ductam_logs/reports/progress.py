"""Progress on stderr: plain lines (``[3/12] cart-duct ok 1.2 s``), a ``\\r`` bar on a terminal.

No dependency: a bar is drawn only when the stream is a TTY; in logs and CI every finished item is
one plain line. ``quiet`` prints nothing; ``verbose`` adds a detail line per item.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from ductam_logs.errors import terminal_text

__all__ = ["Progress"]


class Progress:
    """Counts finished items of a known total and reports each one.

    Args:
        total: number of items.
        label: what is counted (shown on the bar).
        quiet: print nothing.
        verbose: print the detail text of every item too.
        stream: where to write (default ``sys.stderr``).
    """

    def __init__(self, total: int, label: str = "", quiet: bool = False, verbose: bool = False,
                 stream: TextIO | None = None) -> None:
        self.total = max(total, 0)
        self.label = label
        self.quiet = quiet
        self.verbose = verbose
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.started = time.perf_counter()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar_shown = False

    def _clear_bar(self) -> None:
        if self._bar_shown:
            self.stream.write("\r\x1b[2K")
            self._bar_shown = False

    def step(self, name: str, status: str = "ok", detail: str = "") -> None:
        """One item finished: ``name`` with ``status`` (ok, error, cached, ...)."""
        self.done += 1
        if self.quiet:
            return
        self._clear_bar()
        width = len(str(self.total))
        self.stream.write(f"[{self.done:>{width}}/{self.total}] {terminal_text(name)} "
                          f"{terminal_text(status)}\n")
        if self.verbose and detail:
            self.stream.write(f"    {terminal_text(detail)}\n")
        if self._tty and self.done < self.total:
            frac = self.done / self.total if self.total else 1.0
            filled = round(30 * frac)
            elapsed = time.perf_counter() - self.started
            self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] "
                              f"{self.done}/{self.total} {elapsed:.0f} s")
            self._bar_shown = True
        self.stream.flush()

    def message(self, text: str) -> None:
        """A free line (not counted), unless quiet."""
        if self.quiet:
            return
        self._clear_bar()
        self.stream.write(terminal_text(text) + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Remove the bar (call at the end)."""
        if not self.quiet:
            self._clear_bar()
            self.stream.flush()
