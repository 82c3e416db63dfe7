"""The Dask path against a real cluster and against things that are not one (issue 12 items
5 and 11, and "Beyond"): a scheduler and two workers started as separate processes on loopback.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
import report_trials as rt

from ductam_logs.campaign import (
    CampaignOptions,
    CampaignResult,
    probe_scheduler,
    run_campaign,
    run_parallel,
    scheduler_address,
)
from ductam_logs.cli.campaign_cmd import DASK_WORKER_ENV
from ductam_logs.cli.main import main
from ductam_logs.errors import ReportError, UsageError
from ductam_logs.model.trial import Mode

ROOT = Path(__file__).resolve().parents[1]


class _Listener:
    """A TCP listener on loopback that accepts and then stays silent or answers like HTTP."""

    def __init__(self, answer: bytes | None) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.answer = answer
        self.conns: list[socket.socket] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.answer is not None:
                conn.sendall(self.answer)

    def close(self) -> None:
        for c in self.conns:
            c.close()
        self.sock.close()


# The real-cluster test first: its pool campaign (``pool_lab``) must run while this process has
# a single thread. The listeners below leave their accept threads behind and a Dask client its
# offload thread; with more than one thread campaign._pool_context starts the pool's workers
# with ``spawn`` (each importing everything again) instead of ``fork``.


def _free_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as s:
        return int(s.getsockname()[1])


def _wait_for_workers(address: str, n: int, timeout_s: float) -> None:
    from distributed import Client

    with Client(address, timeout="30s") as client:
        client.wait_for_workers(n, timeout=timeout_s)


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; stopped afterwards."""
    pytest.importorskip("distributed", reason="dask.distributed not installed")
    dask = shutil.which("dask", path=str(Path(sys.executable).parent))
    if dask is None:
        pytest.skip("the `dask` command is not installed beside this Python")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask-logs")
    # a LocalCluster run earlier in this process (tests/test_campaign.py) leaves Dask's
    # MALLOC_TRIM_THRESHOLD_ in os.environ; a worker started from a shell without it is meant
    env = {**{k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"},
           "PYTHONPATH": str(ROOT),
           # started as docs/campaign.md and the command's help tell a user to
           **dict(DASK_WORKER_ENV),
           # a task whose worker dies fails at once (the default retries it 3 times)
           "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=(logs / "scheduler.log").open("w"),
                              start_new_session=True)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen(
                [dask, "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}"],
                env=env, stdout=subprocess.DEVNULL, stderr=(logs / f"w{i}.log").open("w"),
                start_new_session=True))          # its own group: the nanny and its worker
        deadline = time.monotonic() + 120
        while True:
            try:
                probe_scheduler(address, timeout_s=2.0)
                break
            except ReportError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)                 # a refused connect costs nothing
        _wait_for_workers(address, 2, 120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        # a nanny lingers for seconds after its worker closed (the old 10 s, then 3 s, grace
        # was idle wall): after 1 s the process group goes, the nanny and its worker together
        deadline = time.monotonic() + 1
        for p in procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=30)


@pytest.fixture(scope="module")
def silent_campaign(tmp_path_factory: pytest.TempPathFactory
                    ) -> Iterator[tuple[subprocess.Popen[str], _Listener, Path]]:
    """``ductam-report campaign --scheduler`` at a listener that accepts and never answers, as
    a subprocess started here and left running: it waits the scheduler timeout (10 s,
    ``campaign.SCHEDULER_TIMEOUT_S``) before it gives up, idle wall that the real-cluster test
    (which asks for this fixture) fills; test_campaign_at_a_silent_listener_exits_with_one_line
    then collects its exit code and stderr."""
    listener = _Listener(None)
    base = tmp_path_factory.mktemp("silent")
    rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), base / "lab" / "f8")
    proc = subprocess.Popen(
        [sys.executable, "-m", "ductam_logs.cli.main", "campaign", str(base / "lab"),
         "--out", str(base / "out"), "--scheduler", listener.address],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        yield proc, listener, base / "lab"
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)
        listener.close()


@pytest.fixture(scope="module")
def pool_lab(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, CampaignResult, Path]:
    """Two figure-8 trials and a broken one, and their campaign on the local pool (2 jobs),
    made first (the real-cluster test asks for it before the listener and the cluster), while
    this process has one thread: see the comment above ``_free_port``."""
    base = tmp_path_factory.mktemp("pool-lab")
    root = base / "lab"
    rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), root / "f8-duct")
    rt.write_trial_dir(rt.figure8(Mode.QUAD, laps=1, offset_m=0.07), root / "f8-quad")
    (root / "broken").mkdir()
    (root / "broken" / "trial.toml").write_text('name = "b"\n[[sources]]\npath = "no.ulg"\n',
                                                encoding="utf-8")
    pool = run_campaign(root, CampaignOptions(base / "pool", ("html",), jobs=2))
    return root, pool, base / "pool"


def test_real_cluster_gives_the_pool_outputs_and_survives_a_killed_worker(
        pool_lab: tuple[Path, CampaignResult, Path],
        silent_campaign: tuple[subprocess.Popen[str], _Listener, Path], dask_cluster: str,
        tmp_path: Path) -> None:
    root, pool, pool_out = pool_lab
    dask = run_campaign(root, CampaignOptions(tmp_path / "dask", ("html",),
                                              scheduler=dask_cluster))
    assert [(o.key, o.ok, o.error) for o in dask.outcomes] == \
        [(o.key, o.ok, o.error) for o in pool.outcomes]
    assert [p.name for p in dask.comparisons] == [p.name for p in pool.comparisons] != []
    pd.testing.assert_frame_equal(pd.read_parquet(dask.parquet).drop(columns=["path"]),
                                  pd.read_parquet(pool.parquet).drop(columns=["path"]))
    assert sorted(p.name for p in (tmp_path / "dask").glob("*.html")) == \
        sorted(p.name for p in pool_out.glob("*.html"))
    # a worker process killed mid-task: that task fails, the others are not lost
    calls = [(abs, (-i,)) for i in range(5)]
    calls[1] = (os._exit, (9,))  # type: ignore[assignment]
    results = dict(run_parallel(calls, jobs=1, scheduler=dask_cluster))
    assert sorted(results) == list(range(5))
    assert isinstance(results[1], ReportError) and "died" in str(results[1])
    assert {i: r for i, r in results.items() if i != 1} == {0: 0, 2: 2, 3: 3, 4: 4}


def test_workers_started_with_the_documented_environment_run_without_the_trim_threshold(
        dask_cluster: str) -> None:
    """DASK_WORKER_ENV read by Dask itself: the nanny spawned each worker without
    MALLOC_TRIM_THRESHOLD_ (its other variables kept), the profiler is off, the event loops'
    health check runs every 1 s (bench/README.md "What a Dask cluster costs": 5-12 % of CPU per
    trial for the first)."""
    from distributed import Client

    def settings() -> tuple[str | None, str | None, bool, str]:
        """In a worker or the scheduler (a local function: shipped by value, not by name)."""
        import os

        import dask.config

        return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS"),
                dask.config.get("distributed.worker.profile.enabled"),
                str(dask.config.get("distributed.admin.tick.interval")))

    with Client(dask_cluster, timeout="30s") as client:
        client.wait_for_workers(2, timeout=120)  # a worker killed by another test is back
        workers = client.run(settings)
        scheduler = client.run_on_scheduler(settings)
    assert sorted(workers.values()) == [(None, "1", False, "1s")] * 2
    assert scheduler[3] == "1s"


def test_the_documented_environment_changes_only_what_it_says() -> None:
    """Dask's defaults set the trim threshold the environment takes out; the variable's name
    keeps its case (``DASK_..._PRE_SPAWN_ENVIRON__MALLOC_TRIM_THRESHOLD_=None`` would add a
    lower-case key and leave the real one set)."""
    import copy

    import dask.config

    default = dask.config.get("distributed.nanny.pre-spawn-environ")
    assert str(default["MALLOC_TRIM_THRESHOLD_"]) == "65536"
    merged = dask.config.update(copy.deepcopy(dask.config.config),
                                dask.config.collect_env(dict(DASK_WORKER_ENV)))
    spawn = merged["distributed"]["nanny"]["pre-spawn-environ"]
    assert spawn == {**default, "MALLOC_TRIM_THRESHOLD_": None}
    assert merged["distributed"]["worker"]["profile"]["enabled"] is False
    assert merged["distributed"]["admin"]["tick"]["interval"] == "1s"


def test_the_campaign_help_prints_the_worker_environment(
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["campaign", "--help"])
    text = capsys.readouterr().out
    for name, value in DASK_WORKER_ENV:
        assert f'export {name}="{value}"' in text


def test_scheduler_addresses_are_validated() -> None:
    assert scheduler_address("127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert scheduler_address("tls://h:1") == "tls://h:1"
    for bad in ("notaurl", "tcp://host", "tcp://host:port", "tcp://:8786"):
        with pytest.raises(UsageError, match="HOST:PORT"):
            scheduler_address(bad)


@pytest.mark.parametrize("answer", [None, b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nhi"])
def test_a_listener_that_is_not_a_scheduler_is_a_clear_error(answer: bytes | None) -> None:
    listener = _Listener(answer)
    try:
        with pytest.raises(ReportError, match=r"did not answer|not a Dask scheduler"):
            probe_scheduler(listener.address, timeout_s=1.0)
    finally:
        listener.close()


def test_campaign_at_a_silent_listener_exits_with_one_line(
        silent_campaign: tuple[subprocess.Popen[str], _Listener, Path], tmp_path: Path) -> None:
    proc, listener, lab = silent_campaign
    try:
        _, stderr = proc.communicate(timeout=120)
    finally:
        listener.close()
    assert proc.returncode == 2
    assert stderr.startswith("error: ") and stderr.count("\n") == 1
    assert main(["campaign", str(lab), "--out", str(tmp_path / "o2"),
                 "--scheduler", "notaurl"]) == 2
