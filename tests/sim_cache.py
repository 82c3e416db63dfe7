"""Simulated runs shared by the whole test session (and by pytest-xdist's workers).

``simulate_cached(scenario, mode, seed, **overrides)`` returns what
``ductam_logs.sim.simulate`` returns, bit for bit (the simulator is deterministic per seed), but
simulates each (scenario, mode, seed, overrides) once: the result is pickled into a directory
below ``$DUCTAM_TEST_SIM_CACHE`` (tests/conftest.py sets it: pytest's cache directory, so a
re-run of an unchanged tree simulates nothing) named by a hash of every file of the
``ductam_logs`` package and the numpy / scipy versions: any change to the code starts afresh
(:func:`prune` removes the other versions' entries).
Each call unpickles a fresh object, so no test sees another's mutations. A per-key file lock
makes concurrent workers wait for one simulation instead of running it twice.

``fill_batch(scenario, mode, seeds, **overrides)`` simulates the missing seeds as one vectorized
batch (``simulate_batch``: about the CPU of one run for three) and stores each run under its
own key. ``simulate_batch``'s contract is that run ``i`` is bit-identical to
``simulate(scenario, mode, seeds[i])``, aborted runs included (``tests/test_sim_cache.py`` and
``tests/test_sim_interactions.py`` pin it).

Tests of the simulator itself (determinism, batches, overrides) call ``simulate`` directly;
this is for tests that *use* a simulated run.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import pickle
import time
from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

import ductam_logs
from ductam_logs.sim import simulate as _simulate

#: Environment variable naming the cache directory (unset: no disk cache, simulate each call).
ENV = "DUCTAM_TEST_SIM_CACHE"
#: Environment variable naming a file to which each lookup appends ``hit|miss|batch key cpu_s``
#: (unset: off); ``cpu_s`` is the CPU of the simulation (0 for a hit).
LOG_ENV = "DUCTAM_TEST_SIM_LOG"
PACKAGE = Path(ductam_logs.__file__).resolve().parent


@cache
def code_hash() -> str:
    """SHA-256 over every file of the installed ``ductam_logs`` tree (path and bytes) and the
    versions of the numerical libraries the simulator uses."""
    import numpy
    import scipy

    h = hashlib.sha256(f"numpy {numpy.__version__} scipy {scipy.__version__}".encode())
    for path in sorted(PACKAGE.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(PACKAGE)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_key(scenario: str, mode: str, seed: int, overrides: dict[str, Any]) -> str:
    """File name of one run (in the code hash's directory): readable prefix, then a hash of
    the exact arguments."""
    mode_s = getattr(mode, "value", str(mode))
    args = repr((scenario, mode_s, int(seed), sorted(overrides.items())))
    digest = hashlib.sha256(args.encode()).hexdigest()[:20]
    return f"{scenario}-{mode_s}-s{int(seed)}-{digest}"


def prune(root: Path) -> None:
    """Remove the entries of other versions of the code (keeps the cache to one tree's runs)."""
    import shutil

    if root.is_dir():
        for old in root.iterdir():
            if old.is_dir() and old.name != code_hash():
                shutil.rmtree(old, ignore_errors=True)


def _directory() -> Path | None:
    root = os.environ.get(ENV)
    if not root:
        return None
    directory = Path(root) / code_hash()
    directory.mkdir(parents=True, exist_ok=True)
    return directory


def _read(target: Path) -> Any | None:
    """The cached run, or None (missing, or a damaged or stale entry, then removed)."""
    if not target.is_file():
        return None
    try:
        with target.open("rb") as f:
            return pickle.load(f)
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
        target.unlink(missing_ok=True)
        return None


def _write(target: Path, result: Any) -> None:
    tmp = target.with_suffix(f".tmp{os.getpid()}")
    with tmp.open("wb") as f:
        pickle.dump(result, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, target)


def _log(event: str, key: str, cpu_s: float) -> None:
    log = os.environ.get(LOG_ENV)
    if log:
        with open(log, "a", encoding="utf-8") as f:
            f.write(f"{event} {key} {cpu_s:.2f}\n")


def simulate_cached(scenario: str, mode: str, seed: int = 0, **overrides: Any) -> Any:
    """``ductam_logs.sim.simulate(scenario, mode, seed, **overrides)``, simulated once."""
    directory = _directory()
    if directory is None:
        return _simulate(scenario, mode, seed, **overrides)
    key = cache_key(scenario, mode, seed, overrides)
    target = directory / f"{key}.pickle"
    with (directory / f"{key}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)          # released when the file closes
        result = _read(target)
        if result is None:
            cpu0 = time.process_time()
            result = _simulate(scenario, mode, seed, **overrides)
            _write(target, result)
            _log("miss", key, time.process_time() - cpu0)
        else:
            _log("hit", key, 0.0)
        return result


def fill_batch(scenario: str, mode: str, seeds: tuple[int, ...], **overrides: Any) -> None:
    """Put the runs of ``seeds`` into the cache: the missing ones simulated as one batch.
    No-op without a cache."""
    from ductam_logs.sim import simulate_batch

    directory = _directory()
    if directory is None:
        return
    keys = sorted({cache_key(scenario, mode, s, overrides): int(s) for s in seeds}.items())
    with contextlib.ExitStack() as stack:
        for key, _ in keys:                       # one order for every process: no deadlock
            lock = stack.enter_context((directory / f"{key}.lock").open("w"))
            fcntl.flock(lock, fcntl.LOCK_EX)
        missing = [(key, seed) for key, seed in keys
                   if _read(directory / f"{key}.pickle") is None]
        if not missing:
            return
        cpu0 = time.process_time()
        batch = simulate_batch(scenario, mode, [seed for _, seed in missing], **overrides)
        _log("batch", "+".join(key for key, _ in missing), time.process_time() - cpu0)
        for (key, _), result in zip(missing, batch.results, strict=True):
            _write(directory / f"{key}.pickle", result)


@contextlib.contextmanager
def cached_simulations() -> Iterator[None]:
    """Inside: ``ductam_logs.sim.simulate`` is :func:`simulate_cached` (for code that imports it
    at call time: the CLI, ``experiments.run_experiment``; forked process pools inherit it)."""
    import ductam_logs.sim

    saved = ductam_logs.sim.simulate
    ductam_logs.sim.simulate = simulate_cached
    try:
        yield
    finally:
        ductam_logs.sim.simulate = saved
