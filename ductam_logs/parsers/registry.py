"""The one typed registry of parsers, and format detection."""

from __future__ import annotations

import stat
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Final

from ductam_logs.errors import ParseError
from ductam_logs.parsers.base import Parser
from ductam_logs.parsers.csv.force import ForceCsvParser
from ductam_logs.parsers.csv.motive import MotiveCsvParser
from ductam_logs.parsers.csv.vicon import ViconCsvParser
from ductam_logs.parsers.ros.bag import RosbagParser
from ductam_logs.parsers.ros.mcap_json import McapJsonParser
from ductam_logs.parsers.ulog.parser import ULogParser

__all__ = ["PARSERS", "check_readable", "detect", "get_parser"]


def _registry(*parsers: Parser) -> Mapping[str, Parser]:
    return MappingProxyType({p.name: p for p in parsers})


#: Every format ductam-logs reads, by name. Order matters for detection: first sniff wins.
PARSERS: Final[Mapping[str, Parser]] = _registry(
    ULogParser(),
    RosbagParser(),
    McapJsonParser(),
    ViconCsvParser(),
    MotiveCsvParser(),
    ForceCsvParser(),
)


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
