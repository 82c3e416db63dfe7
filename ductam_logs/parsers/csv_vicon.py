"""Vicon Nexus / Tracker CSV export (scaffold: being implemented)."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import SourceData
from ductam_logs.parsers.base import ParseOptions


class ViconCsvParser:
    """Vicon Nexus / Tracker CSV export."""

    name = "vicon-csv"
    description = "Vicon Nexus / Tracker CSV export"
    suffixes: tuple[str, ...] = (".csv", )

    def sniff(self, path: Path) -> bool:
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        raise ParseError(path, "vicon-csv parser not implemented yet")
