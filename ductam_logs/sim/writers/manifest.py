"""``trial.toml`` of a simulated trial directory (docs/manifest.md).

The manifest names the trial, its task, mode, objects and vehicle settings (only those that
differ from :class:`~ductam_logs.model.trial.VehicleParams`' defaults), and one ``[[sources]]``
table per written file with its format, role, id, frame and body mapping. It deliberately
carries **no** ``clock_offset_s``: each source starts at 0 when loaded, and the true offsets are
in ``ground_truth.json`` only, so the metrics' time alignment is tested honestly.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

from ductam_logs import __version__
from ductam_logs.model.trial import VehicleParams
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers._files import write_text_atomic
from ductam_logs.sim.writers.records import WrittenFile

__all__ = ["MANIFEST_FILE", "manifest_text", "trial_name", "write_manifest"]

MANIFEST_FILE = "trial.toml"


def _s(value: str) -> str:
    """A TOML basic string (JSON escapes are valid TOML escapes)."""
    return json.dumps(value, ensure_ascii=False)


def _key(name: str) -> str:
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else _s(name)


def trial_name(result: SimResult) -> str:
    """``<scenario>-<mode>-s<seed>``, e.g. ``cart-duct-s0``."""
    return f"{result.scenario}-{result.mode.value}-s{result.seed}"


def _vehicle_lines(vehicle: VehicleParams) -> list[str]:
    defaults = VehicleParams()
    lines: list[str] = []
    for f in fields(VehicleParams):
        value = getattr(vehicle, f.name)
        if value == getattr(defaults, f.name):
            continue
        if isinstance(value, tuple):
            lines.append(f"{f.name} = [{', '.join(repr(v) for v in value)}]")
        else:
            lines.append(f"{f.name} = {float(value)!r}")
    return ["", "[vehicle]", *lines] if lines else []


def _setup_lines(result: SimResult) -> list[str]:
    """``[setup]``: what a lab notes about the experiment (e.g. the payload mass, kg)."""
    from ductam_logs.sim.scenarios import SCENARIO_MODULES, setup_values

    if result.scenario not in SCENARIO_MODULES:
        return []
    values = setup_values(result.scenario)
    return ["", "[setup]", *(f"{_key(k)} = {v!r}" for k, v in values.items())] if values else []


def manifest_text(result: SimResult, files: Sequence[WrittenFile], note: str = "") -> str:
    """The ``trial.toml`` text for ``files`` of ``result`` (``note`` appended to ``notes``)."""
    meta = result.truth.meta
    objects = list(meta.objects)
    notes = f"simulated: scenario {result.scenario}, mode {result.mode.value}, seed {result.seed}"
    if note:
        notes += f"; {note}"
    lines = [
        f"# written by ductam-logs {__version__} (simulated trial; true clock offsets are in",
        "# ground_truth.json, not here)",
        f"name = {_s(trial_name(result))}",
        f"task = {_s(result.task.value)}",
        f"mode = {_s(result.mode.value)}",
        f"vehicle_body = {_s(meta.vehicle_body)}",
        f"objects = [{', '.join(_s(o) for o in objects)}]",
        f"notes = {_s(notes)}",
        *_vehicle_lines(meta.vehicle),
        *_setup_lines(result),
    ]
    for f in files:
        lines += ["", "[[sources]]", f"path = {_s(f.name)}", f"format = {_s(f.format)}",
                  f"role = {_s(f.role)}", f"id = {_s(f.source_id)}"]
        if f.frame is not None:
            lines.append(f"frame = {_s(f.frame)}")
        if f.format == "vicon-csv":
            lines.append('rotation = "helical"')
        if f.format == "rosbag":
            lines.append("use_header_stamp = true")
        if f.bodies:
            lines.append("[sources.bodies]")
            lines += [f"{_key(k)} = {_s(v)}" for k, v in f.bodies.items()]
    return "\n".join(lines) + "\n"


def write_manifest(result: SimResult, files: Sequence[WrittenFile], directory: Path,
                   note: str = "") -> Path:
    """Write ``directory/trial.toml`` atomically; returns its path."""
    return write_text_atomic(Path(directory) / MANIFEST_FILE, manifest_text(result, files, note))
