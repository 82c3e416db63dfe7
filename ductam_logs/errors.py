"""The one exception hierarchy of ductam-logs.

Every error the package raises on purpose derives from :class:`DuctamError`, with one subclass
per layer. Messages carry the offending path (or object) and value, so the CLI can print them as
one line, ``error: PATH: reason``, and exit with :attr:`DuctamError.exit_code`. Unknown
exceptions are not caught by the CLI and show a traceback. Every class pickles with its
attributes and message (errors cross process pools and Dask workers).
"""

from __future__ import annotations

import re
from os import PathLike

__all__ = [
    "CheckFailedError",
    "DuctamError",
    "MetricsError",
    "ModelError",
    "OutputError",
    "ParseError",
    "ReportError",
    "SimError",
    "UsageError",
    "excerpt",
    "terminal_text",
]


class DuctamError(Exception):
    """Root of all known ductam-logs errors.

    Args:
        where: the file, topic or parameter the error is about (shown first).
        reason: what is wrong, naming the offending value.
    """

    #: Process exit code the CLI uses for this error (2 = bad input, as evo does).
    exit_code: int = 2

    def __init__(self, where: str | PathLike[str], reason: str) -> None:
        self.where = str(where)
        self.reason = reason
        super().__init__(f"{self.where}: {reason}")

    def __reduce__(self) -> tuple[type[DuctamError], tuple[str, str], dict[str, object]]:
        # ``Exception`` pickles as ``cls(*self.args)``, and ``args`` holds the one formatted
        # message; rebuild from (where, reason) instead, so errors cross process pools and Dask
        # with their class, attributes and message (plus any attribute set later)
        return (type(self), (self.where, self.reason), dict(self.__dict__))


class ModelError(DuctamError):
    """A time series or metadata object does not satisfy the trial schema."""


class ParseError(DuctamError):
    """A file cannot be read at all (empty, junk, wrong format, unsupported version)."""


class MetricsError(DuctamError):
    """A metric was asked for with arguments that make no sense (not: data is missing)."""


class SimError(DuctamError):
    """Bad simulator parameters, unknown scenario or mode."""


class ReportError(DuctamError):
    """A report or recording cannot be written."""


class OutputError(DuctamError):
    """An output file or directory cannot be written (read-only, full disk, not a directory)."""


class UsageError(DuctamError):
    """The command line is inconsistent in a way argparse cannot see."""


class CheckFailedError(DuctamError):
    """One or more paper claims did not reproduce (exit code 1)."""

    exit_code = 1


#: C0 and C1 control characters and DEL (ANSI/OSC escapes start with ESC or a C1 code).
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def terminal_text(value: object) -> str:
    """``str(value)`` safe to print on a terminal as one line.

    Control characters (the ESC of ANSI/OSC sequences, NUL, CR, LF, tab, C1 codes) become their
    Python escapes (``\\x1b``, ``\\n``), so a hostile trial name or path can neither move the
    cursor, retitle the terminal nor split an ``error: PATH: reason`` line in two.
    """
    return _CONTROL.sub(lambda m: m.group(0).encode("unicode_escape").decode("ascii"),
                        str(value))


def excerpt(value: object, limit: int = 40) -> str:
    """A short escaped excerpt of file content for a message (at most ``limit`` characters).

    The rule for quoting a file that failed to parse: never more than this, control
    characters escaped, the rest cut and marked with an ellipsis.
    """
    text = terminal_text(value)
    return text if len(text) <= limit else text[: limit - 1] + "\u2026"
