"""``trial.toml`` of a simulated trial directory (docs/manifest.md), written with
:func:`ductam_logs.model.manifest.write_manifest` (the same module reads it).

The manifest names the trial, its task, mode, seed, objects and vehicle settings (only those that
differ from :class:`~ductam_logs.model.vehicle.VehicleParams`' defaults), and one ``[[sources]]``
table per written file with its format, role, id, frame and body mapping. It deliberately
carries **no** ``clock_offset_s``: each source starts at 0 when loaded, and the true offsets are
in ``ground_truth.json`` only, so the metrics' time alignment is tested honestly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

from ductam_logs import __version__
from ductam_logs.errors import SimError
from ductam_logs.model import manifest as trial_manifest
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.manifest import MANIFEST_NAME, Manifest, SourceEntry
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers.records import WrittenFile

__all__ = ["MANIFEST_NAME", "manifest_of", "manifest_text", "trial_name", "write_manifest"]

#: Comment lines at the top of a simulated trial's manifest.
_COMMENTS = (f"written by ductam-logs {__version__} (simulated trial; true clock offsets are in",
             "ground_truth.json, not here)")


def trial_name(result: SimResult) -> str:
    """``<scenario>-<mode>-s<seed>``, e.g. ``cart-duct-s0`` (a label; the seed itself is the
    manifest's ``seed``)."""
    return f"{result.scenario}-{result.mode.value}-s{result.seed}"


def _setup(result: SimResult) -> dict[str, str | int | float]:
    """``[setup]``: what a lab notes about the experiment (e.g. the payload mass, kg)."""
    from ductam_logs.sim.scenarios import SCENARIO_MODULES, setup_values

    if result.scenario not in SCENARIO_MODULES:
        return {}
    return dict(setup_values(result.scenario))


def _source(f: WrittenFile, directory: Path) -> SourceEntry:
    return SourceEntry(path=directory / f.name, format=f.format, role=f.role, id=f.source_id,
                       frame=None if f.frame is None else FrameConvention(f.frame),
                       bodies=dict(f.bodies))


def manifest_of(result: SimResult, files: Sequence[WrittenFile], directory: Path,
                note: str = "") -> Manifest:
    """The manifest of ``files`` of ``result`` written into ``directory`` (``note`` appended to
    ``notes``)."""
    meta = result.truth.meta
    notes = f"simulated: scenario {result.scenario}, mode {result.mode.value}, seed {result.seed}"
    if note:
        notes += f"; {note}"
    return Manifest(
        path=Path(directory) / MANIFEST_NAME, name=trial_name(result), task=result.task,
        mode=result.mode, vehicle=meta.vehicle, vehicle_body=meta.vehicle_body,
        objects=tuple(meta.objects),
        notes=notes,
        sources=tuple(_source(f, Path(directory)) for f in files),
        setup=_setup(result), seed=result.seed,
        # the simulator states the whole vehicle it simulated
        vehicle_stated=tuple(f.name for f in fields(meta.vehicle)),
    )


def manifest_text(result: SimResult, files: Sequence[WrittenFile], directory: Path,
                  note: str = "") -> str:
    """The ``trial.toml`` text for ``files`` of ``result`` (``note`` appended to ``notes``)."""
    return trial_manifest.manifest_text(manifest_of(result, files, directory, note), _COMMENTS)


def write_manifest(result: SimResult, files: Sequence[WrittenFile], directory: Path,
                   note: str = "") -> Path:
    """Write ``directory/trial.toml`` atomically; returns its path.

    Raises:
        SimError: the file cannot be written.
    """
    return trial_manifest.write_manifest(manifest_of(result, files, directory, note),
                                         _COMMENTS, error=SimError)
