"""The paper's experiments end to end: simulate -> write real-format files -> load -> metrics.

This sits above the metrics layer (it drives the simulator, the writers, the loader and the
metrics) and below the commands that use it (``check``, ``demo``, ``campaign``). One run of an
:class:`Experiment` with a seed writes a trial directory exactly as a lab would have it, loads it
back through :func:`ductam_logs.load` (so the check exercises the parsers and the alignment, not
the simulator's memory) and computes :func:`~ductam_logs.metrics.summary.compute_metrics`.

Runs are independent and go to a process pool (``jobs``); results come back in the order asked.
Each result carries the metrics as their JSON dict (plain, picklable), the trial directory and
the simulator's outcome, or the error that stopped the run.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ductam_logs.errors import DuctamError
from ductam_logs.model.trial import Trial

__all__ = [
    "PAPER_EXPERIMENTS",
    "Experiment",
    "ExperimentResult",
    "observations",
    "run_experiment",
    "run_experiments",
]


@dataclass(frozen=True)
class Experiment:
    """One scenario (the claims' name) in one mode. ``variant`` labels a rig (``scale`` /
    ``stand``); ``sim_scenario`` is the simulator's scenario when it differs from
    ``scenario``; ``overrides`` are simulator overrides as ``(name, value)`` pairs (a tuple so
    that the experiment pickles and hashes)."""

    scenario: str
    mode: str
    variant: str | None = None
    overrides: tuple[tuple[str, Any], ...] = ()
    sim_scenario: str | None = None

    @property
    def name(self) -> str:
        return "-".join(p for p in (self.scenario, self.variant, self.mode) if p)

    @property
    def simulated(self) -> str:
        """The simulator's scenario name (``sim_scenario``, else ``scenario``)."""
        return self.sim_scenario or self.scenario


#: Every experiment of the paper (Sec. IV) in both modes; the force rigs only in duct mode
#: (the quad mode's equivalent is computed, Fig. 5(c)-(d)).
PAPER_EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment("figure8", "duct"), Experiment("figure8", "quad"),
    Experiment("force-rig", "duct", variant="stand", sim_scenario="force-rig"),
    Experiment("force-rig", "duct", variant="scale", sim_scenario="force-rig-scale"),
    Experiment("cart", "duct"), Experiment("cart", "quad"),
    Experiment("door", "duct"), Experiment("door", "quad"),
    Experiment("drawer", "duct"), Experiment("drawer", "quad"),
    Experiment("crate", "duct"), Experiment("crate", "quad"),
)


@dataclass(frozen=True)
class ExperimentResult:
    """One run. ``metrics`` is ``TrialMetrics.to_json_dict()``; ``error`` is set (and metrics
    empty) when the run could not be simulated, written or loaded. The mappings are plain dicts
    (they cross process boundaries); treat them as read-only."""

    experiment: Experiment
    seed: int
    trial_dir: str
    trial: str
    task: str
    mode: str | None
    metrics: Mapping[str, Any]
    outcome: Mapping[str, Any]
    setup: Mapping[str, float]
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _setup_of(trial: Trial) -> dict[str, float]:
    """The numeric set-up values the trial's ``trial.toml`` records (``[setup]``, e.g. the
    payload mass), as the paper check reads them."""
    out = {}
    for key, value in trial.meta.extra.items():
        try:
            out[key] = float(value)
        except ValueError:
            continue
    return out


def _outcome_dict(outcome: Any) -> dict[str, Any]:
    return {
        "success": bool(outcome.success), "reason": str(outcome.reason),
        "contacts": [{"body": c.body, "start_s": c.start_s, "end_s": c.end_s}
                     for c in outcome.contacts],
        "object_displacement_m": outcome.object_displacement_m,
        "object_rotation_rad": outcome.object_rotation_rad,
        "max_abs_pitch_rad": outcome.max_abs_pitch_rad,
    }


def run_experiment(experiment: Experiment, seed: int, directory: str | os.PathLike[str]
                   ) -> ExperimentResult:
    """Simulate, write to ``directory/<name>-s<seed>``, load, compute metrics.

    Known errors (:class:`DuctamError`) are caught and returned in ``error``; others propagate.
    """
    import ductam_logs
    from ductam_logs.metrics.summary import compute_metrics
    from ductam_logs.sim import simulate
    from ductam_logs.sim.writers import write_trial

    out = Path(directory) / f"{experiment.name}-s{seed}"
    overrides = dict(experiment.overrides)
    try:
        result = simulate(experiment.simulated, experiment.mode, seed, **overrides)
        trial_dir = write_trial(result, out)
        trial = ductam_logs.load(trial_dir)
        metrics = compute_metrics(trial)
    except DuctamError as err:
        return ExperimentResult(experiment, seed, str(out), experiment.name, experiment.scenario,
                                experiment.mode, {}, {}, {}, f"{err}")
    mode = metrics.mode.value if metrics.mode.value in ("duct", "quad", "mixed") else None
    return ExperimentResult(
        experiment, seed, str(trial_dir), metrics.trial, metrics.task.value, mode,
        metrics.to_json_dict(), _outcome_dict(result.outcome), _setup_of(trial))


def _run(args: tuple[Experiment, int, str]) -> ExperimentResult:
    return run_experiment(*args)


def run_experiments(
    experiments: Sequence[Experiment] = PAPER_EXPERIMENTS,
    seeds: Iterable[int] = (0,),
    directory: str | os.PathLike[str] | None = None,
    jobs: int = 1,
    keep: bool = True,
) -> tuple[ExperimentResult, ...]:
    """Every experiment with every seed, on ``jobs`` processes (1: in this process).

    Args:
        directory: where the trial directories go (default: a temporary directory, removed
            afterwards unless ``keep``).
    Returns:
        results in the order experiment x seed.
    """
    seeds_t = tuple(int(s) for s in seeds)
    tmp = None
    if directory is None:
        tmp = tempfile.mkdtemp(prefix="ductam-experiments-")
        directory = tmp
    Path(directory).mkdir(parents=True, exist_ok=True)
    tasks = [(e, s, str(directory)) for e in experiments for s in seeds_t]
    try:
        if jobs <= 1 or len(tasks) <= 1:
            return tuple(_run(t) for t in tasks)
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            return tuple(pool.map(_run, tasks))
    finally:
        if tmp is not None and not keep:
            shutil.rmtree(tmp, ignore_errors=True)


def observations(results: Iterable[ExperimentResult]) -> Iterator[Any]:
    """Check observations (:class:`~ductam_logs.metrics.check.Observation`) of the results
    that ran (runs with an error give none: their claims then fail or are not evaluated)."""
    from ductam_logs.metrics.check import observations_from_metrics

    for r in results:
        if not r.ok:
            continue
        yield from observations_from_metrics(
            r.metrics, r.experiment.scenario, r.experiment.mode, seed=r.seed, setup=r.setup,
            trial=r.trial, variant=r.experiment.variant)
