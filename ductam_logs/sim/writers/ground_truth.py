"""The ground truth of a simulated trial: ``ground_truth/`` (parquet) and ``ground_truth.json``.

``ground_truth/`` is ``write_parquet(result.truth, ...)``: the true states on the sim clock (read
back with :func:`ductam_logs.model.storage.read_parquet`). ``ground_truth.json`` holds what tests
need to judge the tool against the truth:

* ``scenario``, ``task``, ``mode``, ``seed``;
* ``clocks``: the :class:`~ductam_logs.sim.result.SimClocks` fields;
* ``outcome``: the :class:`~ductam_logs.sim.result.Outcome` with its contact intervals;
* ``files``: per written file, its clock: ``t_sim = t_source_s + offset_s`` (``t_source_s`` in
  the file's own seconds, see :class:`~ductam_logs.sim.writers.records.FileClock`), the sim time
  of its first sample (so a source loaded "from 0" maps by ``t_sim = t + first_sample_sim_s``),
  exact integer forms, and the samples written per topic.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ductam_logs import __version__
from ductam_logs.errors import SimError
from ductam_logs.model.storage import write_parquet
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers._files import atomic_dir, write_text_atomic
from ductam_logs.sim.writers.records import WrittenFile

__all__ = ["GROUND_TRUTH_DIR", "GROUND_TRUTH_JSON", "ground_truth_doc", "write_ground_truth"]

GROUND_TRUTH_DIR = "ground_truth"
GROUND_TRUTH_JSON = "ground_truth.json"
SCHEMA_VERSION = 1


def _clean(value: Any) -> Any:
    """JSON-safe: NaN / inf become None, tuples lists, enums their values."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "value") and isinstance(value.value, str):
        return value.value
    return value


def ground_truth_doc(result: SimResult, files: Sequence[WrittenFile]) -> dict[str, Any]:
    """The content of ``ground_truth.json``."""
    outcome = asdict(result.outcome)
    outcome["contacts"] = [{**asdict(c), "duration_s": c.duration_s}
                           for c in result.outcome.contacts]
    doc: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "generator": f"ductam-logs {__version__}",
        "scenario": result.scenario,
        "task": result.task.value,
        "mode": result.mode.value,
        "seed": result.seed,
        "clocks": asdict(result.clocks),
        "outcome": outcome,
        "truth_dir": GROUND_TRUTH_DIR,
        "files": {
            f.name: {
                "format": f.format, "role": f.role, "source_id": f.source_id,
                "source_clock": f.clock.source_clock, "offset_s": f.clock.offset_s,
                "first_sample_sim_s": f.clock.first_sample_sim_s,
                "exact": dict(f.clock.exact), "extra_offsets_s": dict(f.clock.extra_offsets_s),
                "samples": dict(f.samples),
            }
            for f in files
        },
    }
    return dict(_clean(doc))


def write_ground_truth(result: SimResult, files: Sequence[WrittenFile], directory: Path) -> Path:
    """Write ``ground_truth/`` and ``ground_truth.json`` into ``directory``; returns the json path.

    The parquet directory is written under a temporary name and renamed into place.

    Raises:
        SimError: the directory cannot be written.
    """
    directory = Path(directory)
    with atomic_dir(directory / GROUND_TRUTH_DIR) as tmp:
        write_parquet(result.truth, tmp, error=SimError)
    text = json.dumps(ground_truth_doc(result, files), indent=1, allow_nan=False)
    return write_text_atomic(directory / GROUND_TRUTH_JSON, text + "\n")
