"""The DuctAM simulator: the paper's vehicle, controller and experiments (Sec. II-IV).

>>> from ductam_logs.sim import simulate, simulate_batch, SCENARIOS
>>> result = simulate("figure8", "duct", seed=0)               # doctest: +SKIP
>>> result.truth.frame("attitude")                             # doctest: +SKIP
>>> batch = simulate_batch("figure8", "quad", range(100), results=False)  # doctest: +SKIP
>>> batch.summary                                              # doctest: +SKIP

Modules: ``params`` (every value, units, reasoning), ``dynamics`` (Eq. 1, 3-6), ``actuators``,
``controller`` (Sec. III), ``sensors`` + ``estimator``, ``disturbances``, ``trajectories``,
``runner`` (the vectorized loop), ``build`` (buffers -> SimResult), ``scenarios`` (the
experiments; ``scenarios/base.py`` explains how one plugs in). ``writers`` turns a SimResult
into files.

Overrides (``**overrides`` of :func:`simulate`): ``duration_s`` (s) and any simulator parameter
by ``section.field`` or unique field name (``ductam_logs.sim.params.override_names()``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ductam_logs.errors import SimError
from ductam_logs.model.trial import Mode
from ductam_logs.sim.scenarios import SCENARIOS

if TYPE_CHECKING:
    import pandas as pd

    from ductam_logs.sim.params import SimParams
    from ductam_logs.sim.result import SimResult
    from ductam_logs.sim.runner import RawBatch
    from ductam_logs.sim.scenarios.base import RunRecord, ScenarioSpec

__all__ = ["MODES", "SCENARIOS", "BatchResult", "BatchRun", "iter_batch", "simulate",
           "simulate_batch", "summary_row"]

#: Valid modes of a simulated run.
MODES = ("duct", "quad")

#: Runs per state array in a batch (bounds the memory of the recordings).
DEFAULT_CHUNK = 500


def _mode(mode: str | Mode) -> Mode:
    value = mode.value if isinstance(mode, Mode) else str(mode)
    if value not in MODES:
        raise SimError("mode", f"unknown mode {value!r}; valid: {', '.join(MODES)}")
    return Mode(value)


def _prepare(scenario: str, overrides: dict[str, Any]) -> tuple[ScenarioSpec, SimParams,
                                                                 float | None]:
    from ductam_logs.sim.params import DEFAULT_PARAMS, with_overrides
    from ductam_logs.sim.scenarios import get_scenario

    spec = get_scenario(scenario)
    duration = overrides.pop("duration_s", None)
    if duration is not None:
        try:
            duration = float(duration)
        except (TypeError, ValueError) as err:
            raise SimError("duration_s", f"expected a number of seconds, got {duration!r}") \
                from err
        if not duration > 0 or duration != duration or duration == float("inf"):
            raise SimError("duration_s", f"must be a finite number > 0, got {duration!r}")
    params = with_overrides(with_overrides(DEFAULT_PARAMS, spec.param_overrides), overrides)
    return spec, params, duration


def simulate(scenario: str, mode: str | Mode, seed: int = 0, **overrides: Any) -> SimResult:
    """Simulate one run of ``scenario`` (one of :data:`SCENARIOS`) in ``mode`` (duct | quad).

    The same seed gives the same result bit for bit.

    Raises:
        SimError: unknown scenario or mode, or a bad override (the message lists the choices).
    """
    from ductam_logs.sim.build import iter_results
    from ductam_logs.sim.runner import run_raw

    m = _mode(mode)
    spec, params, duration = _prepare(scenario, dict(overrides))
    raw = run_raw(spec, m, [int(seed)], params, duration_s=duration)
    return next(iter_results(raw))


@dataclass(frozen=True, eq=False)
class BatchResult:
    """A Monte-Carlo batch: per-run results (empty with ``results=False``) and a summary
    table (one row per seed: see :func:`summary_row`)."""

    scenario: str
    mode: Mode
    seeds: tuple[int, ...]
    results: tuple[SimResult, ...]
    summary: pd.DataFrame


def summary_row(record: RunRecord, spec: ScenarioSpec) -> dict[str, Any]:
    """Per-run figures from the truth: xy RMSE (m) and mean / max |pitch| (deg) over the
    scenario's tracking window (whole run when it has none), and the outcome."""
    import numpy as np

    t = record.t
    lo, hi = spec.tracking_window_s or (-np.inf, np.inf)
    sel = (t >= lo) & (t <= hi)
    err = record.p[sel, :2] - record.ref_p[sel, :2]
    pitch = np.abs(record.euler[sel, 1])
    outcome = spec.outcome(record)
    return {
        "seed": record.seed,
        "success": outcome.success,
        "reason": outcome.reason,
        "xy_rmse_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))) if sel.any() else np.nan,
        "mean_abs_pitch_deg": float(np.degrees(pitch.mean())) if sel.any() else np.nan,
        "max_abs_pitch_deg": float(np.degrees(np.max(np.abs(record.euler[:, 1]))))
        if t.size else np.nan,
        "aborted_at_s": record.aborted_at_s if record.aborted_at_s is not None else np.nan,
        "object_displacement_m": outcome.object_displacement_m,
        "object_rotation_rad": outcome.object_rotation_rad,
        "contacts": len(record.contacts),
    }


def _chunks(seeds: tuple[int, ...], size: int) -> Iterator[tuple[int, ...]]:
    for start in range(0, len(seeds), size):
        yield seeds[start:start + size]


def _raw_batches(scenario: str, mode: str | Mode, seeds: Iterable[int], full: bool,
                 chunk_size: int, overrides: dict[str, Any]) -> Iterator[RawBatch]:
    from ductam_logs.sim.runner import RecordLevel, run_raw

    m = _mode(mode)
    seeds_t = tuple(int(s) for s in seeds)
    if not seeds_t:
        raise SimError("seeds", "need at least one seed")
    if chunk_size < 1:
        raise SimError("chunk_size", f"must be >= 1, got {chunk_size!r}")
    spec, params, duration = _prepare(scenario, overrides)
    level = RecordLevel.FULL if full else RecordLevel.TRUTH
    for chunk in _chunks(seeds_t, chunk_size):
        yield run_raw(spec, m, chunk, params, level=level, duration_s=duration)


@dataclass(frozen=True, eq=False)
class BatchRun:
    """One run of a batch: its full result and its summary row (see :func:`summary_row`)."""

    result: SimResult
    summary: Mapping[str, Any]


def iter_batch(scenario: str, mode: str | Mode, seeds: Iterable[int],
               chunk_size: int = DEFAULT_CHUNK, **overrides: Any) -> Iterator[BatchRun]:
    """Full per-run results of a vectorized batch, chunk by chunk (bounded memory), each
    with its summary row."""
    from ductam_logs.sim.build import iter_results, run_record

    for raw in _raw_batches(scenario, mode, seeds, True, chunk_size, dict(overrides)):
        for i, result in enumerate(iter_results(raw)):
            yield BatchRun(result=result, summary=summary_row(run_record(raw, i), raw.spec))


def _summary_rows(scenario: str, mode: str, seeds: tuple[int, ...], chunk_size: int,
                  overrides: dict[str, Any]) -> list[dict[str, Any]]:
    """Summary rows of a truth-only batch (module level so worker processes can run it)."""
    from ductam_logs.sim.build import run_record

    rows: list[dict[str, Any]] = []
    for raw in _raw_batches(scenario, mode, seeds, False, chunk_size, dict(overrides)):
        rows.extend(summary_row(run_record(raw, i), raw.spec) for i in range(len(raw.seeds)))
    return rows


def simulate_batch(scenario: str, mode: str | Mode, seeds: Iterable[int], *,
                   results: bool = True, chunk_size: int = DEFAULT_CHUNK, workers: int = 1,
                   **overrides: Any) -> BatchResult:
    """Simulate one run per seed, vectorized (``chunk_size`` runs per state array).

    Run ``i`` is bit-identical to ``simulate(scenario, mode, seeds[i])``. With
    ``results=False`` only the truth is recorded (at ``LoggingRates.summary_hz``) and only the
    summary is returned (for large Monte-Carlo batches); then ``workers > 1`` splits the seeds
    over that many processes (each one state array per chunk; same numbers as one process).
    """
    import pandas as pd

    from ductam_logs.sim.build import iter_results, run_record

    m = _mode(mode)
    seeds_t = tuple(int(s) for s in seeds)
    if workers < 1:
        raise SimError("workers", f"must be >= 1, got {workers!r}")
    if workers > 1 and results:
        raise SimError("workers", "worker processes need results=False (summaries only)")
    kept: list[SimResult] = []
    rows: list[dict[str, Any]] = []
    if not results:
        _prepare(scenario, dict(overrides))  # validate before forking
        if workers == 1 or len(seeds_t) < 2:
            rows = _summary_rows(scenario, m.value, seeds_t, chunk_size, dict(overrides))
        else:
            from concurrent.futures import ProcessPoolExecutor

            k = min(workers, len(seeds_t))
            size = -(-len(seeds_t) // k)
            parts = [seeds_t[i:i + size] for i in range(0, len(seeds_t), size)]
            with ProcessPoolExecutor(max_workers=k) as pool:
                futures = [pool.submit(_summary_rows, scenario, m.value, part,
                                       min(chunk_size, len(part)), dict(overrides))
                           for part in parts]
                for fut in futures:
                    rows.extend(fut.result())
    else:
        for raw in _raw_batches(scenario, m, seeds_t, True, chunk_size, dict(overrides)):
            for i in range(len(raw.seeds)):
                rows.append(summary_row(run_record(raw, i), raw.spec))
            kept.extend(iter_results(raw))
    return BatchResult(scenario=scenario, mode=m, seeds=seeds_t, results=tuple(kept),
                       summary=pd.DataFrame(rows))
