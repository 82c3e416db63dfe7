"""The parser Protocol, its options, and helpers every parser shares."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.trial import SourceData, VehicleParams

__all__ = ["ParseOptions", "Parser", "file_digest", "source_id_for"]


@dataclass(frozen=True)
class ParseOptions:
    """How to read one source. Every field has a default that reads a bare file sensibly.

    Attributes:
        source_id: id of the source in the trial (default: the file name).
        role: what the source is in the trial (``flight_log``, ``mocap``, ``onboard``, ``rig``).
        frame: the source's axis convention; None = the parser's documented default
            (ULog: ``ned_flip``; Motive: ``y_up``; Vicon, ROS: ``enu``).
        bodies: names in the source (mocap subject, ROS topic or child frame) to trial body
            names; e.g. ``{"DuctAM": "vehicle"}``. Unlisted names keep their own name, except
            that a source with a single pose body maps it to the vehicle.
        topics: if not empty, only these topics / sections / subjects are read.
        vehicle: channel mapping (which outputs/ESCs are ducts) and vehicle parameters.
        use_header_stamp: ROS: take ``header.stamp`` (default) rather than the log time.
        rotation: Vicon Tracker rotation columns: ``"helical"`` (rotation vector, default)
            or ``"euler_xyz"``.
        clock_offset_s: ``t_trial = t_source_s + clock_offset_s``; None = minus the source's
            first timestamp (each source starts at 0).
    """

    source_id: str | None = None
    role: str = ""
    frame: FrameConvention | None = None
    bodies: Mapping[str, str] = field(default_factory=dict)
    topics: tuple[str, ...] = ()
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    use_header_stamp: bool = True
    rotation: str = "helical"
    clock_offset_s: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "bodies", dict(self.bodies))
        object.__setattr__(self, "topics", tuple(self.topics))


@runtime_checkable
class Parser(Protocol):
    """A file format. Instances are registered in :data:`ductam_logs.parsers.PARSERS`.

    ``sniff`` must be cheap (magic bytes, first lines) and never raise for unreadable input;
    ``parse`` raises :class:`~ductam_logs.errors.ParseError` when nothing can be read and
    otherwise returns what it could read, with the problems as data-quality issues.
    """

    @property
    def name(self) -> str:
        """Registry key, e.g. ``"ulog"``."""
        ...

    @property
    def description(self) -> str:
        """One line for ``--help`` and docs."""
        ...

    @property
    def suffixes(self) -> tuple[str, ...]:
        """Usual file suffixes (lower case, with dot); a directory parser lists ``("/",)``."""
        ...

    def sniff(self, path: Path) -> bool:
        """True when ``path`` looks like this format."""
        ...

    def parse(self, path: Path, options: ParseOptions) -> SourceData:
        """Read ``path`` into streams on the trial clock."""
        ...


def file_digest(path: Path) -> tuple[int, str]:
    """(size in bytes, sha256 hex) of a file, or of all files of a directory in name order."""
    h = hashlib.sha256()
    size = 0
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for p in files:
        with p.open("rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
                size += len(chunk)
    return size, h.hexdigest()


def source_id_for(path: Path, options: ParseOptions) -> str:
    """The source id: the option if given, else the file (or directory) name."""
    return options.source_id or path.name
