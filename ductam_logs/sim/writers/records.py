"""What a writer reports about the file it wrote: format, role, body names and its clock."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

__all__ = ["FileClock", "WrittenFile"]


@dataclass(frozen=True)
class FileClock:
    """How a file's own times map to the sim clock: ``t_sim = t_source_s + offset_s``.

    Attributes:
        source_clock: the file's time base (``px4_boot_us``, ``vicon_frame``,
            ``ros_header_stamp_ns``, ``csv_seconds``), with ``t_source_s`` its value in s
            (us / 1e6; ``(Frame - 1) / rate``; ns / 1e9; the time column).
        offset_s: the offset above, s.
        first_sample_sim_s: sim time of the file's first time stamp (what a reader that starts
            each source at 0 maps to t = 0: the ULog header's start time = its earliest
            message; the MCAP's earliest header stamp; Vicon frame 1; the CSV's first row), s;
            None for an empty file.
        exact: integer forms of the offset where float64 seconds lose precision
            (e.g. ``{"offset_ns": ...}``), and other exact values.
        extra_offsets_s: other time bases in the same file (e.g. the MCAP log time), by name.
    """

    source_clock: str
    offset_s: float
    first_sample_sim_s: float | None
    exact: Mapping[str, int] = field(default_factory=lambda: MappingProxyType({}))
    extra_offsets_s: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class WrittenFile:
    """One written source file of a trial directory (what ``trial.toml`` lists).

    Attributes:
        name: file name inside the trial directory.
        format: parser registry name (``ulog``, ``vicon-csv``, ``rosbag``, ``force-csv``).
        role: ``flight_log`` | ``mocap`` | ``onboard`` | ``rig``.
        source_id: id of the source in the manifest.
        clock: the file's clock (ground truth only, never in the manifest).
        frame: manifest ``frame`` (None = the parser's default).
        bodies: manifest ``[sources.bodies]`` (source names to trial bodies).
        samples: messages / rows written, by topic or body.
    """

    name: str
    format: str
    role: str
    source_id: str
    clock: FileClock
    frame: str | None = None
    bodies: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    samples: Mapping[str, int] = field(default_factory=lambda: MappingProxyType({}))
