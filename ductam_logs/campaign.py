"""Campaigns: every trial under a directory, processed in parallel, with one index page.

Orchestration above the layers (like :mod:`ductam_logs.experiments`, next to :mod:`.cli`):
:func:`discover` finds the trials (directories with a ``trial.toml``, bare logs any parser
recognises, ROS 2 bag directories); :func:`run_campaign` loads each one (parsers), measures it
(metrics) and hands the :class:`~ductam_logs.model.trial.Trial` to the reports layer, on a local
process pool (``jobs``) or on a Dask cluster (``scheduler``), then has
:mod:`ductam_logs.reports.index` write

* ``index.html``: a sortable table of all trials with key metrics, verdicts and links;
* ``metrics.csv`` and ``metrics.parquet``: one row per trial, every scalar metric a column;
* ``check.json``: every paper claim evaluated over all the trials (the paper check);
* ``groups.csv``, ``comparisons.csv``, ``parameters.csv``, ``tables/results.md`` / ``.tex`` and
  ``figures/`` (metric box plots, overlays of the repeated trials): the statistics by group
  (:mod:`ductam_logs.reports.campaign_report`), drawn in ``jobs`` processes;

and writes itself

* ``<trial>.html`` / ``<trial>.rrd`` per trial (the per-trial pipeline of
  :mod:`ductam_logs.reports.pipeline`) and ``traces/<trial>.npz``, its small decimated series
  for the overlays (:mod:`ductam_logs.reports.campaign_traces`), and ``compare-*.html`` for
  each task flown in both modes (duct against quad), drawn from the reports of its trials
  (each measured once);
* ``export/``: with ``export`` formats, every trial through :func:`ductam_logs.export.export_trial`
  inside its per-trial work (the trial's key as its name, one dataset for the campaign);
* ``.ductam-campaign.json``: the state that makes a second run redo only the trials whose inputs
  changed (SHA-256 of every input file's bytes, the tool version and the formats).

A trial that fails is listed with its error and does not stop the others. Every output is written
atomically (temporary file, then ``os.replace``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import threading
import time
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ductam_logs import __version__
from ductam_logs.atomic import temp_host, write_text_atomic
from ductam_logs.errors import DuctamError, ReportError, UsageError
from ductam_logs.forking import may_fork
from ductam_logs.metrics.catalog import table_row
from ductam_logs.metrics.check import CheckReport, Observation, evaluate_claims
from ductam_logs.model.manifest import MANIFEST_NAME
from ductam_logs.model.trial import Trial
from ductam_logs.reports.campaign_traces import (
    EntryTrace,
    entry_trace,
    trace_file,
    trace_of,
    write_trace,
)
from ductam_logs.reports.content import missing_streams
from ductam_logs.reports.index import (
    MetricTables,
    index_row,
    metric_row,
    metric_table,
    write_check_json,
    write_index,
    write_metric_tables,
)
from ductam_logs.reports.metrics_bridge import TrialLabels, labels_for, observations_for
from ductam_logs.reports.names import comparison_file, unique_stems
from ductam_logs.reports.pipeline import ReportedTrial, report_trial, write_comparison
from ductam_logs.reports.progress import Progress

if TYPE_CHECKING:
    from ductam_logs.reports.campaign_stats import CampaignStats

__all__ = [
    "STATE_FILE",
    "CampaignOptions",
    "CampaignResult",
    "ComparisonMember",
    "ComparisonOutcome",
    "TrialInput",
    "TrialOutcome",
    "campaign_check",
    "comparison_groups",
    "discover",
    "input_hash",
    "outcome_observations",
    "process_comparison",
    "process_trial",
    "run_campaign",
    "run_parallel",
    "trial_parameters",
]

STATE_FILE = ".ductam-campaign.json"
MANIFEST = MANIFEST_NAME
#: Sub-directory of the output that ``--export`` writes to.
EXPORT_DIR = "export"
_SKIP_SUFFIXES = {".md", ".txt", ".json", ".html", ".rrd", ".png", ".svg", ".pdf", ".parquet",
                  ".toml", ".yaml", ".yml", ".py", ".log", ".tmp"}


@dataclass(frozen=True)
class TrialInput:
    """One trial found under the campaign root.

    Attributes:
        key: unique, file-name-safe id (from the path relative to the root).
        path: the trial directory, manifest or bare log (what :func:`ductam_logs.load` takes).
        files: every input file the trial's outputs depend on (for the content hash).
    """

    key: str
    path: Path
    files: tuple[Path, ...]


@dataclass(frozen=True)
class TrialOutcome:
    """What processing one trial produced (picklable; stored in the campaign state).

    Attributes:
        key / path: as in :class:`TrialInput`.
        name / task / mode: from the trial's metadata ("" when it could not be loaded).
        ok: loaded and reported; ``error`` says why not otherwise.
        duration_s: trial length on its clock, s.
        passed / failed: paper claims checked on this trial (``failed`` without the known
            model gaps).
        known_gaps: claims that failed on this trial as their ``model_gap`` records.
        metrics: the trial's metric table columns (``catalog.table_row``; None: does not apply).
        outputs: output file names written (relative to the output directory).
        seconds: processing time, s.
        input_hash: content hash of the inputs this outcome was made from.
        cached: reused from a previous run.
        missing: stream kinds the task needs that the trial lacks.
        variant / seed / setup: the trial's labels for the paper check.
        values: the trial's metrics JSON (``catalog.metrics_json``), for the paper check.
        tags: the manifest's free tags (``[setup]``: payload, pilot, day, firmware, pair, ...),
            read from the manifest for a trial that failed, so its group can count it.
        parameters: flight-controller parameters, name -> value as text
            (:func:`trial_parameters`).
        warnings: export warnings (one line each).
    """

    key: str
    path: str
    ok: bool
    name: str = ""
    task: str = ""
    mode: str = ""
    error: str = ""
    duration_s: float | None = None
    passed: int = 0
    failed: int = 0
    known_gaps: int = 0
    metrics: Mapping[str, float | str | None] = field(default_factory=dict)
    outputs: tuple[str, ...] = ()
    seconds: float = 0.0
    input_hash: str = ""
    cached: bool = False
    missing: tuple[str, ...] = ()
    variant: str | None = None
    seed: int | None = None
    setup: tuple[tuple[str, float], ...] = ()
    values: Mapping[str, Any] = field(default_factory=dict)
    tags: Mapping[str, str] = field(default_factory=dict)
    parameters: Mapping[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """``error``, ``fail`` (a claim failed), ``pass`` (claims checked, all pass) or ``-``."""
        if not self.ok:
            return "error"
        if self.failed:
            return "fail"
        return "pass" if self.passed else "-"


@dataclass(frozen=True)
class CampaignOptions:
    """How to run a campaign.

    Attributes:
        out_dir: where every output goes (created).
        formats: ``("html",)``, ``("rerun",)`` or both.
        jobs: local worker processes (1 = in this process); with ``scheduler``, the local
            processes that draw the statistics' figures.
        scheduler: Dask scheduler address (``tcp://host:8786``): the trials run there.
        compare: also write duct-vs-quad comparison pages per task.
        force: redo every trial even when its inputs did not change.
        setup: set-up values of the experiments by task (``{"cart": {"payload_kg": 3.87}}``)
            for the paper check, where the trials' manifests do not record them.
        allow_roots: directories outside a trial's directory its manifest's sources may be in
            (``--allow-root``; :func:`ductam_logs.parsers.loader.check_confined`).
        group_by: the grouping of the statistics besides task x mode (keys: ``task``,
            ``mode``, tag names).
        compare_groups: pairs of group names to compare besides duct against quad.
        export: formats of :func:`ductam_logs.export.export_trial` written for every trial
            into ``out_dir/export`` (``()``: none).
    """

    out_dir: Path
    formats: tuple[str, ...] = ("html", "rerun")
    jobs: int = 1
    scheduler: str | None = None
    compare: bool = True
    force: bool = False
    setup: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    allow_roots: tuple[Path, ...] = ()
    group_by: tuple[str, ...] = ("task", "mode")  # = campaign_report.DEFAULT_GROUPING
    compare_groups: tuple[tuple[str, str], ...] = ()
    export: tuple[str, ...] = ()


@dataclass(frozen=True)
class CampaignResult:
    """What a campaign run wrote."""

    outcomes: tuple[TrialOutcome, ...]
    index: Path
    csv: Path
    parquet: Path
    comparisons: tuple[Path, ...]
    redone: int
    reused: int
    seconds: float
    check_passed: int = 0
    check_failed: int = 0
    check_known_gaps: int = 0
    check_blocking: int = 0
    stats: CampaignStats | None = None

    @property
    def errors(self) -> int:
        return sum(not o.ok for o in self.outcomes)

    @property
    def failed_claims(self) -> int:
        """Claims failed: per trial, and in the campaign-wide check (comparisons too); known
        model gaps (claims.toml ``model_gap``) aside, stale gap records included."""
        return max(sum(o.failed for o in self.outcomes), self.check_blocking)


# --------------------------------------------------------------------------- discovery
def _sniffs(path: Path) -> bool:
    from ductam_logs.errors import ParseError
    from ductam_logs.parsers.registry import detect

    try:
        detect(path)
    except (ParseError, OSError):
        return False
    return True


def _walk(root: Path) -> Iterator[tuple[Path, list[str], list[str]]]:
    """Top-down ``(directory, subdirectories, files)`` like :func:`os.walk`, without recursion.

    ``os.walk`` and ``Path.rglob`` recurse in Python 3.11 and raise RecursionError on a tree
    about 1000 levels deep; this walks with an explicit stack, so depth costs only memory. The
    caller may prune ``subdirectories`` in place. Symbolic links to directories are not followed
    (no loops); only regular files are listed (a FIFO or device would block or never end).
    """
    stack = [root]
    while stack:
        here = stack.pop()
        dirs: list[str] = []
        files: list[str] = []
        try:
            with os.scandir(here) as it:
                for entry in it:
                    try:
                        if entry.is_dir(follow_symlinks=False):
                            dirs.append(entry.name)
                        elif entry.is_file():
                            files.append(entry.name)
                    except OSError:
                        continue
        except OSError:
            continue
        yield here, dirs, files
        stack.extend(here / d for d in sorted(dirs, reverse=True))


def _inode(path: Path) -> tuple[int, int] | None:
    """(device, inode) of a directory: one ``stat`` (``resolve`` costs one per path component)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_dev, st.st_ino


def _files_under(directory: Path) -> tuple[Path, ...]:
    return tuple(sorted(here / f for here, dirs, files in _walk(directory) for f in files
                        if not f.startswith(".")))


def _manifest_inputs(directory: Path) -> tuple[Path, ...]:
    """Every file under a trial directory, and every source its manifest names elsewhere.

    A source given by an absolute path (or ``../``, inside an allowed root) is outside the
    directory; without it in the hash, replacing it would leave the old report "unchanged".
    A manifest that cannot be read adds nothing here (loading the trial reports why).
    """
    files = set(_files_under(directory))
    try:
        from ductam_logs.model.manifest import read_manifest

        sources = [e.path for e in read_manifest(directory / MANIFEST).sources]
    except Exception:  # any failure is reported when the trial is loaded
        sources = []
    for src in sources:
        if src.is_dir():
            files.update(_files_under(src))
        elif src.is_file() or not src.exists():
            files.add(src)  # a missing one is hashed as unreadable: its appearance is a change
    return tuple(sorted(files))


def discover(root: Path, exclude: Sequence[Path] = ()) -> list[TrialInput]:
    """Every trial under ``root``, sorted by path.

    A directory with ``trial.toml`` is one trial (not searched further); a directory a parser
    recognises (a ROS 2 bag) is one trial; any other file a parser recognises is a bare-log
    trial. Hidden entries and the ``exclude`` directories (the output) are skipped.

    Raises:
        UsageError: ``root`` is not a directory.
    """
    if not root.is_dir():
        raise UsageError(root, "campaign input is not a directory")
    skip = {_inode(p) for p in exclude} - {None}
    found: list[tuple[Path, tuple[Path, ...]]] = []
    for here, dirs, files in _walk(root):
        if skip and _inode(here) in skip:
            dirs[:] = []
            continue
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        if (here / MANIFEST).is_file():
            found.append((here, _manifest_inputs(here)))
            dirs[:] = []
            continue
        if here != root and _sniffs(here):
            found.append((here, _files_under(here)))
            dirs[:] = []
            continue
        for name in sorted(files):
            p = here / name
            if name.startswith(".") or p.suffix.lower() in _SKIP_SUFFIXES:
                continue
            if _sniffs(p):
                found.append((p, (p,)))
    found.sort()
    rels = [(path.relative_to(root).as_posix() or path.name).replace("/", "-")
            for path, _ in found]
    return [TrialInput(key, path, inputs)
            for key, (path, inputs) in zip(unique_stems(rels), found, strict=True)]


def input_hash(trial: TrialInput, formats: Sequence[str]) -> str:
    """SHA-256 over the tool version, the formats (report and ``export:`` ones), and every input
    file's name and bytes."""
    h = hashlib.sha256()
    h.update(f"ductam-logs {__version__}\0{','.join(sorted(formats))}\0".encode())
    for f in trial.files:
        try:
            rel = f.relative_to(trial.path).as_posix() if f != trial.path else f.name
        except ValueError:
            rel = str(f)   # a source outside the trial directory: its full path
        h.update(rel.encode() + b"\0")
        try:
            if f.exists() and not f.is_file():
                raise OSError(f"{f} is not a regular file")  # a FIFO would block the read
            with f.open("rb") as fh:
                while block := fh.read(1 << 20):
                    h.update(block)
        except OSError as err:
            h.update(f"unreadable: {err}".encode())
        h.update(b"\0")
    return h.hexdigest()


def _hash_inputs(trials: Sequence[TrialInput], formats: Sequence[str],
                 warm: Sequence[str] | None = None) -> dict[str, str]:
    """:func:`input_hash` of every trial, by key; with ``warm``, :func:`_warm_imports` of those
    modules meanwhile: the hashing runs in a thread (file reads and SHA-256 of 1 MiB blocks
    release the GIL, so it proceeds while the imports run), joined before this returns (the
    process pool then forks a single-threaded process)."""
    if warm is None:
        return {t.key: input_hash(t, formats) for t in trials}
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="ductam-hash") as pool:
        hashed = pool.submit(lambda: {t.key: input_hash(t, formats) for t in trials})
        _warm_imports(warm)
        return hashed.result()


def _input_bytes(trial: TrialInput) -> int:
    """Size of a trial's input files, bytes: the order of the tasks (largest first)."""
    total = 0
    for f in trial.files:
        try:
            total += f.stat().st_size
        except OSError:
            continue
    return total


# --------------------------------------------------------------------------- one trial
@dataclass(frozen=True, eq=False)
class _Done:
    """One trial through the pipeline: its outcome, and its report when it was reported."""

    outcome: TrialOutcome
    reported: ReportedTrial | None = None


def trial_parameters(trial: Trial) -> dict[str, str]:
    """The trial's flight-controller parameters, name -> value as text (the parameter
    differences of the campaign are computed over this mapping).

    Read from ``Trial.parameters`` (:mod:`ductam_logs.model.parameters`): the values at the
    start of each source's log (a name two sources log: the first source's value).
    """
    out: dict[str, str] = {}
    for s in trial.parameters:
        for p in s.parameters:
            out.setdefault(p.name, str(p.value))
    return out


def _export(trial: Trial, key: str, out_dir: Path, formats: tuple[str, ...]
            ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Export ``trial`` (named ``key``) into ``out_dir/export``: (files relative to
    ``out_dir``, warnings)."""
    from ductam_logs.export import export_trial

    named = replace(trial, meta=replace(trial.meta, name=key))
    result = export_trial(named, formats, out_dir / EXPORT_DIR)
    files = tuple(f.relative_to(out_dir).as_posix() if f.is_relative_to(out_dir) else str(f)
                  for f in result.files)
    return files, result.warnings


@dataclass(frozen=True)
class _Labels:
    """task, mode and ``[setup]`` tags as a manifest states them ("" / {} when it does not)."""

    task: str = ""
    mode: str = ""
    tags: Mapping[str, str] = field(default_factory=dict)


def _raw_labels(trial: TrialInput) -> _Labels:
    """The labels of a trial whose loading failed, read from its TOML as is (no validation:
    the manifest may be what failed), so that its group counts it."""
    manifest = trial.path / MANIFEST if trial.path.is_dir() else trial.path
    if manifest.name != MANIFEST or not manifest.is_file():
        return _Labels()
    import tomllib

    try:
        doc = tomllib.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return _Labels()
    setup = doc.get("setup")
    return _Labels(str(doc.get("task", "")), str(doc.get("mode", "")),
                   {str(k): str(v) for k, v in setup.items()} if isinstance(setup, dict) else {})


def _run_trial(trial: TrialInput, out_dir: str, formats: tuple[str, ...],
               digest: str, allow_roots: tuple[str, ...] = (),
               export: tuple[str, ...] = ()) -> _Done:
    """Load ``trial`` and run the per-trial pipeline on it (and the exports); errors become
    the outcome."""
    started = time.perf_counter()
    base = TrialOutcome(key=trial.key, path=str(trial.path), ok=False, input_hash=digest)
    try:
        import ductam_logs

        loaded = ductam_logs.load(trial.path, allow_roots=allow_roots)
        done = report_trial(loaded, Path(out_dir), trial.key, formats, back_link="index.html")
        exported, warnings = (_export(loaded, trial.key, Path(out_dir), export) if export
                              else ((), ()))
        report = done.report
        if formats or export:  # the overlays' series, read back by the statistics step
            write_trace(Path(out_dir), trace_of(report, trial.key))
            exported += (trace_file(trial.key),)
        a, b = report.trial.time_span()
        passed, failed = report.verdicts
        labels = labels_for(report.trial)
        return _Done(replace(
            base, ok=True, name=loaded.meta.name, task=loaded.meta.task.value,
            mode=loaded.meta.mode.value, duration_s=float(b - a) if math.isfinite(a) else None,
            passed=passed, failed=failed, known_gaps=report.known_gaps,
            metrics=table_row(report.metrics_json),
            outputs=tuple(p.name for p in done.outputs) + exported,
            seconds=time.perf_counter() - started,
            missing=tuple(k.value for k in missing_streams(report.trial)),
            variant=labels.variant, seed=labels.seed, setup=labels.setup,
            values=dict(report.metrics_json), tags=dict(loaded.meta.extra),
            parameters=trial_parameters(loaded), warnings=warnings), done)
    except Exception as err:
        text = str(err) if isinstance(err, DuctamError) else f"{type(err).__name__}: {err}"
        raw = _raw_labels(trial)
        return _Done(replace(base, error=text.splitlines()[0] if text else type(err).__name__,
                             seconds=time.perf_counter() - started, task=raw.task,
                             mode=raw.mode, tags=raw.tags))


def process_trial(trial: TrialInput, out_dir: str, formats: tuple[str, ...],
                  digest: str = "", allow_roots: tuple[str, ...] = (),
                  export: tuple[str, ...] = ()) -> TrialOutcome:
    """Load, measure, report (and export, in ``export`` formats) one trial; never raises
    (errors become the outcome).

    Top-level and picklable so that process pools and Dask workers can run it.
    """
    return _run_trial(trial, out_dir, formats, digest, allow_roots, export).outcome


@dataclass(frozen=True)
class ComparisonMember:
    """A trial of a comparison page: ``write``: it is redone (its outputs written, its outcome
    returned); else it is measured only for the page (its cached outcome stays)."""

    trial: TrialInput
    digest: str
    write: bool


@dataclass(frozen=True)
class ComparisonOutcome:
    """What :func:`process_comparison` did: the outcomes of the members it redid, the page's
    file name, and why the page was not written (``""``: written)."""

    outcomes: tuple[TrialOutcome, ...]
    name: str
    error: str = ""


def process_comparison(members: tuple[ComparisonMember, ...], out_dir: str,
                       formats: tuple[str, ...], allow_roots: tuple[str, ...] = (),
                       export: tuple[str, ...] = ()) -> ComparisonOutcome:
    """Run the pipeline on the trials of one comparison and write the page from their reports
    (each trial measured once); never raises. Top-level and picklable, like
    :func:`process_trial`."""
    done = [_run_trial(m.trial, out_dir, formats if m.write else (), m.digest, allow_roots,
                       export if m.write else ()) for m in members]
    name = comparison_file([m.trial.key for m in members])
    outcomes = tuple(d.outcome for d, m in zip(done, members, strict=True) if m.write)
    reported = [d.reported for d in done if d.reported is not None]
    if len(reported) < len(done):
        failed = [d.outcome for d in done if d.reported is None]
        return ComparisonOutcome(outcomes, name, "; ".join(f"{o.key}: {o.error}"
                                                           for o in failed))
    try:
        write_comparison(reported, Path(out_dir), back_link="index.html")
    except Exception as err:
        return ComparisonOutcome(outcomes, name, f"{type(err).__name__}: {err}")
    return ComparisonOutcome(outcomes, name)


# --------------------------------------------------------------------------- executors
def _pool_context() -> Any:
    """``fork`` when it is safe (:func:`~ductam_logs.forking.may_fork`): workers start in
    milliseconds."""
    import multiprocessing as mp

    return mp.get_context("fork" if may_fork() else "spawn")


def _warm_imports(modules: Iterable[str] = ()) -> None:
    """Import the per-trial modules once in the parent, so forked workers share them.

    Always the pipeline's own entry modules; then ``modules`` (:func:`_warm_modules`: the
    libraries the trials import when they first need them). Best effort: a module that is not
    installed or fails to import is skipped (the trial that needs it reports the error).
    """
    import importlib

    import ductam_logs.parsers.loader
    import ductam_logs.reports.html  # noqa: F401

    for name in modules:
        try:
            importlib.import_module(name)
        except Exception:  # a failed import is the trial's error, not the campaign's
            continue


#: What a trial imports only when it first needs it (function-local imports, measured with
#: ``python -X importtime`` on a simulated trial; tests/test_campaign_scale.py checks that a
#: trial imports each of them and, after them, no library of the list's packages): by input
#: file suffix the readers, by output format the writers (the metrics import no scipy module:
#: metrics/dsp.py, model/rotations.py; the packaged ROS type store is built only for a bag
#: whose own definitions lack a type, parsers/ros/typesys.py). A parser package stands for
#: all its modules. The parent imports them before forking the workers, which then share them:
#: a forked worker importing its own copy cost about 1 s of CPU each on 2 quiet cores, 2 s
#: under load (bench/README.md). A guess from file names: a wrong one costs time, never an
#: output.
_WARM_ROS: tuple[str, ...] = ("rosbags.highlevel", "rosbags.typesys",
                               "rosbags.typesys.stores.empty", "rosbags.serde",
                               "rosbags.serde.primitives", "zstandard", "ductam_logs.parsers.ros")
_WARM_BY_SUFFIX: Mapping[str, tuple[str, ...]] = {
    ".ulg": ("ductam_logs.parsers.ulog",),
    ".mcap": _WARM_ROS, ".db3": _WARM_ROS, ".bag": _WARM_ROS,
    ".csv": ("ductam_logs.parsers.csv",),
}
#: rerun starts a tokio runtime at import; the forked workers' ``.rrd`` files hold the same
#: data as with rerun imported in each worker (``rerun rrd compare --unordered``, 2026-12-18).
_WARM_BY_FORMAT: Mapping[str, tuple[str, ...]] = {"rerun": ("rerun", "rerun.blueprint")}


def _warm_modules(trials: Iterable[TrialInput], formats: Iterable[str]) -> tuple[str, ...]:
    """The modules :func:`_warm_imports` imports for these trials and output formats, in
    order: a package of ``ductam_logs`` expands to its modules."""
    import importlib.util
    import pkgutil

    names: dict[str, None] = {}
    suffixes = {f.suffix.lower() for t in trials for f in t.files}
    for suffix in sorted(suffixes & _WARM_BY_SUFFIX.keys()):
        names.update(dict.fromkeys(_WARM_BY_SUFFIX[suffix]))
    for fmt in formats:
        names.update(dict.fromkeys(_WARM_BY_FORMAT.get(fmt, ())))
    out: dict[str, None] = {}
    for name in names:
        out[name] = None
        if name.startswith("ductam_logs."):
            spec = importlib.util.find_spec(name)  # imports the parents only
            if spec is not None and spec.submodule_search_locations:
                out.update(dict.fromkeys(
                    f"{name}.{m.name}" for m in sorted(
                        pkgutil.iter_modules(spec.submodule_search_locations),
                        key=lambda m: m.name)))
    return tuple(out)


def _end_imports(forked_figures: bool = False) -> None:
    """Import what only the campaign's end uses (scipy.special for the statistics, matplotlib for
    the figures, pyarrow for ``metrics.parquet``); with ``forked_figures`` (the figures are
    drawn in processes forked from this one) also draw one figure in memory, so that each of
    those processes inherits matplotlib's backends and fonts loaded
    (:func:`~ductam_logs.reports.campaign_report.warm_up_figures`)."""
    import matplotlib.figure  # noqa: F401
    import pyarrow.parquet  # noqa: F401
    import scipy.special  # noqa: F401  (metrics/student_t.py: the t intervals and tests)

    import ductam_logs.reports.campaign_report  # noqa: F401

    if forked_figures:
        from ductam_logs.reports.campaign_report import warm_up_figures

        warm_up_figures()


#: How long connecting to a Dask scheduler may take (connect, then its first handshake), s.
SCHEDULER_TIMEOUT_S = 10.0
#: Largest first handshake message a Dask scheduler sends (its real one is under 100 bytes).
_HANDSHAKE_MAX_BYTES = 1 << 20


def scheduler_address(text: str) -> str:
    """A Dask scheduler address: ``tcp://HOST:PORT`` (``HOST:PORT`` gets ``tcp://``).

    Other Dask schemes (``tls://``, ``ucx://``, ``inproc://``) are passed on unchanged.

    Raises:
        UsageError: no host or no numeric port (``notaurl``, ``tcp://host``).
    """
    from urllib.parse import urlsplit

    address = text.strip()
    if "://" not in address:
        address = f"tcp://{address}"
    parts = urlsplit(address)
    if parts.scheme != "tcp":
        return address
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None or parts.path not in ("", "/"):
        raise UsageError("--scheduler", f"expected tcp://HOST:PORT, got {text!r}")
    return address


def probe_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> None:
    """Check that a ``tcp://`` address is a Dask scheduler before :class:`distributed.Client`.

    A Dask comm sends a handshake as soon as a connection opens: an 8-byte little-endian
    length, then the message. The client library waits on that read without a time limit (a
    listener that never answers hangs it) and trusts the length (an HTTP server's reply asks
    for exabytes). Here both are bounded: ``timeout_s`` for connect and first bytes, and a
    length between 1 and 1 MiB.

    Raises:
        ReportError: nothing listens, no answer within ``timeout_s``, or not a Dask scheduler.
    """
    import socket
    import struct
    from urllib.parse import urlsplit

    parts = urlsplit(address)
    host, port = parts.hostname or "", parts.port or 0
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as sock:
            sock.settimeout(timeout_s)
            head = b""
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except TimeoutError as err:
        raise ReportError(address, f"the Dask scheduler did not answer within {timeout_s:g} s"
                          ) from err
    except OSError as err:
        raise ReportError(address, f"cannot reach the Dask scheduler: {err.strerror or err}"
                          ) from err
    if len(head) < 8:
        raise ReportError(address, "not a Dask scheduler (it closed the connection)")
    (length,) = struct.unpack("<Q", head)
    if not 0 < length <= _HANDSHAKE_MAX_BYTES:
        raise ReportError(address, f"not a Dask scheduler (it answered {head!r})")


def run_parallel(calls: Sequence[tuple[Callable[..., Any], tuple[Any, ...]]], jobs: int,
             scheduler: str | None) -> Generator[tuple[int, Any], None, None]:
    """Run ``fn(*args)`` for every call; yields (index, result or exception) as they finish."""
    if not calls:
        return
    if scheduler:
        try:
            from distributed import Client
            from distributed import as_completed as dask_completed
        except ImportError as err:
            raise ReportError("--scheduler", "dask.distributed is not installed; install "
                              "`pip install ductam-logs[dask]`") from err
        address = scheduler_address(scheduler)
        if address.startswith("tcp://"):
            probe_scheduler(address)
        try:
            client = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S:.0f}s")
        except Exception as err:  # distributed raises OSError, TimeoutError, ValueError, ...
            raise ReportError(scheduler, f"cannot reach the Dask scheduler: "
                              f"{type(err).__name__}: {err}") from err
        from distributed import KilledWorker

        try:
            futures = [client.submit(fn, *args, pure=False) for fn, args in calls]
            index = {f.key: i for i, f in enumerate(futures)}
            killed: list[int] = []
            for fut in dask_completed(futures):
                try:
                    yield index[fut.key], fut.result()
                except KilledWorker:
                    killed.append(index[fut.key])
                except Exception as err:
                    yield index[fut.key], err
            # Tasks that were on a worker when it died: retried one at a time, so that a task
            # which kills its worker again fails alone (Dask counts every task on the dead
            # worker as suspicious, the innocent ones too).
            for i in sorted(killed):
                fn, args = calls[i]
                try:
                    yield i, client.submit(fn, *args, pure=False).result()
                except KilledWorker as err:
                    yield i, ReportError("worker", "the Dask worker running it died (killed or "
                                         f"crashed), twice: {err}")
                except Exception as err:
                    yield i, err
        finally:
            client.close()
        return
    if jobs <= 1 or len(calls) == 1:
        for i, (fn, args) in enumerate(calls):
            try:
                yield i, fn(*args)
            except Exception as err:
                yield i, err
        return
    _warm_imports()
    broken: list[int] = []
    yield from _pool_round(calls, range(len(calls)), jobs, broken)
    # A worker died (killed, out of memory, a crash in native code): the pool is broken and
    # every call not finished in it failed with BrokenProcessPool. Each of those is retried
    # alone in its own one-worker pool, ``jobs`` at a time, so a call that kills its worker
    # again fails by itself and no other call is lost.
    for start in range(0, len(broken), jobs):
        batch = broken[start:start + jobs]
        pools = [ProcessPoolExecutor(max_workers=1, mp_context=_pool_context(),
                                     initializer=_worker_init) for _ in batch]
        try:
            pending = {pool.submit(calls[i][0], *calls[i][1]): i
                       for pool, i in zip(pools, batch, strict=True)}
            for fut in as_completed(pending):
                try:
                    yield pending[fut], fut.result()
                except BrokenProcessPool as err:
                    yield pending[fut], ReportError(
                        "worker", f"the worker process died (killed or crashed), twice: {err}")
                except Exception as err:
                    yield pending[fut], err
        finally:
            for pool in pools:
                pool.shutdown(wait=True, cancel_futures=True)


def _pool_round(calls: Sequence[tuple[Callable[..., Any], tuple[Any, ...]]],
                indices: Iterable[int], jobs: int, broken: list[int]
                ) -> Iterator[tuple[int, Any]]:
    """Run the calls in one pool; the indices of those lost to a dead worker go to ``broken``."""
    wanted = list(indices)
    with ProcessPoolExecutor(max_workers=min(jobs, len(wanted)), mp_context=_pool_context(),
                             initializer=_worker_init) as ex:
        pending: dict[Future[Any], int] = {ex.submit(calls[i][0], *calls[i][1]): i
                                           for i in wanted}
        for fut in as_completed(pending):
            try:
                yield pending[fut], fut.result()
            except BrokenProcessPool:
                broken.append(pending[fut])
            except Exception as err:
                yield pending[fut], err
    broken.sort()


def _worker_init() -> None:
    """In each pool worker: die with the parent (SIGKILL of the campaign leaves no orphans).

    Linux: the kernel sends SIGKILL when the parent exits (``PR_SET_PDEATHSIG``). Elsewhere a
    daemon thread checks every second that the parent is still the same process.
    """
    import signal
    import sys

    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0:  # 1 = PR_SET_PDEATHSIG
                if os.getppid() != parent:  # the parent died before prctl took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="ductam-parent-watch", daemon=True).start()


# --------------------------------------------------------------------------- state
def _load_state(out_dir: Path) -> dict[str, TrialOutcome]:
    path = out_dir / STATE_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if doc.get("tool_version") != __version__:
        return {}
    out = {}
    for key, item in doc.get("trials", {}).items():
        if "tags" not in item or "known_gaps" not in item:  # a state from before the
            continue                 # statistics or the known-gap count: redo the trial
        try:
            out[key] = TrialOutcome(**{
                **item, "outputs": tuple(item.get("outputs", ())),
                "missing": tuple(item.get("missing", ())),
                "warnings": tuple(item.get("warnings", ())),
                "setup": tuple((str(k), float(v)) for k, v in item.get("setup", ()))})
        except TypeError:
            continue
    return out


#: At most this often (s) the state file is rewritten while trials finish, after the first
#: finished trial (saved at once) and before the end (saved then).
STATE_SAVE_INTERVAL_S = 1.0
#: ``.NAME.HOST-PID.RANDOM.tmp``: a temporary output (ductam_logs.atomic.temp_prefix).
_TEMP_NAME = re.compile(r"^\..+\.(?P<host>[A-Za-z0-9_]+)-(?P<pid>\d+)\.[^./]+\.tmp$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: it exists, owned by someone else
        return True
    return True


def remove_stale_temp_files(out_dir: Path) -> int:
    """Delete the temporary outputs a killed run left in ``out_dir``; returns how many.

    Only files named by :func:`ductam_logs.atomic.temp_prefix` whose writer (host and
    PID in the name) is this host and no longer running are removed: a campaign running beside
    this one on the same ``--out``, or a Dask worker on another host, keeps its files.
    """
    host = temp_host()
    removed = 0
    try:
        entries = list(os.scandir(out_dir))
    except OSError:
        return 0
    for entry in entries:
        m = _TEMP_NAME.match(entry.name)
        if m is None or m["host"] != host or _alive(int(m["pid"])):
            continue
        try:
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed += 1
        except OSError:
            continue
    return removed


def _state_entry(o: TrialOutcome) -> dict[str, Any]:
    """One trial of the state file (``cached`` is a property of a run, not stored)."""
    return {**asdict(o), "metrics": dict(o.metrics), "values": dict(o.values),
            "tags": dict(o.tags), "parameters": dict(o.parameters), "cached": False}


class _StateWriter:
    """Writes the state file, ``json.dumps(doc, indent=1, sort_keys=True)`` of ``{"tool_version":
    ..., "trials": {key: entry}}`` byte for byte, each outcome serialized once: the saves while
    trials finish and the last one only join the texts."""

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = out_dir
        self._texts: dict[str, tuple[TrialOutcome, str]] = {}

    def add(self, o: TrialOutcome) -> None:
        """Serialize ``o`` now (a later :meth:`save` with it only joins)."""
        self._text(o)

    def _text(self, o: TrialOutcome) -> str:
        hit = self._texts.get(o.key)
        if hit is not None and hit[0] is o:
            return hit[1]
        # the entry as json.dumps(indent=1) writes it two levels deep (doc -> trials -> key)
        text = json.dumps(_state_entry(o), indent=1, sort_keys=True).replace("\n", "\n  ")
        self._texts[o.key] = (o, text)
        return text

    def save(self, outcomes: Iterable[TrialOutcome]) -> None:
        entries = {o.key: o for o in outcomes}
        trials = ",\n".join(f"  {json.dumps(k)}: {self._text(entries[k])}"
                            for k in sorted(entries))
        body = f"{{\n{trials}\n }}" if trials else "{}"
        write_text_atomic(self.out_dir / STATE_FILE,
                          f'{{\n "tool_version": {json.dumps(__version__)},\n "trials": {body}\n}}')


def _peek(trial: TrialInput) -> tuple[str, str]:
    """(task, mode) from a trial's manifest without loading it; ("", "") when unknown."""
    manifest = trial.path / MANIFEST if trial.path.is_dir() else trial.path
    if manifest.name != MANIFEST or not manifest.is_file():
        return "", ""
    from ductam_logs.errors import ParseError
    from ductam_logs.model.manifest import read_manifest

    try:
        m = read_manifest(manifest)
    except ParseError:
        return "", ""
    return m.task.value, (m.mode.value if m.mode is not None else "")


def comparison_groups(trials: Sequence[TrialInput]) -> list[tuple[TrialInput, TrialInput]]:
    """Per task, the first duct and the first quad trial (by key), when both exist.

    Read from the manifests, so the comparisons can run in the same pool as the trials.
    """
    labels = {t.key: _peek(t) for t in trials}
    groups = []
    for task in sorted({task for task, _ in labels.values() if task and task != "unknown"}):
        duct = [t for t in trials if labels[t.key] == (task, "duct")]
        quad = [t for t in trials if labels[t.key] == (task, "quad")]
        if duct and quad:
            groups.append((duct[0], quad[0]))
    return groups


def outcome_observations(o: TrialOutcome, setup: Mapping[str, Mapping[str, float]] | None = None
                         ) -> tuple[Observation, ...]:
    """The paper check's observations of one trial (none when it was not reported)."""
    if not o.ok:
        return ()
    labels = TrialLabels(o.task, o.mode, o.variant, o.seed, o.setup)
    return tuple(observations_for(o.values, labels, o.name, (setup or {}).get(o.task)))


def campaign_check(outcomes: Sequence[TrialOutcome],
                   setup: Mapping[str, Mapping[str, float]] | None = None,
                   observations: Sequence[Sequence[Observation]] | None = None) -> CheckReport:
    """Every paper claim evaluated over all reported trials (metrics layer's CheckReport).

    ``observations``: :func:`outcome_observations` of each outcome, in the same order, when
    the caller made them already (the campaign does as each trial finishes)."""
    if observations is None:
        observations = [outcome_observations(o, setup) for o in outcomes]
    elif len(observations) != len(outcomes):
        raise ValueError(f"{len(observations)} observation lists for {len(outcomes)} outcomes")
    return evaluate_claims([x for obs in observations for x in obs])


@dataclass(frozen=True, eq=False)
class _EndParts:
    """The per-trial parts of the campaign's end outputs (:class:`_EndBuilder`)."""

    index_row: str
    metric_row: Mapping[str, Any]
    observations: tuple[Observation, ...]
    trace: EntryTrace


class _EndBuilder:
    """The per-trial parts of the index page, the metric tables, the paper check and the
    overlays, made as each trial's outcome arrives (while the other trials run), so that the
    campaign's end only assembles them, in the trials' order: the same outputs as made from
    all the outcomes at the end, whatever order they arrived in (tests/test_campaign_scale.py).
    An outcome not added (reused from the state) or replaced since is made at the end."""

    def __init__(self, out_dir: Path, setup: Mapping[str, Mapping[str, float]]) -> None:
        self.out_dir = out_dir
        self.setup = setup
        self._parts: dict[str, tuple[TrialOutcome, _EndParts]] = {}

    def _make(self, o: TrialOutcome) -> _EndParts:
        return _EndParts(index_row(o), metric_row(o), outcome_observations(o, self.setup),
                         entry_trace(self.out_dir, o))

    def add(self, o: TrialOutcome) -> None:
        """Make ``o``'s parts now."""
        self._parts[o.key] = (o, self._make(o))

    def outcome(self, key: str) -> TrialOutcome:
        """The outcome last added for ``key``.

        Raises:
            KeyError: none was added.
        """
        return self._parts[key][0]

    def parts(self, ordered: Sequence[TrialOutcome]) -> list[_EndParts]:
        """The parts of each of ``ordered`` (made now for one not added as it is)."""
        out = []
        for o in ordered:
            hit = self._parts.get(o.key)
            out.append(hit[1] if hit is not None and hit[0] is o else self._make(o))
        return out


@dataclass(frozen=True, eq=False)
class _EndOutputs:
    """What the campaign's end wrote (:func:`_write_end`): the files and the check's counts."""

    tables: MetricTables
    index: Path
    passed: int
    failed: int
    known_gaps: int
    blocking: int
    stats: CampaignStats


def _write_end(out: Path, ordered: Sequence[TrialOutcome], comparisons: Sequence[Path],
               options: CampaignOptions, made: _EndBuilder) -> _EndOutputs:
    """The campaign's end outputs from every trial's outcome, in the trials' order: the metric
    tables, ``check.json``, the statistics and their figures (in ``options.jobs`` forked
    processes), ``index.html``. ``made``: the per-trial parts made so far (the rest now);
    ``comparisons``: the comparison pages written."""
    from ductam_logs.reports.campaign_report import write_campaign_stats

    parts = made.parts(ordered)
    frame = metric_table(ordered, [p.metric_row for p in parts])
    tables = write_metric_tables(out, ordered, frame)
    check = campaign_check(ordered, options.setup, [p.observations for p in parts])
    write_check_json(out, check)
    # the figures in ``jobs`` forked processes, also after a Dask run: the pool has shut down
    # and a closed Client stops its threads, so this process is single-threaded again (render
    # checks that and draws here otherwise)
    stats = write_campaign_stats(out, ordered, options.group_by, options.compare_groups,
                                 workers=options.jobs, frame=frame,
                                 traces=[p.trace for p in parts])
    index = write_index(out, ordered, comparisons, check=check, stats=stats,
                        rows=[p.index_row for p in parts])
    return _EndOutputs(tables, index, check.passed, check.failed, check.known_gaps,
                       check.blocking, stats)


@dataclass(frozen=True, eq=False)
class _EndRequest:
    """To the end's process: every trial has its outcome, make the end outputs.

    ``ordered``: the outcomes in the trials' order, each passed on already as its key (the
    end's process has that very outcome, its parts made: an unpickled copy would not be it)."""

    ordered: tuple[TrialOutcome | str, ...]
    comparisons: tuple[Path, ...]
    options: CampaignOptions


def _end_server(conn: Any, out: Path, setup: Mapping[str, Mapping[str, float]]) -> None:
    """The end's process (:class:`_ForkedEnd`): the end's imports and the figures' warm-up
    first, then each outcome's parts as it arrives, then the outputs (:func:`_write_end`) on an
    :class:`_EndRequest`; answers ``("ok", _EndOutputs)`` or ``("error", text)``. Returns when
    the parent closes the connection (or dies: EOF)."""
    _worker_init()                 # dies with the parent
    _end_imports(True)             # the figures are drawn in processes forked from this one
    made = _EndBuilder(out, setup)
    try:
        while True:
            msg = conn.recv()
            if isinstance(msg, TrialOutcome):
                made.add(msg)
                continue
            try:
                ordered = [made.outcome(o) if isinstance(o, str) else o for o in msg.ordered]
                conn.send(("ok", _write_end(out, ordered, msg.comparisons, msg.options, made)))
            except Exception as err:  # the parent makes the end itself and meets the error
                conn.send(("error", f"{type(err).__name__}: {err}"))
            return
    except (EOFError, OSError):
        return
    finally:
        conn.close()


class _ForkedEnd:
    """The campaign's end made in a process forked at the start, before the parent imports the
    trials' libraries for its workers.

    With local workers the start is serial: the parent imports what the trials need (about
    1 s of CPU) and forks the workers after it, one core idle meanwhile. The end's process
    does the end's imports (matplotlib, pyarrow.parquet, the statistics, about 0.8 s) and the
    figures' warm-up on that core, instead of the parent doing them while both workers run;
    then it makes each outcome's parts as the parent passes it on (:class:`_EndBuilder`) and
    the outputs at the end (:func:`_write_end`, the same function as in one process: the same
    bytes, tests/test_campaign_scale.py). If the process fails or dies, the parent makes the
    end itself (the same outputs, or the same error raised here)."""

    def __init__(self, out: Path, setup: Mapping[str, Mapping[str, float]]) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_end_server, args=(child, out, setup),
                                 name="ductam-campaign-end")
        self._proc.start()
        child.close()
        self._out = out
        self._setup = setup
        self._ok = True
        self._sent: dict[str, TrialOutcome] = {}

    def add(self, o: TrialOutcome) -> None:
        """Pass ``o`` on (its parts are made there while the trials run)."""
        if self._ok:
            try:
                self._conn.send(o)
                self._sent[o.key] = o
            except OSError:        # the process died: the end is made here
                self._ok = False

    def finish(self, ordered: Sequence[TrialOutcome], comparisons: Sequence[Path],
               options: CampaignOptions, meanwhile: Callable[[], None] = lambda: None
               ) -> _EndOutputs:
        """The end outputs, made there (or here if that failed); ``meanwhile`` is called once
        the end's process has them to make, before waiting for it (the campaign shuts its pool
        down then: the workers exit while the end is made)."""
        try:
            try:
                asked = self._ok and self._ask(_EndRequest(
                    tuple(o.key if self._sent.get(o.key) is o else o for o in ordered),
                    tuple(comparisons), options))
            finally:
                meanwhile()
            if asked:
                kind, value = self._conn.recv()
                if kind == "ok":
                    return value
        except (OSError, EOFError):
            pass
        finally:
            self.close()
        return _write_end(self._out, ordered, comparisons, options,
                          _EndBuilder(self._out, self._setup))

    def _ask(self, request: _EndRequest) -> bool:
        """Send ``request``; False if the process is gone (the end is made here)."""
        try:
            self._conn.send(request)
        except OSError:
            return False
        return True

    def close(self) -> None:
        """Close the connection (the process returns) and reap the process."""
        self._conn.close()
        self._proc.join(timeout=30.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()


# --------------------------------------------------------------------------- the campaign
def run_campaign(root: Path, options: CampaignOptions, progress: Progress | None = None,
                 trials: Sequence[TrialInput] | None = None) -> CampaignResult:
    """Discover, process (in parallel, incrementally) and index every trial under ``root``.

    ``trials``: what :func:`discover` returned for ``root`` with the output excluded, when the
    caller already has it (the command counts the trials for its progress bar first).

    Raises:
        UsageError: ``root`` is not a directory or holds no trial, or ``jobs`` < 1.
        ReportError: the output directory cannot be written, or the scheduler is unreachable.
    """
    started = time.perf_counter()
    if options.jobs < 1:
        raise UsageError("--jobs", f"must be at least 1, got {options.jobs}")
    out = options.out_dir
    trials = list(trials) if trials is not None else discover(root, exclude=[out])
    if not trials:  # before the output directory is made: nothing written for nothing found
        raise UsageError(root, "no trials found (looked for trial.toml, logs, bag directories)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ReportError(out, f"cannot create output directory: {err.strerror}") from err
    remove_stale_temp_files(out)
    state = {} if options.force else _load_state(out)
    export = _export_formats(options.export)
    # Local workers: the end is made in a process forked now, while this one is single-
    # threaded and before it imports the trials' libraries (_ForkedEnd).
    forked_end = (_ForkedEnd(out, options.setup)
                  if options.scheduler is None and options.jobs > 1 and len(trials) > 1
                  and may_fork() else None)
    try:
        return _run(options, trials, state, export, forked_end, progress, started)
    finally:
        if forked_end is not None:
            forked_end.close()


def _run(options: CampaignOptions, trials: Sequence[TrialInput],
         state: Mapping[str, TrialOutcome], export: tuple[str, ...],
         forked_end: _ForkedEnd | None, progress: Progress | None, started: float
         ) -> CampaignResult:
    """:func:`run_campaign` once the output directory and the end's process exist."""
    out = options.out_dir
    outcomes: dict[str, TrialOutcome] = {}
    # Every trial redone (no state, or --force) on local workers: the parent imports what the
    # trials need while the inputs are hashed; else that waits for the trials to redo.
    local = options.scheduler is None
    warm_early = local and options.jobs > 1 and len(trials) > 1 and not state
    digests = _hash_inputs(trials, (*options.formats, *(f"export:{f}" for f in export)),
                           _warm_modules(trials, options.formats) if warm_early else None)
    redo: set[str] = set()
    for trial in trials:
        old = state.get(trial.key)
        if (old is not None and old.input_hash == digests[trial.key] and old.ok
                and all((out / f).is_file() for f in old.outputs)):
            outcomes[trial.key] = replace(old, cached=True)
        else:
            redo.add(trial.key)
    roots = tuple(str(r) for r in options.allow_roots)
    bar = progress or Progress(len(trials), "campaign", quiet=True)
    for o in outcomes.values():
        bar.step(o.key, "unchanged")
    # A comparison page runs the pipeline on its trials in one task (each measured once, the
    # page drawn from those reports): the longest tasks, queued first in the same pool; then
    # the per-trial tasks, largest inputs first (longest processing time first), so the short
    # ones fill the workers' tails and the workers finish together.
    calls: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []
    comparisons: list[Path] = []
    in_groups: set[str] = set()
    if options.compare and "html" in options.formats:
        pairs = comparison_groups(trials)
        for pair in sorted(pairs, key=lambda pair: -sum(_input_bytes(t) for t in pair)):
            keys = [t.key for t in pair]
            page_path = out / comparison_file(keys)
            comparisons.append(page_path)
            if not page_path.is_file() or any(k in redo for k in keys):
                members = tuple(ComparisonMember(t, digests[t.key], t.key in redo)
                                for t in pair)
                calls.append((process_comparison,
                              (members, str(out), options.formats, roots, export)))
                in_groups.update(k for k in keys if k in redo)
    n_compare = len(calls)
    singles = sorted((t for t in trials if t.key in redo and t.key not in in_groups),
                     key=lambda t: -_input_bytes(t))
    calls += [(process_trial, (t, str(out), options.formats, digests[t.key], roots, export))
              for t in singles]

    saved: float | None = None          # the first finished trial is saved at once
    state_file = _StateWriter(out)
    # each outcome's end parts: made in the end's process, or here
    parts_sink = forked_end if forked_end is not None else _EndBuilder(out, options.setup)

    def record(result: TrialOutcome) -> None:
        nonlocal saved
        outcomes[result.key] = result
        state_file.add(result)  # serialized now, while the other trials run
        parts_sink.add(result)  # its index row, table row, check observations and trace too
        status = "ok" if result.ok else f"error: {result.error}"
        for w in result.warnings:
            bar.message(f"{result.key}: {w}")
        bar.step(result.key, status, f"{result.seconds:.2f} s, {', '.join(result.outputs)}")
        if saved is None or time.monotonic() - saved >= STATE_SAVE_INTERVAL_S:
            # progress saved as trials finish: a re-run after a kill redoes only the rest
            # (the first at once: a short campaign may finish within the interval)
            state_file.save(outcomes.values())
            saved = time.monotonic()

    # Local workers: forked from this process once it imported what every trial needs
    # (shared, not imported again in each worker); the end's imports are done in the end's
    # process (_ForkedEnd). Without it (Dask, or this process may not fork) the end's imports
    # (and the figures' warm-up, about 0.8 s of CPU) are done here with the first result,
    # while the workers run: on a Dask cluster its workers are not on this machine's cores.
    # Left until a core is free (the last task running), most of them came after the last
    # result: the last tasks are the shortest (largest first), a core is idle for less than
    # half a task (measured, bench/README.md). With one job, after the trials.
    if local and options.jobs > 1 and len(calls) > 1 and not warm_early:
        _warm_imports(_warm_modules([t for t in trials if t.key in redo], options.formats))
    forked_figures = options.jobs > 1
    ended = forked_end is not None

    def end_imports() -> None:
        nonlocal ended
        if not ended:
            _end_imports(forked_figures)
            ended = True

    results = run_parallel(calls, options.jobs, options.scheduler)
    try:
        _collect(results, len(calls), n_compare, calls, singles, digests, record, bar,
                 end_imports if not local or options.jobs > 1 else None)
        if forked_end is None:
            results.close()
        end_imports()
        ordered = tuple(outcomes[t.key] for t in trials)
        existing = [p for p in comparisons if p.is_file()]
        # with the end's process: the pool shuts down (its workers exit) while the end is made
        end = (parts_sink.finish(ordered, existing, options, meanwhile=results.close)
               if isinstance(parts_sink, _ForkedEnd)
               else _write_end(out, ordered, existing, options, parts_sink))
    finally:
        results.close()
    for w in end.stats.warnings:
        bar.message(w)
    state_file.save(ordered)
    bar.close()
    return CampaignResult(ordered, end.index, end.tables.csv, end.tables.parquet,
                          tuple(existing), redone=len(redo), reused=len(trials) - len(redo),
                          seconds=time.perf_counter() - started,
                          check_passed=end.passed, check_failed=end.failed,
                          check_known_gaps=end.known_gaps, check_blocking=end.blocking,
                          stats=end.stats)


def _collect(results: Iterator[tuple[int, Any]], count: int, n_compare: int,
             calls: Sequence[tuple[Callable[..., Any], tuple[Any, ...]]],
             singles: Sequence[TrialInput], digests: Mapping[str, str],
             record: Callable[[TrialOutcome], None], bar: Progress,
             first: Callable[[], None] | None) -> None:
    """Record every task's outcomes as :func:`run_parallel` yields them, up to the ``count``-th
    result (the generator is left open: its caller closes it, shutting the pool down).
    ``first``: called with the first result (the end's imports while the workers run)."""
    if count == 0:
        return
    for done, (i, result) in enumerate(results, start=1):
        if first is not None:
            first()
            first = None
        if i < n_compare:
            members = calls[i][1][0]
            if isinstance(result, BaseException):
                bar.message(f"comparison failed: {type(result).__name__}: {result}")
                for m in members:
                    if m.write:
                        record(TrialOutcome(m.trial.key, str(m.trial.path), ok=False,
                                            input_hash=m.digest, error=f"worker failed: "
                                            f"{type(result).__name__}: {result}"))
            else:
                for o in result.outcomes:
                    record(o)
                if result.error:
                    bar.message(f"comparison {result.name} not written: {result.error}")
        else:
            trial = singles[i - n_compare]
            if isinstance(result, BaseException):
                result = TrialOutcome(trial.key, str(trial.path), ok=False,
                                      input_hash=digests[trial.key],
                                      error=f"worker failed: {type(result).__name__}: {result}")
            record(result)
        if done == count:
            return


def _export_formats(formats: Sequence[str]) -> tuple[str, ...]:
    """The export formats checked up front (an unknown one is a usage error before any work)."""
    if not formats:
        return ()
    from ductam_logs.export import parse_formats

    try:
        return tuple(f.value for f in parse_formats(formats))
    except UsageError as err:
        raise UsageError("--export", err.reason) from err
