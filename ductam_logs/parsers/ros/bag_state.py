"""What the bag readers share: a topic connection, the counts of one parse, the topics to read.

Used by :mod:`ductam_logs.parsers.ros.bag` (rosbags and the MCAP / SQLite scanners) and
:mod:`ductam_logs.parsers.ros.ros1_scan` (the damaged ROS 1 bag reader); it imports neither,
so the two never import each other in a circle.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

from ductam_logs.model.trial import DataQualityIssue
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.ros.messages import spec_for
from ductam_logs.parsers.ros.streams import TopicCollector

__all__ = ["Conn", "ReadState", "wanted_topics"]


@dataclass(frozen=True)
class Conn:
    """One topic connection as we need it (rosbags or our own scanners)."""

    topic: str
    msgtype: str
    announced: int


@dataclass
class ReadState:
    """Counts of one parse (mutable, local to the parse)."""

    read: Counter[str] = field(default_factory=Counter)
    issues: list[DataQualityIssue] = field(default_factory=list)
    storage: str = ""
    ros_version: int = 2
    start_ns: int | None = None
    end_ns: int | None = None


def wanted_topics(conns: Sequence[Conn], options: ParseOptions,
                  collector: TopicCollector) -> set[str]:
    """Topics to read: known types, restricted by ``options.topics`` (topics or TF frames)."""
    known = {c.topic for c in conns if spec_for(c.msgtype) is not None}
    if not options.topics:
        return known
    topics = {c.topic for c in conns}
    chosen = {t for t in options.topics if t in topics}
    frames = [t for t in options.topics if t not in topics and not t.startswith("/")]
    tf_topics = {c.topic for c in conns if (s := spec_for(c.msgtype)) and s.role == "tf"}
    if frames:
        chosen |= tf_topics
        collector.restrict_tf_frames(frames)
    return chosen & known
