"""Read what is readable of a damaged ROS 2 sqlite3 storage file (``.db3``).

rosbag2's sqlite3 storage has tables ``topics(id, name, type, serialization_format, ...)``,
``messages(id, topic_id, timestamp, data)`` and, from bag version 8 on,
``message_definitions(topic_type, encoding, encoded_message_definition, ...)``. When SQLite
reports the file as malformed, the messages are read in blocks of ids; a block that fails is
skipped and counted, the others are kept.
"""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["SqliteScan", "scan_sqlite"]

_BLOCK = 256


@dataclass
class SqliteScan:
    """Topics, definitions and messages read from one ``.db3`` (mutable while scanning)."""

    topics: dict[int, tuple[str, str]] = field(default_factory=dict)  # id -> (name, type)
    definitions: dict[str, str] = field(default_factory=dict)         # type -> ros2msg text
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # topic id, ns, raw
    failed_blocks: int = 0
    first_error: str = ""


def scan_sqlite(path: Path) -> SqliteScan:
    """Read ``path`` block by block.

    Raises:
        sqlite3.DatabaseError: not even the topics table can be read.
    """
    scan = SqliteScan()
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        for tid, name, typ in con.execute("SELECT id, name, type FROM topics"):
            scan.topics[int(tid)] = (str(name), str(typ))
        try:
            for typ, enc, text in con.execute(
                    "SELECT topic_type, encoding, encoded_message_definition "
                    "FROM message_definitions"):
                if enc == "ros2msg" and text:
                    scan.definitions[str(typ)] = str(text)
        except sqlite3.DatabaseError:
            pass  # bags before version 8 have no definitions table
        try:
            lo, hi = con.execute("SELECT MIN(id), MAX(id) FROM messages").fetchone()
        except sqlite3.DatabaseError as err:
            scan.failed_blocks, scan.first_error = 1, str(err)
            return scan
        if lo is None:
            return scan
        for start in range(int(lo), int(hi) + 1, _BLOCK):
            try:
                rows = con.execute(
                    "SELECT topic_id, timestamp, data FROM messages WHERE id BETWEEN ? AND ? "
                    "ORDER BY id", (start, start + _BLOCK - 1)).fetchall()
            except sqlite3.DatabaseError as err:
                scan.failed_blocks += 1
                scan.first_error = scan.first_error or str(err)
                continue
            scan.messages.extend((int(t), int(ts), bytes(d)) for t, ts, d in rows)
    finally:
        con.close()
    return scan
