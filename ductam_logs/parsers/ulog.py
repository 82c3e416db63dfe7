"""PX4 ULog flight log (scaffold: being implemented)."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import SourceData
from ductam_logs.parsers.base import ParseOptions


class ULogParser:
    """PX4 ULog flight log."""

    name = "ulog"
    description = "PX4 ULog flight log"
    suffixes: tuple[str, ...] = (".ulg", )

    def sniff(self, path: Path) -> bool:
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        raise ParseError(path, "ulog parser not implemented yet")
