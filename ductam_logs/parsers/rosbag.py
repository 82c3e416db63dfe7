"""ROS 1 bag, ROS 2 bag directory (sqlite3/mcap) or ROS 2 MCAP (scaffold: being implemented)."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.model.trial import SourceData
from ductam_logs.parsers.base import ParseOptions


class RosbagParser:
    """ROS 1 bag, ROS 2 bag directory (sqlite3/mcap) or ROS 2 MCAP."""

    name = "rosbag"
    description = "ROS 1 bag, ROS 2 bag directory (sqlite3/mcap) or ROS 2 MCAP"
    suffixes: tuple[str, ...] = (".bag", ".mcap", ".db3", "/", )

    def sniff(self, path: Path) -> bool:
        return False

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        raise ParseError(path, "rosbag parser not implemented yet")
