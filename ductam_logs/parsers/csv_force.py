"""force-rig CSV (digital scale, thrust stand) (scaffold: being implemented)."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import SourceData
from ductam_logs.parsers.base import ParseOptions


class ForceCsvParser:
    """force-rig CSV (digital scale, thrust stand)."""

    name = "force-csv"
    description = "force-rig CSV (digital scale, thrust stand)"
    suffixes: tuple[str, ...] = (".csv", )

    def sniff(self, path: Path) -> bool:
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        raise ParseError(path, "force-csv parser not implemented yet")
