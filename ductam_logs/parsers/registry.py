"""The one typed registry of parsers, and format detection."""

from __future__ import annotations

import importlib
import stat
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Final

from ductam_logs.errors import ParseError
from ductam_logs.parsers.base import Parser

__all__ = ["PARSERS", "check_readable", "detect", "get_parser"]


class _Registry(Mapping[str, Parser]):
    """Read-only ``name -> Parser`` whose parser modules are imported on first use.

    Each entry names the module and class of one parser; the module (and what it imports:
    rosbags, the CSV readers...) is imported when the entry is first read, and every read
    makes a parser (parsers hold no state). Loading a ULog thus never imports the ROS or CSV
    parsers, since detection stops at the first parser that recognises the file. Iteration
    order is the registration order (detection's order).
    """

    def __init__(self, entries: tuple[tuple[str, str, str], ...]) -> None:
        self._entries = {name: (module, cls) for name, module, cls in entries}

    def __getitem__(self, name: str) -> Parser:
        module, cls = self._entries[name]  # KeyError for an unknown name
        parser: Parser = getattr(importlib.import_module(module), cls)()
        if parser.name != name:
            raise TypeError(f"{module}.{cls} is named {parser.name!r}, registered as {name!r}")
        return parser

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)


_P = "ductam_logs.parsers."

#: Every format ductam-logs reads, by name. Order matters for detection: first sniff wins.
PARSERS: Final[Mapping[str, Parser]] = _Registry((
    ("ulog", _P + "ulog.parser", "ULogParser"),
    ("rosbag", _P + "ros.bag", "RosbagParser"),
    ("mcap", _P + "ros.mcap_json", "McapJsonParser"),
    ("vicon-csv", _P + "csv.vicon", "ViconCsvParser"),
    ("motive-csv", _P + "csv.motive", "MotiveCsvParser"),
    ("force-csv", _P + "csv.force", "ForceCsvParser"),
))


def get_parser(name: str) -> Parser:
    """The parser called ``name``; ParseError listing the known names otherwise."""
    try:
        return PARSERS[name]
    except KeyError as err:
        raise ParseError(name, f"unknown format; known: {', '.join(PARSERS)}") from err


def check_readable(path: Path) -> None:
    """Refuse what is not a regular file or a directory before anything opens it.

    A FIFO blocks the reader forever, a socket cannot be read, ``/dev/zero`` never ends: none
    is a log. Symbolic links are followed (their target is checked).

    Raises:
        ParseError: the path does not exist or is a FIFO, socket or device.
    """
    try:
        mode = path.stat().st_mode
    except OSError as err:
        if isinstance(err, FileNotFoundError):
            raise ParseError(path, "no such file or directory") from err
        raise ParseError(path, f"cannot read: {err.strerror or err}") from err
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "special")
        raise ParseError(path, f"is {kind}, not a regular file or directory; not read")


def detect(path: Path) -> Parser:
    """The parser whose ``sniff`` accepts ``path``.

    Raises:
        ParseError: the path does not exist, is not a regular file or directory, is empty, or
            no parser recognises it.
    """
    check_readable(path)
    if path.is_file() and path.stat().st_size == 0:
        raise ParseError(path, "file is empty")
    for parser in PARSERS.values():
        if parser.sniff(path):
            return parser
    raise ParseError(path, f"unrecognised format (tried {', '.join(PARSERS)})")
