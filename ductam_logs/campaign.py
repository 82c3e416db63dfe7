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

and writes itself

* ``<trial>.html`` / ``<trial>.rrd`` per trial, and ``compare-*.html`` for each task flown in
  both modes (duct against quad), rendered by the reports layer from loaded trials;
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
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ductam_logs import __version__
from ductam_logs.errors import ReportError, UsageError
from ductam_logs.reports.atomic import write_text_atomic
from ductam_logs.reports.escape import safe_name
from ductam_logs.reports.index import write_check_json, write_index, write_metric_tables
from ductam_logs.reports.progress import Progress

if TYPE_CHECKING:
    from ductam_logs.metrics.check import CheckReport

__all__ = [
    "STATE_FILE",
    "CampaignOptions",
    "CampaignResult",
    "TrialInput",
    "TrialOutcome",
    "campaign_check",
    "comparison_groups",
    "discover",
    "input_hash",
    "process_trial",
    "run_campaign",
    "run_parallel",
]

STATE_FILE = ".ductam-campaign.json"
MANIFEST = "trial.toml"
_NOT_METRICS = {"null_reasons", "alignment", "notes"}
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
        passed / failed: paper claims checked on this trial.
        metrics: every scalar metric by dotted name (value None when it does not apply).
        outputs: output file names written (relative to the output directory).
        seconds: processing time, s.
        input_hash: content hash of the inputs this outcome was made from.
        cached: reused from a previous run.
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
        jobs: local worker processes (1 = in this process).
        scheduler: Dask scheduler address (``tcp://host:8786``); overrides ``jobs``.
        compare: also write duct-vs-quad comparison pages per task.
        force: redo every trial even when its inputs did not change.
        setup: set-up values of the experiments by task (``{"cart": {"payload_kg": 3.87}}``)
            for the paper check, where the trials' manifests do not record them.
    """

    out_dir: Path
    formats: tuple[str, ...] = ("html", "rerun")
    jobs: int = 1
    scheduler: str | None = None
    compare: bool = True
    force: bool = False
    setup: Mapping[str, Mapping[str, float]] = field(default_factory=dict)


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

    @property
    def errors(self) -> int:
        return sum(not o.ok for o in self.outcomes)

    @property
    def failed_claims(self) -> int:
        """Claims failed: per trial, and in the campaign-wide check (comparisons too)."""
        return max(sum(o.failed for o in self.outcomes), self.check_failed)


# --------------------------------------------------------------------------- discovery
def _sniffs(path: Path) -> bool:
    from ductam_logs.errors import ParseError
    from ductam_logs.parsers.registry import detect

    try:
        detect(path)
    except (ParseError, OSError):
        return False
    return True


def _files_under(directory: Path) -> tuple[Path, ...]:
    return tuple(sorted(p for p in directory.rglob("*") if p.is_file()
                        and not p.name.startswith(".")))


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
    skip = {p.resolve() for p in exclude}
    found: list[tuple[Path, tuple[Path, ...]]] = []
    for current, dirs, files in os.walk(root):
        here = Path(current)
        if here.resolve() in skip:
            dirs[:] = []
            continue
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        if (here / MANIFEST).is_file():
            found.append((here, _files_under(here)))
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
    out: list[TrialInput] = []
    seen: set[str] = set()
    for path, inputs in sorted(found):
        rel = path.relative_to(root).as_posix() or path.name
        stem = safe_name(rel.replace("/", "-"))
        key, n = stem, 2
        while key in seen:
            key, n = f"{stem}-{n}", n + 1
        seen.add(key)
        out.append(TrialInput(key, path, inputs))
    return out


def input_hash(trial: TrialInput, formats: Sequence[str]) -> str:
    """SHA-256 over the tool version, the formats, and every input file's name and bytes."""
    h = hashlib.sha256()
    h.update(f"ductam-logs {__version__}\0{','.join(sorted(formats))}\0".encode())
    for f in trial.files:
        try:
            rel = f.relative_to(trial.path).as_posix() if f != trial.path else f.name
        except ValueError:
            rel = f.name
        h.update(rel.encode() + b"\0")
        try:
            with f.open("rb") as fh:
                while block := fh.read(1 << 20):
                    h.update(block)
        except OSError as err:
            h.update(f"unreadable: {err}".encode())
        h.update(b"\0")
    return h.hexdigest()


# --------------------------------------------------------------------------- one trial
def _flat_metrics(doc: Mapping[str, Any], prefix: str = "") -> dict[str, float | str | None]:
    out: dict[str, float | str | None] = {}
    for key, value in doc.items():
        if not prefix and key in _NOT_METRICS:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            if "value" in value and set(value) <= {"value", "reason", "unit"}:
                inner = value.get("value")
                out[name] = float(inner) if isinstance(inner, int | float) else (
                    None if inner is None else str(inner))
            else:
                out.update(_flat_metrics(value, f"{name}."))
        elif isinstance(value, bool):
            out[name] = float(value)
        elif isinstance(value, int | float):
            out[name] = float(value) if math.isfinite(float(value)) else None
        elif isinstance(value, str) or value is None:
            out[name] = value
        elif isinstance(value, list | tuple):
            out[f"{name}.count"] = float(len(value))
    return out


def process_trial(trial: TrialInput, out_dir: str, formats: tuple[str, ...],
                  digest: str = "") -> TrialOutcome:
    """Load, measure and report one trial; never raises (errors become the outcome).

    Top-level and picklable so that process pools and Dask workers can run it.
    """
    started = time.perf_counter()
    base = TrialOutcome(key=trial.key, path=str(trial.path), ok=False, input_hash=digest)
    try:
        import ductam_logs
        from ductam_logs.reports.content import assemble, missing_streams
        from ductam_logs.reports.html import write_trial_html
        from ductam_logs.reports.metrics_bridge import labels_for
        from ductam_logs.reports.rerun_rec import write_recording

        loaded = ductam_logs.load(trial.path)
        report = assemble(loaded)
        out = Path(out_dir)
        outputs = []
        if "html" in formats:
            outputs.append(write_trial_html(report, out, f"{trial.key}.html",
                                            back_link="index.html").name)
        if "rerun" in formats:
            outputs.append(write_recording(report, out, f"{trial.key}.rrd").name)
        a, b = report.trial.time_span()
        passed, failed = report.verdicts
        metrics = report.metrics_json.get("metrics", report.metrics_json)
        labels = labels_for(report.trial)
        return replace(
            base, ok=True, name=loaded.meta.name, task=loaded.meta.task.value,
            mode=loaded.meta.mode.value, duration_s=float(b - a) if math.isfinite(a) else None,
            passed=passed, failed=failed, metrics=_flat_metrics(metrics),
            outputs=tuple(outputs), seconds=time.perf_counter() - started,
            missing=tuple(k.value for k in missing_streams(report.trial)),
            variant=labels.variant, seed=labels.seed, setup=labels.setup,
            values={k: v for k, v in metrics.items() if k not in _NOT_METRICS})
    except Exception as err:
        from ductam_logs.errors import DuctamError

        text = str(err) if isinstance(err, DuctamError) else f"{type(err).__name__}: {err}"
        return replace(base, error=text.splitlines()[0] if text else type(err).__name__,
                       seconds=time.perf_counter() - started)


def _compare(paths: tuple[str, ...], keys: tuple[str, ...], out_dir: str) -> str:
    """Write one comparison page of already-reported trials; returns its file name."""
    import ductam_logs
    from ductam_logs.reports.comparison import render_comparison_html
    from ductam_logs.reports.content import assemble

    reports = [assemble(ductam_logs.load(Path(p))) for p in paths]
    name = safe_name("compare-" + "-vs-".join(keys)) + ".html"
    write_text_atomic(Path(out_dir) / name,
                      render_comparison_html(reports, [f"{k}.html" for k in keys],
                                             back_link="index.html"))
    return name


# --------------------------------------------------------------------------- executors
def _pool_context() -> Any:
    """``fork`` when it is safe (one thread, POSIX): workers start in milliseconds."""
    import multiprocessing as mp

    if "fork" in mp.get_all_start_methods() and threading.active_count() == 1:
        return mp.get_context("fork")
    return mp.get_context("spawn")


def _warm_imports() -> None:
    """Import the heavy modules once in the parent, so forked workers share them."""
    import matplotlib.figure  # noqa: F401

    import ductam_logs.parsers.loader
    import ductam_logs.reports.html  # noqa: F401


def run_parallel(calls: Sequence[tuple[Callable[..., Any], tuple[Any, ...]]], jobs: int,
             scheduler: str | None) -> Iterator[tuple[int, Any]]:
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
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as err:
            raise ReportError(scheduler, f"cannot reach the Dask scheduler: {err}") from err
        try:
            futures = [client.submit(fn, *args, pure=False) for fn, args in calls]
            index = {f.key: i for i, f in enumerate(futures)}
            for fut in dask_completed(futures):
                try:
                    yield index[fut.key], fut.result()
                except Exception as err:
                    yield index[fut.key], err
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
    with ProcessPoolExecutor(max_workers=min(jobs, len(calls)), mp_context=_pool_context()) as ex:
        pending: dict[Future[Any], int] = {ex.submit(fn, *args): i
                                           for i, (fn, args) in enumerate(calls)}
        for fut in as_completed(pending):
            try:
                yield pending[fut], fut.result()
            except Exception as err:
                yield pending[fut], err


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
        try:
            out[key] = TrialOutcome(**{
                **item, "outputs": tuple(item.get("outputs", ())),
                "missing": tuple(item.get("missing", ())),
                "setup": tuple((str(k), float(v)) for k, v in item.get("setup", ()))})
        except TypeError:
            continue
    return out


def _save_state(out_dir: Path, outcomes: Iterable[TrialOutcome]) -> None:
    doc = {"tool_version": __version__,
           "trials": {o.key: {**asdict(o), "metrics": dict(o.metrics), "values": dict(o.values),
                              "cached": False} for o in outcomes}}
    write_text_atomic(out_dir / STATE_FILE, json.dumps(doc, indent=1, sort_keys=True))


def _peek(trial: TrialInput) -> tuple[str, str]:
    """(task, mode) from a trial's manifest without loading it; ("", "") when unknown."""
    manifest = trial.path / MANIFEST if trial.path.is_dir() else trial.path
    if manifest.name != MANIFEST or not manifest.is_file():
        return "", ""
    from ductam_logs.errors import ParseError
    from ductam_logs.parsers.manifest import read_manifest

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


def campaign_check(outcomes: Sequence[TrialOutcome],
                   setup: Mapping[str, Mapping[str, float]] | None = None
                   ) -> CheckReport | None:
    """Every paper claim evaluated over all reported trials (metrics layer's CheckReport)."""
    try:
        from ductam_logs.metrics.check import evaluate_claims
        from ductam_logs.reports.metrics_bridge import TrialLabels, observations_for
    except ImportError:
        return None
    obs = []
    for o in outcomes:
        if o.ok:
            labels = TrialLabels(o.task, o.mode, o.variant, o.seed, o.setup)
            obs.extend(observations_for(o.values or o.metrics, labels, o.name,
                                        (setup or {}).get(o.task)))
    return evaluate_claims(obs)


# --------------------------------------------------------------------------- the campaign
def run_campaign(root: Path, options: CampaignOptions,
                 progress: Progress | None = None) -> CampaignResult:
    """Discover, process (in parallel, incrementally) and index every trial under ``root``.

    Raises:
        UsageError: ``root`` is not a directory, or ``jobs`` < 1.
        ReportError: the output directory cannot be written, or the scheduler is unreachable.
    """
    started = time.perf_counter()
    if options.jobs < 1:
        raise UsageError("--jobs", f"must be at least 1, got {options.jobs}")
    out = options.out_dir
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ReportError(out, f"cannot create output directory: {err.strerror}") from err
    trials = discover(root, exclude=[out])
    state = {} if options.force else _load_state(out)
    outcomes: dict[str, TrialOutcome] = {}
    todo: list[tuple[TrialInput, str]] = []
    for trial in trials:
        digest = input_hash(trial, options.formats)
        old = state.get(trial.key)
        if (old is not None and old.input_hash == digest and old.ok
                and all((out / f).is_file() for f in old.outputs)):
            outcomes[trial.key] = replace(old, cached=True)
        else:
            todo.append((trial, digest))
    comparisons_wanted = options.compare and "html" in options.formats
    bar = progress or Progress(len(trials), "campaign", quiet=True)
    for o in outcomes.values():
        bar.step(o.key, "unchanged")
    # Comparison pages load two trials each, so they are the longest tasks: queued first in
    # the same pool (longest first), the short per-trial tasks then fill the workers' tails.
    calls: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []
    comparisons: list[Path] = []
    if comparisons_wanted:
        redone = {t.key for t, _ in todo}
        for pair in comparison_groups(trials):
            keys = tuple(t.key for t in pair)
            name = safe_name("compare-" + "-vs-".join(keys)) + ".html"
            comparisons.append(out / name)
            if not (out / name).is_file() or any(k in redone for k in keys):
                calls.append((_compare, (tuple(str(t.path) for t in pair), keys, str(out))))
    n_compare = len(calls)
    calls += [(process_trial, (t, str(out), options.formats, d)) for t, d in todo]
    for i, result in run_parallel(calls, options.jobs, options.scheduler):
        if i < n_compare:
            if isinstance(result, BaseException):
                bar.message(f"comparison failed: {type(result).__name__}: {result}")
            continue
        trial, digest = todo[i - n_compare]
        if isinstance(result, BaseException):
            result = TrialOutcome(trial.key, str(trial.path), ok=False, input_hash=digest,
                                  error=f"worker failed: {type(result).__name__}: {result}")
        outcomes[trial.key] = result
        status = "ok" if result.ok else f"error: {result.error}"
        bar.step(result.key, status, f"{result.seconds:.2f} s, {', '.join(result.outputs)}")
    ordered = tuple(outcomes[t.key] for t in trials)
    tables = write_metric_tables(out, ordered)
    existing = [p for p in comparisons if p.is_file()]
    check = campaign_check(ordered, options.setup)
    if check is not None:
        write_check_json(out, check)
    index = write_index(out, ordered, existing, check=check)
    _save_state(out, ordered)
    bar.close()
    return CampaignResult(ordered, index, tables.csv, tables.parquet, tuple(existing),
                          redone=len(todo), reused=len(trials) - len(todo),
                          seconds=time.perf_counter() - started,
                          check_passed=check.passed if check is not None else 0,
                          check_failed=check.failed if check is not None else 0)
