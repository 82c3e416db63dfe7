"""Where the CPU of a campaign on Dask goes, against the process pool (issue 13).

Runs the campaign command (``ductam-report campaign --force``, html+rerun) on N trials (the
bench's simulated ones, hard-linked N / 20 times) once with ``--jobs 2`` on the process pool and
``--dask-runs`` times with ``--scheduler`` on one cluster started as :mod:`campaign_scale`
starts it (``dask scheduler`` + two ``dask worker --nthreads 1``; the first run pays the
workers' imports), after ``--idle`` s of the idle cluster measured alone, and samples every
thread of every process involved from ``/proc`` every 50 ms (user + system CPU of each thread;
a thread that ends loses at most its last 50 ms). Prints per process and per thread, s of CPU:

* the campaign process: its main thread (discovery, hashing, the end's parts as results
  arrive, the end), the others (the Dask client's event loop, the hashing thread, ...);
* its children: the pool's workers, or the figures' processes;
* the scheduler, each nanny, each worker process: the thread that ran the tasks (named by the
  worker: ``client.run`` lists ``threading.enumerate()`` at the end), its event loop (the main
  thread), the rest.

``--ab N``: the CPU of the task body alone (``time.thread_time`` and the thread's page faults
around ``process_trial``), the same trial in turn in a forked pool worker, a Dask worker with
Dask's defaults (profiler off) and one with ``DASK_WORKER_ENV`` (docs/campaign.md), N trials
each after 2 of warm-up, one task at a time: what the worker's set-up costs inside the task.

Then a no-op campaign: ``--noop N`` submits N tasks of the campaign's shape (the same
``process_trial`` arguments) to a function that returns a small outcome at once, from a plain
client, and prints the cluster's and the client's CPU per task: Dask's fixed cost per task.

Usage::

    PYTHONPATH=$PWD /work/main/.venv/bin/python bench/dask_split.py [--trials 200]
        [--work /tmp/ductam-bench-campaign] [--noop 2000] [--no-campaign] [--dask-defaults]
        [--ab 20] [--idle 10] [--dask-runs 2]

The cluster is started with ``DASK_WORKER_ENV`` (as docs/campaign.md recommends) unless
``--dask-defaults`` (Dask's defaults, the profiler off).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import campaign_scale as cs  # bench/ is the script's directory

TICK = os.sysconf("SC_CLK_TCK")


class Sampler:
    """CPU of every thread of the watched processes and their descendants, s, by (pid, tid)."""

    def __init__(self) -> None:
        self.roots: dict[int, str] = {}
        self.cpu: dict[tuple[int, int], float] = {}
        self.parent: dict[int, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self.sample()
        self._stop.set()
        self._thread.join()

    def _loop(self) -> None:
        while not self._stop.wait(0.05):
            self.sample()

    def sample(self) -> None:
        ppid: dict[int, int] = {}
        for entry in os.scandir("/proc"):
            if entry.name.isdigit():
                try:
                    with open(f"/proc/{entry.name}/stat") as fh:
                        ppid[int(entry.name)] = int(fh.read().rsplit(")", 1)[1].split()[1])
                except OSError:
                    continue
        watched = set(self.roots)
        grew = True
        while grew:
            more = {p for p, pp in ppid.items() if pp in watched} - watched
            grew = bool(more)
            watched |= more
        for pid in watched:
            if pid in ppid:
                self.parent.setdefault(pid, ppid[pid])
            try:
                tids = os.listdir(f"/proc/{pid}/task")
            except OSError:
                continue
            for tid in tids:
                try:
                    with open(f"/proc/{pid}/task/{tid}/stat") as fh:
                        f = fh.read().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                self.cpu[(pid, int(tid))] = (int(f[11]) + int(f[12])) / TICK

    def snapshot(self) -> dict[tuple[int, int], float]:
        self.sample()
        return dict(self.cpu)


def _diff(after: dict[tuple[int, int], float], before: dict[tuple[int, int], float]
          ) -> dict[tuple[int, int], float]:
    return {k: v - before.get(k, 0.0) for k, v in after.items() if v - before.get(k, 0.0) > 0}


def _role(pid: int, s: Sampler) -> str:
    chain = [pid]
    while chain[-1] not in s.roots and chain[-1] in s.parent:
        chain.append(s.parent[chain[-1]])
    root = s.roots.get(chain[-1], "?")
    return root if len(chain) == 1 else f"{root} child" + ("" if len(chain) == 2 else "^2")


def report(title: str, cpu: dict[tuple[int, int], float], s: Sampler,
           names: dict[int, str], count: int) -> float:
    by_pid: dict[int, list[tuple[int, float]]] = {}
    for (pid, tid), v in cpu.items():
        by_pid.setdefault(pid, []).append((tid, v))
    total = sum(cpu.values())
    print(f"{title}: total {total:.2f} s CPU, {1000 * total / count:.1f} ms per trial")
    rows = []
    for pid, threads in by_pid.items():
        rows.append((_role(pid, s), pid, threads))
    for role, pid, threads in sorted(rows, key=lambda r: (r[0], r[1])):
        ptotal = sum(v for _, v in threads)
        if ptotal < 0.02:
            continue
        parts = sorted(threads, key=lambda t: -t[1])
        shown = ", ".join(
            f"{names.get(tid, 'main' if tid == pid else 'thread')} {v:.2f}"
            for tid, v in parts[:4] if v >= 0.01)
        print(f"  {role:<22} pid {pid:>7}: {ptotal:7.2f} s ({1000 * ptotal / count:5.1f} ms/"
              f"trial; {len(threads)} threads: {shown})")
    return total


def thread_names(address: str) -> dict[int, str]:
    from distributed import Client

    def names() -> list[tuple[int, str]]:
        return [(t.native_id or 0, t.name) for t in threading.enumerate()]

    with Client(address, timeout="10s") as client:
        got = client.run(names)
        sched = client.run_on_scheduler(names)
    out = {tid: name for rows in got.values() for tid, name in rows}
    out.update({tid: f"sched:{name}" for tid, name in sched})
    return out


def noop_outcome(*args: Any) -> Any:
    """What a task returns when it does nothing: an outcome for the trial, no work."""
    from ductam_logs.campaign import TrialOutcome

    trial = args[0]
    return TrialOutcome(trial.key, str(trial.path), ok=False, error="no-op")


def noop(address: str, root: Path, out: Path, count: int, s: Sampler,
         procs: Iterable[subprocess.Popen[bytes]]) -> None:
    from distributed import Client, as_completed

    from ductam_logs.campaign import discover, input_hash

    trials = discover(root)
    digests = {t.key: input_hash(t, ("html", "rerun")) for t in trials}
    calls = [(trials[i % len(trials)], str(out), ("html", "rerun"),
              digests[trials[i % len(trials)].key], (), ()) for i in range(count)]
    with Client(address, timeout="10s") as client:
        client.submit(noop_outcome, *calls[0], pure=False).result()  # imports, once
        before = s.snapshot()
        t0 = time.process_time()
        w0 = time.perf_counter()
        futures = [client.submit(noop_outcome, *args, pure=False) for args in calls]
        for fut in as_completed(futures):
            fut.result()
        client_cpu = time.process_time() - t0
        wall = time.perf_counter() - w0
        cluster = _diff(s.snapshot(), before)
    total = sum(cluster.values())
    print(f"no-op tasks: {count} of the campaign's arguments, wall {wall:.2f} s; cluster CPU "
          f"{total:.2f} s ({1000 * total / count:.2f} ms per task), this client's process "
          f"{client_cpu:.2f} s ({1000 * client_cpu / count:.2f} ms per task)")
    report("  no-op, cluster", cluster, s, {}, count)


def timed_trial(trial: Any, out: str) -> tuple[float, int]:
    """``process_trial`` with html+rerun: (CPU s of this thread, its minor page faults)."""
    import resource

    from ductam_logs.campaign import process_trial

    r0, c0 = resource.getrusage(resource.RUSAGE_THREAD), time.thread_time()
    o = process_trial(trial, out, ("html", "rerun"), "x")
    c1, r1 = time.thread_time(), resource.getrusage(resource.RUSAGE_THREAD)
    if not o.ok:
        raise RuntimeError(o.error)
    return c1 - c0, r1.ru_minflt - r0.ru_minflt


def task_cpu_ab(root: Path, work: Path, n: int) -> None:
    """The task body's CPU in a forked pool worker, a default Dask worker and a recommended
    one, the same trials in turn (one task at a time)."""
    import multiprocessing as mp
    import statistics
    from concurrent.futures import ProcessPoolExecutor

    from distributed import Client

    import ductam_logs.campaign as c

    trials = c.discover(root)
    c._warm_imports(c._warm_modules(trials, ("html", "rerun")))   # as the pool's parent does
    clusters = [cs._start_cluster(work / f"ab-logs-{i}", profile=False, dask_defaults=d)
                for i, d in enumerate((True, False))]
    clients = [Client(address, timeout="10s") for address, _ in clusters]
    pool = ProcessPoolExecutor(1, mp_context=mp.get_context("fork"))
    names = ["pool (forked)", "dask defaults", "dask DASK_WORKER_ENV"]
    rows: dict[str, list[tuple[float, int]]] = {k: [] for k in names}
    try:
        for i in range(-2, n):
            t = trials[i % len(trials)]
            for k, name in enumerate(names):
                out = str(work / f"ab-out-{k}")
                r = (pool.submit(timed_trial, t, out).result() if k == 0 else
                     clients[k - 1].submit(timed_trial, t, out, pure=False).result())
                if i >= 0:
                    rows[name].append(r)
    finally:
        pool.shutdown()
        for client in clients:
            client.close()
        for _, procs in clusters:
            cs._stop(procs)
    print(f"task body alone, {n} trials each in turn (load {os.getloadavg()[0]:.1f}):")
    for name, rs in rows.items():
        cpu = [r[0] for r in rs]
        print(f"  {name:>22}: CPU per trial median {1000 * statistics.median(cpu):.0f} ms, "
              f"mean {1000 * statistics.mean(cpu):.0f} ms; minor page faults per trial "
              f"{statistics.mean(r[1] for r in rs):.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--work", type=Path, default=Path("/tmp/ductam-bench-campaign"))
    parser.add_argument("--noop", type=int, default=0, help="no-op tasks afterwards (0: none)")
    parser.add_argument("--no-campaign", dest="campaign", action="store_false")
    parser.add_argument("--dask-runs", type=int, default=2,
                        help="Dask campaigns on the same cluster (the first pays the imports)")
    parser.add_argument("--idle", type=float, default=10.0,
                        help="s of the idle cluster measured first (0: not)")
    parser.add_argument("--dask-defaults", action="store_true",
                        help="Dask's defaults (profiler off), not DASK_WORKER_ENV")
    parser.add_argument("--ab", type=int, default=0, metavar="N",
                        help="the task body's CPU in a pool / Dask worker, N trials each")
    args = parser.parse_args()
    work: Path = args.work
    root = cs.replicated_trials(work, cs.simulated_trials(work, 20), args.trials)
    print(f"load average at start: {os.getloadavg()}", flush=True)
    if args.ab:
        task_cpu_ab(work / "trials-20", work, args.ab)
    if not (args.campaign or args.idle or args.noop):
        return
    s = Sampler()
    address, procs = cs._start_cluster(work / "dask-logs", profile=False,
                                       dask_defaults=args.dask_defaults)
    try:
        for i, p in enumerate(procs):
            s.roots[p.pid] = "scheduler" if i == 0 else f"nanny w{i - 1}"
        s.start()
        if args.idle:
            before = s.snapshot()
            time.sleep(args.idle)
            report(f"idle cluster over {args.idle:g} s (per s, not per trial)",
                   _diff(s.snapshot(), before), s, {}, int(args.idle))
        base = [*cs.CLI, "--quiet", "campaign", str(root), "--format", "html,rerun", "--force"]
        if args.campaign:
            runs = [("pool (--jobs 2)", ["--out", str(work / "out-pool"), "--jobs", "2"])]
            runs += [(f"dask run {i + 1}", ["--out", str(work / "out-dask"), "--scheduler",
                                           address, "--jobs", "2"])
                     for i in range(args.dask_runs)]
            for label, extra in runs:
                load = os.getloadavg()[0]
                before = s.snapshot()
                w0 = time.perf_counter()
                child = subprocess.Popen([*base, *extra], env=cs._env(), cwd=cs.ROOT,
                                         stdout=subprocess.DEVNULL)
                s.roots[child.pid] = "campaign"
                child.wait()
                wall = time.perf_counter() - w0
                cpu = _diff(s.snapshot(), before)
                if label.startswith("pool"):  # the idle cluster is not the pool's
                    cpu = {k: v for k, v in cpu.items()
                           if _role(k[0], s).startswith("campaign")}
                names = thread_names(address)
                report(f"{label}: {args.trials} trials, wall {wall:.2f} s at load {load:.1f}",
                       cpu, s, names, args.trials)
                del s.roots[child.pid]
        if args.noop:
            noop(address, root, work / "out-noop", args.noop, s, procs)
    finally:
        s.stop()
        cs._stop(procs)
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    sys.exit(main())
