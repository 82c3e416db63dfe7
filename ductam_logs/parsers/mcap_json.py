"""non-ROS MCAP (JSON / Foxglove schemas) (scaffold: being implemented)."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import SourceData
from ductam_logs.parsers.base import ParseOptions


class McapJsonParser:
    """non-ROS MCAP (JSON / Foxglove schemas)."""

    name = "mcap"
    description = "non-ROS MCAP (JSON / Foxglove schemas)"
    suffixes: tuple[str, ...] = (".mcap", )

    def sniff(self, path: Path) -> bool:
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        raise ParseError(path, "mcap parser not implemented yet")
