"""The trial manifest ``trial.toml`` (docs/manifest.md): read, validated and written here only.

:func:`read_manifest` parses it with :mod:`tomllib` and checks every key and value; a mistake is
one :class:`~ductam_logs.errors.ParseError` naming the file, the key and the (shortened) value.
:func:`manifest_text` / :func:`write_manifest` write a :class:`Manifest` back (the simulator uses
them), so what is written is what is read.
"""

from __future__ import annotations

import json
import math
import os
import re
import reprlib
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ductam_logs.atomic import write_text_atomic
from ductam_logs.errors import DuctamError, ModelError, OutputError, ParseError
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.trial import VEHICLE, Mode, Task
from ductam_logs.model.vehicle import VehicleParams

__all__ = ["MANIFEST_NAME", "Manifest", "SourceEntry", "manifest_text", "read_manifest",
           "write_manifest"]

#: File name of the manifest in a trial directory.
MANIFEST_NAME = "trial.toml"

#: Largest accepted ``|clock_offset_s|`` (s): about 317 years, beyond any epoch-based clock.
MAX_CLOCK_OFFSET_S = 1e10

_TOP_KEYS = {"name", "task", "mode", "vehicle_body", "objects", "notes", "seed", "vehicle",
             "setup", "sources"}
_SOURCE_KEYS = {"path", "format", "role", "id", "frame", "clock_offset_s", "use_header_stamp",
                "rotation", "topics", "bodies"}
_ROTATIONS = ("helical", "euler_xyz")

_short = reprlib.Repr()
_short.maxlevel, _short.maxstring, _short.maxother, _short.maxlist = 2, 60, 60, 6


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
    """A parsed ``trial.toml``; ``path`` is the manifest's, source paths are absolute.

    Attributes:
        seed: the random seed of a simulated trial, None for a real flight.
        setup: what the lab noted (``[setup]``: strings and finite numbers, e.g. payload_kg).
        vehicle_stated: the ``[vehicle]`` settings the manifest states (the others are
            DuctAM's defaults, assumed); written back as given.
    """

    path: Path
    name: str
    task: Task = Task.UNKNOWN
    mode: Mode | None = None
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    vehicle_body: str = VEHICLE
    objects: tuple[str, ...] = ()
    notes: str = ""
    sources: tuple[SourceEntry, ...] = ()
    setup: Mapping[str, str | int | float] = field(default_factory=dict)
    seed: int | None = None
    vehicle_stated: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # a setting that differs from the default is stated, whoever built the manifest
        defaults = VehicleParams()
        changed = {f.name for f in fields(VehicleParams)
                   if getattr(self.vehicle, f.name) != getattr(defaults, f.name)}
        object.__setattr__(self, "vehicle_stated",
                           tuple(sorted(set(self.vehicle_stated) | changed)))


# --------------------------------------------------------------------------- reading
def _show(value: Any) -> str:
    """A short, one-line, bounded repr of a TOML value for messages (any nesting, any size)."""
    return _short.repr(value)


def _name(key: Any) -> str:
    """A key for messages: bare when it is a plain TOML bare key, else a short repr."""
    plain = isinstance(key, str) and re.fullmatch(r"[A-Za-z0-9_-]{1,60}", key)
    return str(key) if plain else _show(key)


def _choice(path: Path, key: str, value: Any, enum: type[Any]) -> Any:
    try:
        return enum(value)
    except (ValueError, TypeError) as err:
        valid = ", ".join(m.value for m in enum)
        raise ParseError(path, f"{key} = {_show(value)} is not one of: {valid}") from err


def _typed(path: Path, key: str, value: Any, kind: type | tuple[type, ...]) -> Any:
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise ParseError(path, f"{key} = {_show(value)} should be a {names}")
    return value


def _strings(path: Path, key: str, value: Any) -> tuple[str, ...]:
    items = _typed(path, key, value, list)
    for item in items:
        if not isinstance(item, str):
            raise ParseError(path, f"{key} = {_show(value)}: {_show(item)} is not a string")
    return tuple(items)


def _finite(path: Path, key: str, value: Any, limit: float) -> float:
    number = float(_typed(path, key, value, (int, float)))
    if not math.isfinite(number) or abs(number) > limit:
        raise ParseError(path, f"{key} = {_show(value)} is not a finite number within "
                         f"+-{limit:g}")
    return number


def _vehicle(path: Path, table: Any) -> VehicleParams:
    _typed(path, "vehicle", table, dict)
    known = {f.name: f for f in fields(VehicleParams)}
    values: dict[str, Any] = {}
    defaults = VehicleParams()
    for key, value in table.items():
        if key not in known:
            raise ParseError(path, f"vehicle.{_name(key)} is not a vehicle setting; known: "
                             + ", ".join(known))
        default = getattr(defaults, key)
        if isinstance(default, tuple):
            _typed(path, f"vehicle.{key}", value, list)
            if len(value) != len(default):
                raise ParseError(path, f"vehicle.{key} = {_show(value)} needs {len(default)} "
                                 "values")
            for v in value:
                if isinstance(v, bool) or not isinstance(v, int | float):
                    raise ParseError(path, f"vehicle.{key} = {_show(value)}: {_show(v)} is not "
                                     "a number")
            ints = isinstance(default[0], int)          # channels: integers, checked below
            values[key] = tuple(v if ints else float(v) for v in value)
        else:
            values[key] = float(_typed(path, f"vehicle.{key}", value, (int, float)))
    try:
        return VehicleParams(**values)
    except ModelError as err:           # the vehicle's own rules, naming vehicle.<field>
        raise ParseError(path, f"{err.where}: {err.reason}") from err


def _source(path: Path, i: int, table: Any) -> SourceEntry:
    where = f"sources[{i}]"
    _typed(path, where, table, dict)
    unknown = sorted(map(str, set(table) - _SOURCE_KEYS))
    if unknown:
        raise ParseError(path, f"{where}: unknown keys {_show(unknown)}; known: "
                         f"{sorted(_SOURCE_KEYS)}")
    if "path" not in table:
        raise ParseError(path, f"{where}: 'path' is required")
    rel = Path(_typed(path, f"{where}.path", table["path"], str))
    src_path = rel if rel.is_absolute() else (path.parent / rel)
    frame = table.get("frame")
    rotation = table.get("rotation", "helical")
    if rotation not in _ROTATIONS:
        raise ParseError(path, f"{where}.rotation = {_show(rotation)} is not one of: "
                         + ", ".join(_ROTATIONS))
    offset = table.get("clock_offset_s")
    bodies = _typed(path, f"{where}.bodies", table.get("bodies", {}), dict)
    for k, v in bodies.items():
        _typed(path, f"{where}.bodies.{_name(k)}", v, str)
    return SourceEntry(
        path=src_path,
        format=_typed(path, f"{where}.format", table["format"], str) if "format" in table
        else None,
        role=_typed(path, f"{where}.role", table.get("role", ""), str),
        id=_typed(path, f"{where}.id", table["id"], str) if "id" in table else None,
        frame=None if frame is None else _choice(path, f"{where}.frame", frame, FrameConvention),
        clock_offset_s=None if offset is None
        else _finite(path, f"{where}.clock_offset_s", offset, MAX_CLOCK_OFFSET_S),
        use_header_stamp=_typed(path, f"{where}.use_header_stamp",
                                table.get("use_header_stamp", True), bool),
        rotation=rotation,
        topics=_strings(path, f"{where}.topics", table.get("topics", [])),
        bodies=dict(bodies),
    )


def _setup(path: Path, table: Any) -> dict[str, str | int | float]:
    _typed(path, "setup", table, dict)
    out: dict[str, str | int | float] = {}
    for key, value in table.items():
        _typed(path, f"setup.{_name(key)}", value, (str, int, float))
        if isinstance(value, float) and not math.isfinite(value):
            raise ParseError(path, f"setup.{_name(key)} = {_show(value)} is not a finite number")
        out[str(key)] = value
    return out


def _seed(path: Path, value: Any) -> int | None:
    if value is None:
        return None
    seed = _typed(path, "seed", value, int)
    if not 0 <= seed < 2**63:
        raise ParseError(path, f"seed = {seed} is outside 0..2**63-1")
    return int(seed)


def _deepest_key(text: str) -> str:
    """The key whose value opens the longest run of ``[`` / ``{`` (where tomllib recursed)."""
    best, depth = "?", 0
    for m in re.finditer(r"(?m)^[ \t]*([^=\s#\[][^=\n]*?)[ \t]*=[ \t]*([\[{][\[{\s]*)", text):
        run = sum(1 for c in m.group(2) if c in "[{")
        if run > depth:
            best, depth = m.group(1), run
    return _name(best)


def _load_toml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ParseError(path, f"cannot read manifest: {err.strerror}") from err
    except UnicodeDecodeError as err:
        raise ParseError(path, f"not valid TOML: not UTF-8 ({err.reason} at byte "
                         f"{err.start})") from err
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParseError(path, f"not valid TOML: {err}") from err
    except RecursionError as err:       # tomllib recurses once per nesting level
        raise ParseError(path, f"{_deepest_key(text)}: arrays or tables nested too deeply "
                         "to read") from err


def read_manifest(path: str | os.PathLike[str]) -> Manifest:
    """Parse and validate ``trial.toml`` at ``path``.

    Raises:
        ParseError: unreadable TOML, unknown keys, bad values (naming key and value), or a
            listed source file that does not exist.
    """
    path = Path(path)
    doc = _load_toml(path)
    unknown = sorted(map(str, set(doc) - _TOP_KEYS))
    if unknown:
        raise ParseError(path, f"unknown keys {_show(unknown)}; known: {sorted(_TOP_KEYS)}")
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
        name=_typed(path, "name", doc.get("name", path.parent.name), str),
        task=_choice(path, "task", doc.get("task", "unknown"), Task),
        mode=None if mode is None else _choice(path, "mode", mode, Mode),
        vehicle=_vehicle(path, doc.get("vehicle", {})),
        vehicle_body=_typed(path, "vehicle_body", doc.get("vehicle_body", VEHICLE), str),
        objects=_strings(path, "objects", doc.get("objects", [])),
        notes=_typed(path, "notes", doc.get("notes", ""), str),
        sources=sources,
        setup=_setup(path, doc.get("setup", {})),
        seed=_seed(path, doc.get("seed")),
        vehicle_stated=tuple(sorted(map(str, doc.get("vehicle", {})))),
    )


# --------------------------------------------------------------------------- writing
def _s(value: str) -> str:
    """A TOML basic string (JSON escapes are valid TOML escapes)."""
    return json.dumps(value, ensure_ascii=False)


def _key(name: str) -> str:
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else _s(name)


def _value(value: str | int | float) -> str:
    if isinstance(value, str):
        return _s(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ModelError("manifest", f"{value!r} cannot be written (not finite)")
        return repr(value)
    return str(int(value))


def _vehicle_lines(vehicle: VehicleParams, stated: tuple[str, ...] = ()) -> list[str]:
    defaults = VehicleParams()
    lines: list[str] = []
    for f in fields(VehicleParams):
        value = getattr(vehicle, f.name)
        if value == getattr(defaults, f.name) and f.name not in stated:
            continue
        if isinstance(value, tuple):
            lines.append(f"{f.name} = [{', '.join(repr(v) for v in value)}]")
        else:
            lines.append(f"{f.name} = {float(value)!r}")
    return ["", "[vehicle]", *lines] if lines else []


def _source_lines(entry: SourceEntry, directory: Path) -> list[str]:
    try:
        rel = entry.path.relative_to(directory).as_posix()
    except ValueError:
        rel = entry.path.as_posix()
    default = SourceEntry(entry.path)
    lines = ["", "[[sources]]", f"path = {_s(rel)}"]
    if entry.format is not None:
        lines.append(f"format = {_s(entry.format)}")
    lines.append(f"role = {_s(entry.role)}")
    if entry.id is not None:
        lines.append(f"id = {_s(entry.id)}")
    if entry.frame is not None:
        lines.append(f"frame = {_s(entry.frame.value)}")
    if entry.clock_offset_s is not None:
        lines.append(f"clock_offset_s = {_value(float(entry.clock_offset_s))}")
    if entry.use_header_stamp != default.use_header_stamp:
        lines.append(f"use_header_stamp = {str(entry.use_header_stamp).lower()}")
    if entry.rotation != default.rotation:
        lines.append(f"rotation = {_s(entry.rotation)}")
    if entry.topics:
        lines.append(f"topics = [{', '.join(_s(t) for t in entry.topics)}]")
    if entry.bodies:
        lines.append("[sources.bodies]")
        lines += [f"{_key(k)} = {_s(v)}" for k, v in entry.bodies.items()]
    return lines


def manifest_text(manifest: Manifest, comments: Sequence[str] = ()) -> str:
    """The ``trial.toml`` text of ``manifest``; source paths relative to its directory.

    Vehicle settings equal to :class:`VehicleParams`' defaults and source keys at their default
    are left out; ``comments`` become ``#`` lines at the top. :func:`read_manifest` of the text
    gives ``manifest`` back.
    """
    lines = [f"# {c}" for c in comments]
    lines += [
        f"name = {_s(manifest.name)}",
        f"task = {_s(manifest.task.value)}",
        *([f"mode = {_s(manifest.mode.value)}"] if manifest.mode is not None else []),
        f"vehicle_body = {_s(manifest.vehicle_body)}",
        f"objects = [{', '.join(_s(o) for o in manifest.objects)}]",
        f"notes = {_s(manifest.notes)}",
        *([f"seed = {int(manifest.seed)}"] if manifest.seed is not None else []),
        *_vehicle_lines(manifest.vehicle, manifest.vehicle_stated),
    ]
    if manifest.setup:
        lines += ["", "[setup]", *(f"{_key(k)} = {_value(v)}" for k, v in manifest.setup.items())]
    for entry in manifest.sources:
        lines += _source_lines(entry, manifest.path.parent)
    return "\n".join(lines) + "\n"


def write_manifest(manifest: Manifest, comments: Sequence[str] = (), *,
                   error: type[DuctamError] = OutputError) -> Path:
    """Write :func:`manifest_text` to ``manifest.path`` atomically; returns the path.

    Raises:
        error: the file cannot be written.
    """
    return write_text_atomic(manifest.path, manifest_text(manifest, comments), error)
