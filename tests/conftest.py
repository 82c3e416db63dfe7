"""Shared fixtures. Real sample logs are read from ../shared/data (never copied here).

Expensive set-ups are built once per session and shared (also by pytest-xdist's workers):

* simulated runs: ``tests/sim_cache.py`` pickles each (scenario, mode, seed, overrides) once under
  pytest's cache directory (keyed by a hash of the package's code): use ``simulate_cached`` or
  the ``simulations_cached`` fixture (routes ``ductam_logs.sim.simulate`` through the cache,
  also in forked worker processes);
* ``paper_runs``: every paper experiment with the check's seeds 0-2, simulate -> files -> load ->
  metrics (``experiments.run_experiments``), once per session: the README blocks and the paper
  check are evaluated on these runs. The three seeds of an experiment are simulated as one
  vectorized batch into the cache first (``sim_cache.fill_batch``).

Under ``pytest -n N`` (pytest-xdist, plain ``--dist load``) the tests go to the workers module by
module (module fixtures are built once), the modules using ``paper_runs`` as one unit, the
heaviest first (see :func:`pytest_xdist_make_scheduler`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from sim_cache import ENV as SIM_CACHE_ENV
from sim_cache import cached_simulations, fill_batch, prune

#: The real sample logs recorded by other tools (see its SOURCES.md).
SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

#: The seeds of ``ductam-report check`` (``--seed 0 --runs 3``) and of the README's blocks.
PAPER_SEEDS = (0, 1, 2)

#: Modules that use ``paper_runs``: one xdist work unit (the session fixture is built once).
PAPER_RUN_MODULES = ("tests/test_metrics_check_full.py", "tests/test_readme.py")

#: Modules sent to the xdist workers first (the longest by wall time, measured with
#: ``DUCTAM_TEST_CPU_LOG``, see bench/README.md); the others follow in collection order.
#: Only the order: a stale entry costs a little wall time.
HEAVY_FIRST = (
    "paper-runs",
    "tests/test_report_pages.py",
    "tests/test_campaign.py",
    "tests/test_sim_core.py",
    "tests/test_calibrate.py",
    "tests/test_mutations.py",
    "tests/test_campaign_scale.py",
    "tests/test_harden_dask.py",
    "tests/test_report_browser.py",
    "tests/test_fuzz_parsers.py",
    "tests/test_harden_campaign.py",
    "tests/test_export.py",
    "tests/test_sim_interactions.py",
    "tests/test_metrics_sim.py",
    "tests/test_inspect_cmd.py",
    "tests/test_ulog_reader.py",
)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ../shared/data; skips the test with a clear reason when it is absent."""
    if not (SHARED_DATA / "SOURCES.md").is_file():
        pytest.skip(f"real sample logs not found at {SHARED_DATA} (../shared/data is absent)")
    return SHARED_DATA


# ----------------------------------------------------------------------- simulated runs
def pytest_configure(config: pytest.Config) -> None:
    """Point ``sim_cache`` at pytest's cache directory (a per-run temporary one without the
    cache plugin); xdist workers inherit the controller's environment variable."""
    if os.environ.get(SIM_CACHE_ENV) or hasattr(config, "workerinput"):
        return
    cache = getattr(config, "cache", None)
    if cache is not None:
        directory = Path(cache.mkdir("ductam-sim"))
        prune(directory)
    else:
        import shutil
        import tempfile

        directory = Path(tempfile.mkdtemp(prefix="ductam-sim-cache-"))
        config.add_cleanup(lambda: shutil.rmtree(directory, ignore_errors=True))
    os.environ[SIM_CACHE_ENV] = str(directory)


@pytest.fixture
def simulations_cached() -> Iterator[None]:
    """``ductam_logs.sim.simulate`` reads the session's cache during the test (and in the
    process pools it forks): for tests that use simulated runs, not for the simulator's own."""
    with cached_simulations():
        yield


@pytest.fixture(scope="session")
def paper_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, ...]:
    """Every experiment of the paper (``PAPER_EXPERIMENTS``) with seeds 0-2, each simulated,
    written as the lab's files, loaded back and measured (``run_experiments``, 2 processes):
    what ``ductam-report check`` and ``scripts/readme.py`` compute."""
    pytest.importorskip("ductam_logs.sim", reason="the simulator is not available")
    from concurrent.futures import ProcessPoolExecutor

    from ductam_logs.experiments import PAPER_EXPERIMENTS, run_experiments

    # the 3 seeds of each experiment as one vectorized batch (sim_cache.fill_batch), then the
    # files, loads and metrics from the cache
    with ProcessPoolExecutor(max_workers=2) as pool:
        for done in [pool.submit(fill_batch, e.simulated, e.mode, PAPER_SEEDS,
                                 **dict(e.overrides)) for e in PAPER_EXPERIMENTS]:
            done.result()
    with cached_simulations():
        results = run_experiments(PAPER_EXPERIMENTS, seeds=PAPER_SEEDS,
                                  directory=tmp_path_factory.mktemp("paper_runs"), jobs=2)
    return tuple(results)


# ------------------------------------------------------------------- CPU per test
#: Environment variable: a file to which each test's CPU seconds are appended (unset: off).
CPU_LOG_ENV = "DUCTAM_TEST_CPU_LOG"


def _cpu_seconds() -> float:
    """CPU of this process and of its reaped children (process pools, CLI runs), seconds."""
    t = os.times()
    return time.process_time() + t.children_user + t.children_system


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    """With ``DUCTAM_TEST_CPU_LOG=FILE``: append ``cpu_s wall_s nodeid`` per test (set-up, call
    and teardown: a session fixture counts on the first test that uses it), one line each,
    from every xdist worker (appends of one short line are atomic)."""
    log = os.environ.get(CPU_LOG_ENV)
    if not log:
        yield
        return
    cpu0, wall0 = _cpu_seconds(), time.perf_counter()
    yield
    cpu, wall = _cpu_seconds() - cpu0, time.perf_counter() - wall0
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    with open(log, "a", encoding="utf-8") as f:
        f.write(f"{cpu:.3f} {wall:.3f} {worker} {item.nodeid}\n")


# ------------------------------------------------------------------- xdist scheduling
def _unit(nodeid: str) -> str:
    module = nodeid.split("::", 1)[0]
    return "paper-runs" if module in PAPER_RUN_MODULES else module


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """On xdist workers: the heaviest units first (every worker collects the same order)."""
    if not hasattr(config, "workerinput"):
        return
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}
    order = {id(item): i for i, item in enumerate(items)}
    items.sort(key=lambda it: (rank.get(_unit(it.nodeid), len(rank)), order[id(it)]))


@pytest.hookimpl(optionalhook=True)          # a hook of pytest-xdist: fine without it
def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """With plain ``-n N`` (``--dist load``): one work unit per module (``paper-runs`` for the
    modules sharing ``paper_runs``), handed out in the workers' (heaviest-first) order."""
    if config.getoption("dist") != "load":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class ModuleScheduling(LoadScopeScheduling):  # type: ignore[misc]
        def _split_scope(self, nodeid: str) -> str:
            return _unit(nodeid)

    config.option.loadscopereorder = False
    return ModuleScheduling(config, log)
