"""The trial manifest ``trial.toml`` (see docs/manifest.md), read with :mod:`tomllib`."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.trial import VEHICLE, Mode, Task, VehicleParams

__all__ = ["MANIFEST_NAME", "Manifest", "SourceEntry", "read_manifest"]

MANIFEST_NAME = "trial.toml"

_TOP_KEYS = {"name", "task", "mode", "vehicle_body", "objects", "notes", "vehicle", "setup",
             "sources"}
_SOURCE_KEYS = {"path", "format", "role", "id", "frame", "clock_offset_s", "use_header_stamp",
                "rotation", "topics", "bodies"}
_ROTATIONS = ("helical", "euler_xyz")


@dataclass(frozen=True)
class SourceEntry:
    """One ``[[sources]]`` table: a file of the trial and how to read it."""

    path: Path
    format: str | None = None
    role: str = ""
    id: str | None = None
    frame: FrameConvention | None = None
    clock_offset_s: float | None = None
    use_header_stamp: bool = True
    rotation: str = "helical"
    topics: tuple[str, ...] = ()
    bodies: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Manifest:
    """A parsed ``trial.toml``; paths are absolute."""

    path: Path
    name: str
    task: Task
    mode: Mode | None
    vehicle: VehicleParams
    vehicle_body: str
    objects: tuple[str, ...]
    notes: str
    sources: tuple[SourceEntry, ...]
    setup: Mapping[str, str] = field(default_factory=dict)


def _choice(path: Path, key: str, value: Any, enum: type[Any]) -> Any:
    try:
        return enum(value)
    except ValueError as err:
        valid = ", ".join(m.value for m in enum)
        raise ParseError(path, f"{key} = {value!r} is not one of: {valid}") from err


def _typed(path: Path, key: str, value: Any, kind: type | tuple[type, ...]) -> Any:
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise ParseError(path, f"{key} = {value!r} should be a {names}")
    return value


def _vehicle(path: Path, table: Any) -> VehicleParams:
    _typed(path, "vehicle", table, dict)
    known = {f.name: f for f in fields(VehicleParams)}
    values: dict[str, Any] = {}
    defaults = VehicleParams()
    for key, value in table.items():
        if key not in known:
            raise ParseError(path, f"vehicle.{key} is not a vehicle setting; known: "
                             + ", ".join(known))
        default = getattr(defaults, key)
        if isinstance(default, tuple):
            _typed(path, f"vehicle.{key}", value, list)
            if len(value) != len(default):
                raise ParseError(path, f"vehicle.{key} = {value!r} needs {len(default)} values")
            values[key] = tuple(type(default[0])(v) for v in value)
        else:
            _typed(path, f"vehicle.{key}", value, (int, float))
            if value <= 0:
                raise ParseError(path, f"vehicle.{key} = {value!r} must be positive")
            values[key] = float(value)
    return VehicleParams(**values)


def _source(path: Path, i: int, table: Any) -> SourceEntry:
    where = f"sources[{i}]"
    _typed(path, where, table, dict)
    unknown = sorted(set(table) - _SOURCE_KEYS)
    if unknown:
        raise ParseError(path, f"{where}: unknown keys {unknown}; known: {sorted(_SOURCE_KEYS)}")
    if "path" not in table:
        raise ParseError(path, f"{where}: 'path' is required")
    rel = Path(_typed(path, f"{where}.path", table["path"], str))
    src_path = rel if rel.is_absolute() else (path.parent / rel)
    frame = table.get("frame")
    rotation = table.get("rotation", "helical")
    if rotation not in _ROTATIONS:
        raise ParseError(path, f"{where}.rotation = {rotation!r} is not one of: "
                         + ", ".join(_ROTATIONS))
    offset = table.get("clock_offset_s")
    bodies = _typed(path, f"{where}.bodies", table.get("bodies", {}), dict)
    topics = _typed(path, f"{where}.topics", table.get("topics", []), list)
    return SourceEntry(
        path=src_path,
        format=_typed(path, f"{where}.format", table["format"], str) if "format" in table
        else None,
        role=_typed(path, f"{where}.role", table.get("role", ""), str),
        id=_typed(path, f"{where}.id", table["id"], str) if "id" in table else None,
        frame=None if frame is None else _choice(path, f"{where}.frame", frame, FrameConvention),
        clock_offset_s=None if offset is None
        else float(_typed(path, f"{where}.clock_offset_s", offset, (int, float))),
        use_header_stamp=_typed(path, f"{where}.use_header_stamp",
                                table.get("use_header_stamp", True), bool),
        rotation=rotation,
        topics=tuple(str(t) for t in topics),
        bodies={str(k): str(v) for k, v in bodies.items()},
    )


def _setup(path: Path, table: Any) -> dict[str, str]:
    _typed(path, "setup", table, dict)
    out = {}
    for key, value in table.items():
        _typed(path, f"setup.{key}", value, (str, int, float))
        out[str(key)] = str(value)
    return out


def read_manifest(path: Path) -> Manifest:
    """Parse and validate ``trial.toml`` at ``path``.

    Raises:
        ParseError: unreadable TOML, unknown keys, bad values (naming key and value), or a
            listed source file that does not exist.
    """
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ParseError(path, f"cannot read manifest: {err.strerror}") from err
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ParseError(path, f"not valid TOML: {err}") from err
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise ParseError(path, f"unknown keys {unknown}; known: {sorted(_TOP_KEYS)}")
    sources_raw = doc.get("sources")
    if not sources_raw:
        raise ParseError(path, "no [[sources]]: a trial needs at least one source file")
    _typed(path, "sources", sources_raw, list)
    sources = tuple(_source(path, i, s) for i, s in enumerate(sources_raw))
    for i, s in enumerate(sources):
        if not s.path.exists():
            raise ParseError(path, f"sources[{i}].path: {s.path} does not exist")
    mode = doc.get("mode")
    return Manifest(
        path=path,
        name=str(doc.get("name", path.parent.name)),
        task=_choice(path, "task", doc.get("task", "unknown"), Task),
        mode=None if mode is None else _choice(path, "mode", mode, Mode),
        vehicle=_vehicle(path, doc.get("vehicle", {})),
        vehicle_body=str(doc.get("vehicle_body", VEHICLE)),
        objects=tuple(str(o) for o in _typed(path, "objects", doc.get("objects", []), list)),
        notes=str(doc.get("notes", "")),
        sources=sources,
        setup=_setup(path, doc.get("setup", {})),
    )
