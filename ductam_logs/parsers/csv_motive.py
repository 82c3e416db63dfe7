"""OptiTrack Motive CSV export (format 1.21, 1.23+) (scaffold: being implemented)."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import SourceData
from ductam_logs.parsers.base import ParseOptions


class MotiveCsvParser:
    """OptiTrack Motive CSV export (format 1.21, 1.23+)."""

    name = "motive-csv"
    description = "OptiTrack Motive CSV export (format 1.21, 1.23+)"
    suffixes: tuple[str, ...] = (".csv", )

    def sniff(self, path: Path) -> bool:
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        raise ParseError(path, "motive-csv parser not implemented yet")
