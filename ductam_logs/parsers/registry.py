"""The one typed registry of parsers, and format detection."""

from __future__ import annotations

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

__all__ = ["PARSERS", "detect", "get_parser"]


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


def detect(path: Path) -> Parser:
    """The parser whose ``sniff`` accepts ``path``.

    Raises:
        ParseError: the path does not exist, is empty, or no parser recognises it.
    """
    if not path.exists():
        raise ParseError(path, "no such file or directory")
    if path.is_file() and path.stat().st_size == 0:
        raise ParseError(path, "file is empty")
    for parser in PARSERS.values():
        if parser.sniff(path):
            return parser
    raise ParseError(path, f"unrecognised format (tried {', '.join(PARSERS)})")
