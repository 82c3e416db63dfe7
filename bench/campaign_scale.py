"""Campaign scaling benchmark (issue 13): ``--jobs 1`` against ``--jobs 2``, and Dask against
the process pool.

Three parts, all printed by one command (goals on 2 quiet cores in brackets):

* **phases** (``--phases``, default on): one fresh child process runs the campaign over the
  trials in-process (``jobs=1``) with a CPU timer (``time.process_time``, so the figures do not
  depend on other processes on the machine) around each step: the imports the parent does, the
  discovery and input hashing, every trial task, the metric tables, the paper check, the
  statistics (their figures apart) and the index. From those CPU times it prints the bound
  Amdahl's law gives for ``--jobs 2`` (the serial steps, plus the two workers' loads when the
  tasks are dealt out in the campaign's order, each to the first free worker).
* **wall** (``--runs N``, ``0`` to skip): fresh ``ductam-report campaign --force`` processes,
  ``--jobs 1`` and ``--jobs 2`` interleaved (and those of ``--reference``), medians of wall
  time and of CPU (user + system of the process and its children), the load average before
  each run [>= 1.85x].
* **dask** (``--dask-trials N``, ``0`` to skip): a campaign of N trials (the simulated ones
  hard-linked N / 20 times into separate directories) on a Dask cluster of separate worker
  processes started here (``dask scheduler`` and two ``dask worker --nthreads 1`` processes on
  loopback, with the environment docs/campaign.md recommends, ``DASK_WORKER_ENV``; Dask's
  defaults with ``--dask-setup defaults``, one cluster of each with ``both``) against
  ``--jobs 2`` on the process pool, interleaved; trials per second of each and the CPU ratio
  [Dask within 10 % of the pool].

* **ceiling** (``--ceiling N``): what the machine gives two independent processes of this
  workload: two ``--jobs 1`` campaigns over the two halves of the trials, solo one after the
  other against both at once, and a ``--jobs 1`` campaign of all of them, interleaved, N rounds;
  prints ``h`` = sum of solo walls / pair wall, the serial part 1.85x needs with it, and (with
  ``--timeline 2``) the ``--jobs 2`` ratio the measured serial part allows (Amdahl with ``h``).

The trials (figure-8, duct and quad, seeds 0..N/2-1; about 5 MB each) are simulated once into
``--work`` and reused.

Usage::

    PYTHONPATH=$PWD /work/main/.venv/bin/python bench/campaign_scale.py \
        [--trials 20] [--runs 3] [--dask-trials 200] [--dask-runs 1] [--dask-setup both] \
        [--no-phases] [--timeline 2] [--ceiling 3] [--reference TREE] \
        [--work /tmp/ductam-bench-campaign]
"""

from __future__ import annotations

import argparse
import bisect
import heapq
import inspect
import json
import os
import resource
import shutil
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from _trials import figure8_trials  # bench/ is the script's directory

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ductam_logs.cli.main"]


#: ``--bytecode DIR``: the children keep compiled modules in DIR (as an installed package has
#: them) instead of compiling the project's modules in every run (PYTHONDONTWRITEBYTECODE).
BYTECODE: list[str] = []


def _env(tree: Path = ROOT) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    if BYTECODE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = BYTECODE[0]
    return env


# --------------------------------------------------------------------------- trials
def simulated_trials(work: Path, count: int) -> Path:
    """``count`` simulated figure-8 trials (half duct, half quad) under ``work``; cached."""
    return figure8_trials(work / f"trials-{count}", count)


def replicated_trials(work: Path, source: Path, count: int) -> Path:
    """``count`` trial directories: the ones of ``source`` hard-linked over and over (the same
    bytes, separate trials to the campaign)."""
    root = work / f"replicated-{count}"
    if root.is_dir() and len(list(root.glob("*/trial.toml"))) == count:
        return root
    shutil.rmtree(root, ignore_errors=True)
    tmp = root.with_name(root.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    originals = sorted(p.parent for p in source.glob("*/trial.toml"))
    for i in range(count):
        src = originals[i % len(originals)]
        dst = tmp / f"r{i // len(originals):03d}-{src.name}"
        shutil.copytree(src, dst, copy_function=os.link)
    tmp.rename(root)
    return root


# --------------------------------------------------------------------------- phases
def _phases_child(root: Path, out: Path) -> None:
    """In a fresh process: the campaign in-process with a CPU timer around every step; prints
    one JSON document."""
    clock = time.process_time
    t0 = clock()
    import ductam_logs.cli.campaign_cmd
    import ductam_logs.cli.main  # noqa: F401  (what ``ductam-report`` imports first)
    cli_imports = clock() - t0
    t0 = clock()
    import ductam_logs.campaign as c
    campaign_import = clock() - t0
    end_in_tail = hasattr(c, "_hash_inputs") and (
        "forked_figures" not in inspect.signature(c._end_imports).parameters)
    t0 = clock()
    if hasattr(c, "_warm_modules"):   # the parent imports the trials' libraries before forking
        c._warm_imports(c._warm_modules(c.discover(root), ("html", "rerun")))
    else:
        c._warm_imports()
    warm = clock() - t0
    t0 = clock()
    import ductam_logs.reports.campaign_report as cr  # (scipy.stats: an end import, timed)
    report_import = clock() - t0

    steps: dict[str, float] = {"end imports (statistics, matplotlib)": report_import}
    tasks: list[tuple[str, float]] = []

    def timed(module: Any, name: str, label: str, per_call: bool = False) -> None:
        fn = getattr(module, name, None)
        if fn is None:          # a reference tree without this step
            return

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent = clock() - start
                if per_call:
                    tasks.append((label, spent))
                else:
                    steps[label] = steps.get(label, 0.0) + spent
        setattr(module, name, wrapper)

    timed(c, "discover", "discover")
    timed(c, "input_hash", "input hashes")
    timed(c, "process_trial", "trial", per_call=True)
    timed(c, "process_comparison", "comparison (2 trials + page)", per_call=True)
    timed(c, "_end_imports", "end imports (statistics, matplotlib)")
    timed(getattr(c, "_EndBuilder", None), "add", "end parts (as each result arrives)")
    timed(c, "write_metric_tables", "metrics.csv / .parquet")
    timed(c, "campaign_check", "paper check")
    timed(c, "write_check_json", "check.json")
    timed(c, "write_index", "index.html")
    timed(getattr(c, "_StateWriter", None), "save", "state file (every save)")
    timed(c, "_save_state", "state file (every save)")
    timed(cr, "render", "statistics: figures")
    timed(cr, "write_campaign_stats", "statistics (with figures)")
    if hasattr(c, "write_campaign_stats"):                     # imported at the top (before)
        c.write_campaign_stats = cr.write_campaign_stats
    t0 = clock()
    c.run_campaign(root, c.CampaignOptions(out_dir=out, jobs=1, force=True))
    total = clock() - t0
    steps["statistics (without figures)"] = (steps.pop("statistics (with figures)")
                                             - steps["statistics: figures"])
    print(json.dumps({"cli imports": cli_imports, "campaign imports": campaign_import,
                      "warm imports": warm, "steps": steps, "tasks": tasks,
                      "end imports in the tail": end_in_tail,
                      "run_campaign": total}))


def _timeline_child(root: Path, out: Path, jobs: int, log: Path) -> None:
    """In a fresh process: ``ductam-report -q campaign ROOT --out OUT --jobs JOBS --force``
    (``cli.main.main()`` on this process's argv, as the console script runs it, then this
    interpreter's exit), every step and task logged to ``log`` as one JSON line
    ``[pid, label, wall start, wall end, CPU start, CPU end]`` (``time.perf_counter`` /
    ``time.process_time`` of the process that ran it; the workers are forked, so they inherit
    the wrappers)."""
    wall_clock, clock = time.perf_counter, time.process_time
    origin = time.time() - wall_clock()  # the processes share one clock: absolute time
    t0w, t0c = wall_clock(), clock()
    import ductam_logs.campaign as c
    import ductam_logs.cli.campaign_cmd
    import ductam_logs.cli.main

    def emit(label: str, w0: float, w1: float, c0: float, c1: float) -> None:
        line = json.dumps([os.getpid(), label, origin + w0, origin + w1, c0, c1])
        with log.open("a") as fh:          # one short line per write: whole in O_APPEND
            fh.write(line + "\n")

    emit("imports (cli, campaign)", t0w, wall_clock(), t0c, clock())

    def timed(module: Any, name: str, label: str, cpu: Any = clock) -> None:
        fn = getattr(module, name, None)
        if fn is None:
            return

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            w0, c0 = wall_clock(), cpu()
            try:
                return fn(*args, **kwargs)
            finally:
                emit(label, w0, wall_clock(), c0, cpu())
        wrapper.__module__, wrapper.__qualname__ = fn.__module__, fn.__qualname__
        setattr(module, name, wrapper)

    # the hashing runs in a thread beside the warm-up: its own CPU (the thread's)
    timed(c, "input_hash", "input hash", time.thread_time)
    for name, label in (("discover", "discover"),
                        ("process_trial", "trial"), ("process_comparison", "comparison"),
                        ("_warm_imports", "warm imports"),
                        ("_end_start", "end start"), ("write_metric_tables", "tables"),
                        ("campaign_check", "check"), ("write_check_json", "check.json"),
                        ("write_index", "index"), ("_worker_init", "worker init")):
        timed(c, name, label)
    timed(getattr(c, "_StateWriter", None), "save", "state save")
    timed(getattr(c, "_EndBuilder", None), "add", "end parts")
    run_parallel = c.run_parallel

    def marked(*args: Any, **kwargs: Any) -> Any:
        """The parallel section: from the call (the pool is made and the tasks submitted
        right after) to the last result; then the children's CPU so far (the workers, reaped
        when the pool shut down)."""
        w0, c0 = wall_clock(), clock()
        w1, c1 = w0, c0
        try:
            for item in run_parallel(*args, **kwargs):
                w1, c1 = wall_clock(), clock()
                yield item
        finally:   # also when closed after the last result (the pool shuts down then)
            emit("parallel (first submit to last result)", w0, w1, c0, c1)
            kids = resource.getrusage(resource.RUSAGE_CHILDREN)
            emit("children at the pool's end", 0.0, 0.0, 0.0, kids.ru_utime + kids.ru_stime)
    c.run_parallel = marked
    end_imports = c._end_imports

    def patch_end(*args: Any, **kwargs: Any) -> None:
        """The statistics timed once imported (not before: the parent imports them late)."""
        end_imports(*args, **kwargs)
        import ductam_logs.reports.campaign_report as cr

        if not hasattr(cr.render, "__wrapped_here__"):
            timed(cr, "render", "figures (parent)")
            timed(cr, "write_campaign_stats", "statistics")
            cr.render.__wrapped_here__ = True  # type: ignore[attr-defined]
        if hasattr(c, "write_campaign_stats"):
            c.write_campaign_stats = cr.write_campaign_stats

    c._end_imports = patch_end
    timed(c, "_end_imports", "end imports")
    timed(c, "_write_end", "end outputs")
    timed(getattr(c, "_ForkedEnd", None), "finish", "end (the parent waits for it)")
    server = getattr(c, "_end_server", None)
    if server is not None:
        def end_server(*args: Any) -> None:
            """The end's process (forked): its own CPU and its figure processes' at its end."""
            try:
                server(*args)
            finally:
                mine = resource.getrusage(resource.RUSAGE_SELF)
                kids = resource.getrusage(resource.RUSAGE_CHILDREN)
                emit("end process", 0.0, 0.0, 0.0, mine.ru_utime + mine.ru_stime)
                emit("end process's children", 0.0, 0.0, 0.0, kids.ru_utime + kids.ru_stime)
        c._end_server = end_server
    campaign = c.run_campaign

    def run_campaign(*args: Any, **kwargs: Any) -> Any:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0, c0 = wall_clock(), clock()
        try:
            return campaign(*args, **kwargs)
        finally:
            emit("run_campaign", w0, wall_clock(), c0, clock())
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            emit("children (workers, figures)", 0.0, 0.0, 0.0,
                 after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    c.run_campaign = run_campaign
    # the command as ``ductam-report campaign`` runs it (its options, its return and the
    # interpreter's exit after it); the campaign through the wrappers above
    sys.argv = ["ductam-report", "-q", "campaign", str(root), "--out", str(out), "--jobs",
                str(jobs), "--force"]
    code = ductam_logs.cli.main.main()
    emit("process", t0w, wall_clock(), t0c, clock())
    sys.exit(code)


# --------------------------------------------------------------------------- core use
class TreeSampler:
    """Every ``period`` s, from a thread of this process: the CPU (user + system, in clock
    ticks) of a process and all its descendants (``/proc/<pid>/stat``; a reaped child's CPU
    moves into its parent's ``cutime``/``cstime``, which count too) and of the whole machine
    (``/proc/stat``); ``samples`` holds ``(time.time(), tree CPU s, machine busy CPU s)``.
    Linux only (elsewhere no samples). Its own cost: about 1 ms of CPU per sample."""

    def __init__(self, root: int, period: float = 0.01) -> None:
        import threading

        self.root, self.period = root, period
        self.samples: list[tuple[float, float, float]] = []
        self._tick = float(os.sysconf("SC_CLK_TCK")) if hasattr(os, "sysconf") else 100.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tree-sampler", daemon=True)

    def __enter__(self) -> TreeSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _stats(self) -> dict[int, tuple[int, float]]:
        out: dict[int, tuple[int, float]] = {}
        for name in os.listdir("/proc"):
            if not name.isdigit():
                continue
            try:
                with open(f"/proc/{name}/stat", "rb") as fh:
                    text = fh.read()
            except OSError:
                continue
            f = text[text.rindex(b")") + 2:].split()   # fields from the 3rd (state) on
            out[int(name)] = (int(f[1]), sum(int(x) for x in f[11:15]) / self._tick)
        return out

    def _machine(self) -> float:
        with open("/proc/stat", "rb") as fh:
            f = fh.readline().split()[1:]
        # user nice system idle iowait irq softirq steal: all but idle and iowait
        return sum(int(x) for i, x in enumerate(f[:8]) if i not in (3, 4)) / self._tick

    def _run(self) -> None:
        if not os.path.isdir("/proc"):
            return
        while not self._stop.is_set():
            procs = self._stats()
            tree, todo = 0.0, [self.root]
            kids: dict[int, list[int]] = {}
            for pid, (ppid, _) in procs.items():
                kids.setdefault(ppid, []).append(pid)
            while todo:
                pid = todo.pop()
                if pid in procs:
                    tree += procs[pid][1]
                todo.extend(kids.get(pid, ()))
            self.samples.append((time.time(), tree, self._machine()))
            self._stop.wait(self.period)

    def between(self, t0: float, t1: float) -> tuple[float, float]:
        """(the tree's CPU s, the rest of the machine's CPU s) from ``t0`` to ``t1``
        (``time.time()``), linearly interpolated between the samples."""
        if len(self.samples) < 2 or t1 <= t0:
            return 0.0, 0.0

        def at(t: float) -> tuple[float, float]:
            s = self.samples
            if t <= s[0][0]:
                return s[0][1], s[0][2]
            if t >= s[-1][0]:
                return s[-1][1], s[-1][2]
            i = bisect.bisect_left([x[0] for x in s], t)
            (ta, ca, ma), (tb, cb, mb) = s[i - 1], s[i]
            k = (t - ta) / (tb - ta) if tb > ta else 0.0
            return ca + k * (cb - ca), ma + k * (mb - ma)

        (c0, m0), (c1, m1) = at(t0), at(t1)
        return c1 - c0, max(0.0, (m1 - m0) - (c1 - c0))


def timeline(root: Path, work: Path, jobs: int, tree: Path = ROOT, t1: float = 0.0) -> float:
    """Where the time of a ``--jobs N`` campaign goes, per process (CPU and wall); returns the
    serial part for ``jobs`` >= 2 (CPU s during which one core works), else 0."""
    out = work / f"out-timeline-j{jobs}"
    log = work / f"timeline-j{jobs}.jsonl"
    shutil.rmtree(out, ignore_errors=True)
    log.unlink(missing_ok=True)
    start = time.time()
    cmd = [sys.executable, str(Path(__file__).resolve()), "--_timeline-child", str(root),
           str(out), str(jobs), str(log)]
    with subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          env=_env(tree), cwd=tree) as child:
        with TreeSampler(child.pid) as sampler:
            if hasattr(os, "waitid"):   # exited, not reaped yet: its last CPU still readable
                os.waitid(os.P_PID, child.pid, os.WEXITED | os.WNOWAIT)
            exited = time.time()
            time.sleep(2 * sampler.period)
        _, err = child.communicate()
    if child.returncode not in (0, 1):      # 1: a paper claim failed (outputs written)
        raise SystemExit(f"timeline child failed:\n{err[-3000:]}")
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    parent = next(r[0] for r in rows if r[1] == "process")
    ender = next((r[0] for r in rows if r[1] == "end process"), None)
    pids = [parent, *sorted({r[0] for r in rows} - {parent, ender})]
    name = {p: ("parent" if p == parent else f"w{i}") for i, p in enumerate(pids)}
    if ender is not None:
        name[ender] = "end"
    print(f"timeline of {tree} with --jobs {jobs} (load {os.getloadavg()[0]:.1f}; wall from "
          f"the process start, s; CPU of the process that ran the step, s):")
    for pid, label, w0, w1, c0, c1 in sorted(rows, key=lambda r: (r[2] or start, r[3])):
        if label in ("process", "children (workers, figures)", "input hash",
                     "children at the pool's end", "end process",
                     "end process's children") or (
                label == "end imports" and c1 - c0 < 0.001):
            continue
        print(f"  {name[pid]:>6} {w0 - start:7.3f}-{w1 - start:7.3f} wall {w1 - w0:6.3f} "
              f"CPU {c1 - c0:6.3f} (cumulative {c1:6.3f})  {label}")
    hashes = [r for r in rows if r[1] == "input hash"]
    print(f"  input hashes: {len(hashes)}, CPU {sum(r[5] - r[4] for r in hashes):.3f}")
    for pid in pids:
        mine = [r for r in rows if r[0] == pid and r[1] in ("trial", "comparison")]
        if mine:
            print(f"  {name[pid]}: {len(mine)} tasks, task CPU {sum(r[5] - r[4] for r in mine):.3f}"
                  f", CPU at its last task's end {max(r[5] for r in mine):.3f}, first task "
                  f"starts at {min(r[2] for r in mine) - start:.3f} s, last ends at "
                  f"{max(r[3] for r in mine) - start:.3f} s")
    proc = next(r for r in rows if r[1] == "process")
    kids = next(r for r in rows if r[1] == "children (workers, figures)")
    print(f"  parent CPU {proc[5]:.3f} s, children CPU {kids[5]:.3f} s, total "
          f"{proc[5] + kids[5]:.3f} s; wall of the child process {proc[3] - proc[2]:.3f} s "
          f"(+ interpreter start {proc[2] - start:.3f} s)")
    par = next((r for r in rows if r[1] == "parallel (first submit to last result)"), None)
    pool_kids = next((r for r in rows if r[1] == "children at the pool's end"), None)
    if par is None or pool_kids is None or jobs < 2:
        return 0.0
    run = next(r for r in rows if r[1] == "run_campaign")
    before, during, after = par[4], par[5] - par[4], proc[5] - par[5]
    tasks = sum(r[5] - r[4] for r in rows if r[1] in ("trial", "comparison"))
    workers = pool_kids[5]
    figures = kids[5] - pool_kids[5]
    end_line = ""
    end_during = pre = 0.0
    if ender is not None:
        # the end's process (forked at the start): its CPU before the first submit fills the
        # core the parent leaves idle; until its outputs it shares the cores with the workers;
        # its outputs (and its figure processes) come after the last result
        own = next(r[5] for r in rows if r[1] == "end process")
        figures = next(r[5] for r in rows if r[1] == "end process's children")
        out_row = next(r for r in rows if r[0] == ender and r[1] == "end outputs")
        outputs = out_row[5] - out_row[4]   # its own CPU (the figures' is theirs)
        first = par[2]
        for r in rows:
            if r[0] == ender and r[3] > r[2] and r[1] != "end outputs":
                share = min(1.0, max(0.0, (first - r[2]) / (r[3] - r[2])))
                pre += share * (r[5] - r[4])
        end_during = out_row[4] - pre
        after += outputs
        end_line = (f"; the end's process: {pre:.3f} s before the first submit (beside the "
                    f"parent's start), {end_during:.3f} s while the workers run (end imports, "
                    f"figures' warm-up, the per-trial parts), its outputs {outputs:.3f} s "
                    f"after the last result (counted in 'after'), {own:.3f} s in all")
    # before the first submit the parent's main thread works, the hashing thread and the end's
    # process beside it; the figures' processes draw while the parent waits: they share the
    # cores
    hashing = sum(r[5] - r[4] for r in rows if r[1] == "input hash")   # the thread's CPU
    main = before - hashing
    beside = hashing + pre
    t2 = max(main, beside) + (workers + during + end_during) / jobs + after + figures / jobs
    serial = max(0.0, main - beside) + after
    print(f"  serial CPU: the parent before the first submit {before:.3f} s (imports, discovery, "
          f"warm-up; the hashing thread's {hashing:.3f} s beside them), after the last result "
          f"{after:.3f} s (+ figures' processes {figures:.3f} s in {jobs}); while the workers "
          f"run: the parent {during:.3f} s (end imports, the end's per-trial parts, state "
          f"saves), the workers {workers:.3f} s (tasks {tasks:.3f} s){end_line}")
    print(f"  one core working: at the start {max(0.0, main - beside):.3f} s (the parent's main "
          f"thread {main:.3f} s, beside it {beside:.3f} s), after the last result "
          f"{after:.3f} s but the figures: {serial:.3f} s")
    print(f"  wall: before the first submit {par[2] - start:.3f} s, first submit to last result "
          f"{par[3] - par[2]:.3f} s, last result to the end {run[3] - par[3]:.3f} s")
    _core_use(rows, sampler, start, exited, jobs)
    total = proc[5] + kids[5]
    print(f"  from these CPU times, --jobs {jobs} takes at least {t2:.2f} s on {jobs} free cores "
          f"(the start, the rest / {jobs}, the end); Amdahl bound with this run's total "
          f"CPU as T1 (the --jobs 1 work, same load): {total:.2f} / {t2:.2f} = "
          f"{total / t2:.2f}x" + (
              f"; with the phases' --jobs 1 CPU T1 = {t1:.2f} s (another load): "
              f"{t1 / t2:.2f}x" if t1 else "") + " (goal >= 1.85x)")
    return serial


def _core_use(rows: list[list[Any]], sampler: TreeSampler, start: float, exited: float,
              jobs: int) -> None:
    """Where the wall of a ``--jobs N`` campaign goes beyond its CPU / N: per stretch of the
    run, the campaign's CPU (its whole process tree, sampled) against N cores' worth, the
    core time it left unused and what the rest of the machine used meanwhile."""
    par = next(r for r in rows if r[1] == "parallel (first submit to last result)")
    run = next(r for r in rows if r[1] == "run_campaign")
    ends: dict[int, float] = {}
    for r in rows:
        if r[1] in ("trial", "comparison"):
            ends[r[0]] = max(ends.get(r[0], 0.0), r[3])
    first_idle = min(ends.values()) if ends else par[3]
    marks = [("start: interpreter, imports, warm-up (to the first submit)", start, par[2]),
             ("every worker busy (to the first worker's last task end)", par[2], first_idle),
             ("tail: a worker idle (to the last result)", first_idle, par[3]),
             ("end: outputs and figures (to run_campaign's return)", par[3], run[3]),
             ("exit: the CLI's return and the interpreter's exit", run[3], exited)]
    print(f"  core use ({len(sampler.samples)} samples of the process tree's CPU every "
          f"{sampler.period * 1000:.0f} ms; 'unused' = {jobs} cores x wall - the campaign's "
          f"CPU; 'others' = the rest of the machine's CPU in that stretch):")
    tot_w = tot_c = tot_u = 0.0
    for label, t0, t1 in marks:
        wall_s = max(0.0, t1 - t0)
        cpu, others = sampler.between(t0, t1)
        unused = max(0.0, jobs * wall_s - cpu)
        tot_w, tot_c, tot_u = tot_w + wall_s, tot_c + cpu, tot_u + unused
        print(f"    {label:<62} wall {wall_s:6.3f}  CPU {cpu:6.3f}  cores "
              f"{cpu / wall_s if wall_s else 0.0:4.2f}  unused {unused:6.3f}  others "
              f"{others:6.3f}")
    print(f"    {'all':<62} wall {tot_w:6.3f}  CPU {tot_c:6.3f}  cores "
          f"{tot_c / tot_w if tot_w else 0.0:4.2f}  unused {tot_u:6.3f}; the wall beyond "
          f"CPU / {jobs}: {tot_w - tot_c / jobs:.3f} s")


def _lpt(loads: list[float], workers: int) -> list[float]:
    """Each task (in the given order) to the first free worker: the workers' total loads."""
    free = [(0.0, w) for w in range(workers)]
    for x in loads:
        t, w = heapq.heappop(free)
        heapq.heappush(free, (t + x, w))
    return sorted(t for t, _ in free)


def phases(root: Path, work: Path, tree: Path = ROOT) -> float:
    """The per-step CPU times of the campaign of ``tree`` (this checkout or a reference);
    returns the CPU time of the whole in-process campaign, s (T1 below)."""
    out = work / "out-phases"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--_phases-child", str(root), str(out)]
    if BYTECODE:          # a first run compiles the modules into the cache
        subprocess.run(cmd, capture_output=True, check=False, env=_env(tree), cwd=tree)
        shutil.rmtree(out, ignore_errors=True)   # else its figures are current: not redrawn
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, env=_env(tree),
                          cwd=tree)
    if done.returncode != 0:
        raise SystemExit(f"phases child failed:\n{done.stderr[-3000:]}")
    doc = json.loads(done.stdout.strip().splitlines()[-1])
    steps: dict[str, float] = doc["steps"]
    tasks: list[tuple[str, float]] = doc["tasks"]
    before = ["discover", "input hashes"]
    end_imports = steps.get("end imports (statistics, matplotlib)", 0.0)
    figures = steps.get("statistics: figures", 0.0)
    parts = steps.pop("end parts (as each result arrives)", 0.0)  # with --jobs 2: during
    pre = doc["cli imports"] + doc["campaign imports"] + doc["warm imports"] + sum(
        steps.get(k, 0.0) for k in before)
    end = sum(v for k, v in steps.items()
              if k not in before and k != "statistics: figures"
              and not k.startswith("end imports"))
    print(f"phases of {tree} (CPU s of one in-process --jobs 1 campaign, load "
          f"{os.getloadavg()[0]:.1f}):")
    print(f"  before the trials (the parent, before the workers fork): imports: cli "
          f"{doc['cli imports']:.3f}, ductam_logs.campaign {doc['campaign imports']:.3f}, "
          f"warm-up for the workers {doc['warm imports']:.3f}; "
          + ", ".join(f"{k} {steps.get(k, 0.0):.3f}" for k in before) + f"; total {pre:.3f}")
    loads = [t for _, t in tasks]
    trial_loads = sorted(t for k, t in tasks if k == "trial")
    typical = statistics.median(trial_loads) if trial_loads else statistics.median(loads)
    first_extra = max(0.0, loads[0] - (2 * typical if tasks[0][0] != "trial" else typical))
    print(f"  tasks: {len(tasks)} ({sum(1 for k, _ in tasks if k != 'trial')} comparisons of 2 "
          f"trials), sum {sum(loads):.3f}; a trial: median {typical:.3f}, min "
          f"{min(trial_loads or loads):.3f}, max {max(trial_loads or loads):.3f}; the first "
          f"task's extra (imports of the readers and rerun, paid by each worker) "
          f"{first_extra:.3f}")
    print(f"  after the trials: end imports {end_imports:.3f} (with --jobs 2 done while the "
          f"trials run{', once a worker is free' if doc.get('end imports in the tail') else ''}"
          f"), the end's per-trial parts as each result arrives {parts:.3f} (the same), "
          f"figures {figures:.3f} (in 2 processes with --jobs 2), the rest "
          f"{end:.3f}: " + ", ".join(f"{k} {v:.3f}" for k, v in steps.items()
                                     if k not in before and k != "statistics: figures"
                                     and not k.startswith("end imports")))
    t1 = pre + sum(loads) + end_imports + parts + figures + end
    two = [first_extra + x for x in _lpt([loads[0] - first_extra, *loads[1:]], 2)]
    if doc.get("end imports in the tail"):
        # with --jobs 2 the parent does the end imports once a worker is free: they count
        # beyond the other worker's last task only
        t2 = pre + two[1] + max(0.0, end_imports - (two[1] - two[0])) + figures / 2 + end
    else:
        # with --jobs 2 the parent does the end imports while both workers run: half counts
        t2 = pre + two[1] + (end_imports + parts) / 2 + figures / 2 + end
    t2_serial_imports = pre + two[1] + end_imports + parts + figures / 2 + end
    print(f"  workers' loads with --jobs 2 (campaign order, each task to the first free "
          f"worker, each worker paying the first task's extra): {two[0]:.3f} / {two[1]:.3f}")
    print(f"  Amdahl bound from these CPU times: T1 = {t1:.2f} s, T2 = {t2:.2f} s, speed-up "
          f"<= {t1 / t2:.2f}x (goal >= 1.85x); {t1 / t2_serial_imports:.2f}x if the end "
          f"imports did not overlap the trials; serial fraction "
          f"{(t1 - sum(loads)) / t1:.1%}")
    return t1


# --------------------------------------------------------------------------- wall clock
def _timed(cmd: list[str], tree: Path = ROOT) -> tuple[float, float]:
    """(wall s, CPU s of the process and its children) of ``cmd`` (run with ``tree``'s code)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, env=_env(tree),
                          cwd=tree)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):          # 1: a paper claim failed; the outputs are written
        raise SystemExit(f"failed ({done.returncode}): {' '.join(cmd)}\n{done.stderr[-2000:]}")
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def _summary(label: str, rows: list[tuple[float, float, float]]) -> float:
    wall = statistics.median(r[0] for r in rows)
    cpu = statistics.median(r[1] for r in rows)
    runs = ", ".join(f"{w:.2f}/{c:.2f}@{ld:.1f}" for w, c, ld in rows)
    print(f"  {label}: median wall {wall:.2f} s, CPU {cpu:.2f} s (wall/CPU@load: {runs})")
    return wall


def wall(root: Path, work: Path, runs: int, count: int, trees: list[Path]) -> None:
    """``--jobs 1`` and ``--jobs 2`` of every tree (this checkout, the reference), interleaved."""
    base = [*CLI, "--quiet", "campaign", str(root), "--format", "html,rerun", "--force"]
    rows: dict[tuple[Path, str], list[tuple[float, float, float]]] = {
        (tree, jobs): [] for tree in trees for jobs in ("1", "2")}
    _timed([*base, "--out", str(work / "out-j2"), "--jobs", "2"])       # warm the page cache
    for _ in range(runs):
        for tree in trees:
            for jobs in ("1", "2"):
                load = os.getloadavg()[0]
                rows[tree, jobs].append((*_timed([*base, "--out", str(work / f"out-j{jobs}"),
                                                  "--jobs", jobs], tree), load))
    print(f"campaign of {count} trials, fresh processes, interleaved, {runs} runs each:")
    for tree in trees:
        print(f"  {tree}:")
        m1 = _summary("--jobs 1", rows[tree, "1"])
        m2 = _summary("--jobs 2", rows[tree, "2"])
        best = min(r[0] for r in rows[tree, "1"]) / min(r[0] for r in rows[tree, "2"])
        print(f"  speed-up {m1 / m2:.2f}x (best-of-runs {best:.2f}x) goal >= 1.85x on 2 quiet "
              f"cores; load now {os.getloadavg()[0]:.1f}")


# --------------------------------------------------------------------------- ceiling
def halves(work: Path, source: Path) -> tuple[Path, Path]:
    """The trials of ``source`` in two halves (hard links): seeds below half the count in
    ``half-a``, the rest in ``half-b``, so each half holds as many duct as quad trials and a
    comparison of its own."""
    names = sorted(p.parent.name for p in source.glob("*/trial.toml"))
    seeds = sorted({int(n.rsplit("-s", 1)[1]) for n in names})
    low = set(seeds[:len(seeds) // 2])
    out = []
    for half, keep in (("half-a", True), ("half-b", False)):
        root = work / half
        wanted = [n for n in names if (int(n.rsplit("-s", 1)[1]) in low) == keep]
        if not (root.is_dir() and sorted(p.name for p in root.iterdir()) == wanted):
            shutil.rmtree(root, ignore_errors=True)
            tmp = root.with_name(root.name + ".tmp")
            shutil.rmtree(tmp, ignore_errors=True)
            for n in wanted:
                shutil.copytree(source / n, tmp / n, copy_function=os.link)
            tmp.rename(root)
        out.append(root)
    return out[0], out[1]


def _concurrently(cmds: list[list[str]]) -> tuple[float, float]:
    """(wall s from starting every command at once to the last one's end, CPU s of them)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_env(),
                              cwd=ROOT) for c in cmds]
    for c, p in zip(cmds, procs, strict=True):
        _, err = p.communicate()
        if p.returncode not in (0, 1):
            raise SystemExit(f"failed ({p.returncode}): {' '.join(c)}\n{err.decode()[-2000:]}")
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def ceiling(root: Path, work: Path, runs: int, count: int, serial: float) -> None:
    """The hardware's own speed-up for this workload: two independent ``--jobs 1`` campaigns
    over the two halves of the trials, one after the other (solo) against both at once (pair);
    with a ``--jobs 1`` campaign of all the trials, interleaved. ``h`` = (solo a + solo b) /
    pair is what two cores give two independent processes (memory bus, caches, frequency);
    Amdahl with it: ``--jobs 2`` takes at least ``s + (T1 - s) / h`` for a serial part ``s``."""
    a, b = halves(work, root)

    def cmd(src: Path, name: str) -> list[str]:
        return [*CLI, "--quiet", "campaign", str(src), "--format", "html,rerun", "--force",
                "--out", str(work / f"out-ceiling-{name}"), "--jobs", "1"]

    subprocess.run(cmd(a, "a"), capture_output=True, check=False, env=_env(), cwd=ROOT)  # warm
    rows: list[tuple[float, float, float, float, float]] = []
    cpus: list[tuple[float, float]] = []
    for _ in range(runs):
        load = os.getloadavg()[0]
        solo_a, cpu_a = _timed(cmd(a, "a"))
        solo_b, cpu_b = _timed(cmd(b, "b"))
        pair, cpu_pair = _concurrently([cmd(a, "a"), cmd(b, "b")])
        whole = _timed(cmd(root, "all"))[0]
        rows.append((solo_a, solo_b, pair, whole, load))
        cpus.append((cpu_a + cpu_b, cpu_pair))
    print(f"hardware ceiling: 2 independent --jobs 1 campaigns of {count // 2} trials each "
          f"(hard-linked halves), solo one after the other vs concurrently, and --jobs 1 of "
          f"all {count}; interleaved, {runs} runs (wall s; CPU s: what the pair costs more "
          f"than the two solo runs is the two cores' contention):")
    for (sa, sb, pr, wh, ld), (cs, cp) in zip(rows, cpus, strict=True):
        print(f"  load {ld:.1f}: solo {sa:.2f} + {sb:.2f} s, pair {pr:.2f} s: h = "
              f"{(sa + sb) / pr:.2f}; CPU solo {cs:.2f} s, pair {cp:.2f} s ({cp / cs:.3f}x); "
              f"--jobs 1 of {count}: {wh:.2f} s")
    h = statistics.median((r[0] + r[1]) / r[2] for r in rows)
    t1 = statistics.median(r[3] for r in rows)
    need = (t1 / 1.85 - t1 / h) / (1.0 - 1.0 / h) if h > 1.85 else 0.0
    print(f"  median h = {h:.2f}; T1 = {t1:.2f} s. For 1.85x the serial part must be at most "
          f"{need:.2f} s" + (" (h itself is below 1.85: not reachable)" if h <= 1.85 else ""))
    if serial:
        print(f"  with the serial part measured above ({serial:.2f} s CPU, --timeline 2), "
              f"--jobs 2 can reach at most T1 / (s + (T1 - s) / h) = {t1:.2f} / "
              f"{serial + (t1 - serial) / h:.2f} = {t1 / (serial + (t1 - serial) / h):.2f}x")
    else:
        print("  (add --timeline 2 to measure the serial part and get the ratio it allows)")
    print(f"  load now {os.getloadavg()[0]:.1f}")


# --------------------------------------------------------------------------- dask
def _free_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as s:
        return int(s.getsockname()[1])


def _start_cluster(logs: Path, profile: bool, dask_defaults: bool = False
                   ) -> tuple[str, list[subprocess.Popen[bytes]]]:
    """``dask scheduler`` and two ``dask worker --nthreads 1`` processes on loopback, started as
    docs/campaign.md tells a user to: with the environment ``DASK_WORKER_ENV`` of
    :mod:`ductam_logs.cli.campaign_cmd` (the workers' profiler off, no
    ``MALLOC_TRIM_THRESHOLD_`` in the workers, the event loops' health check every 1 s);
    ``dask_defaults``: Dask's defaults instead, but the profiler off unless ``profile`` (it
    samples the running task's stack every 10 ms: measured here +20-40 % CPU per trial)."""
    from ductam_logs.cli.campaign_cmd import DASK_WORKER_ENV

    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        raise SystemExit("the `dask` command is not installed beside this Python")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = _env()
    if not dask_defaults:
        env.update(DASK_WORKER_ENV)
    if not profile:
        env["DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"] = "False"
    else:
        env.pop("DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED", None)
    logs.mkdir(parents=True, exist_ok=True)
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=(logs / "scheduler.log").open("w"))]
    for i in range(2):
        procs.append(subprocess.Popen(
            [dask, "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
             "--host", "127.0.0.1", "--name", f"w{i}"],
            env=env, stdout=subprocess.DEVNULL, stderr=(logs / f"w{i}.log").open("w")))
    from distributed import Client

    deadline = time.monotonic() + 180
    while True:
        try:
            with Client(address, timeout="10s") as client:
                client.wait_for_workers(2, timeout=180)
            break
        except (OSError, TimeoutError):
            if time.monotonic() > deadline:
                _stop(procs)
                raise
            time.sleep(0.5)
    return address, procs


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in reversed(procs):
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=30)


def _worker_cpu(procs: list[subprocess.Popen[bytes]]) -> float:
    """CPU s so far of the cluster: the scheduler, the nannies and their worker processes."""
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    pids = {p.pid for p in procs}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        ppid = int(stat[1])
        if int(entry.name) in pids or ppid in pids:
            total += (int(stat[11]) + int(stat[12])) / tick
    return total


def dask_vs_pool(source: Path, work: Path, count: int, runs: int, profile: bool,
                 setups: tuple[str, ...] = ("recommended",)) -> None:
    """The campaign on the pool and on one cluster per setup (``recommended``: started with
    ``DASK_WORKER_ENV``; ``defaults``: Dask's defaults, the profiler off unless ``profile``),
    interleaved run by run; the CPU of each Dask run also over the pool run just before it
    (the same load)."""
    root = replicated_trials(work, source, count)
    clusters = []
    try:
        for setup in setups:
            clusters.append(_start_cluster(work / f"dask-logs-{setup}", profile,
                                           dask_defaults=setup == "defaults"))
        base = [*CLI, "--quiet", "campaign", str(root), "--format", "html,rerun", "--force"]
        pool: list[tuple[float, float, float]] = []
        dask: dict[str, list[tuple[float, float, float]]] = {k: [] for k in setups}
        paired: dict[str, list[float]] = {k: [] for k in setups}
        for _ in range(runs):
            load = os.getloadavg()[0]
            pool.append((*_timed([*base, "--out", str(work / "out-pool"), "--jobs", "2"]), load))
            for setup, (address, procs) in zip(setups, clusters, strict=True):
                load = os.getloadavg()[0]
                before = _worker_cpu(procs)
                w, cpu = _timed([*base, "--out", str(work / f"out-dask-{setup}"), "--scheduler",
                                 address, "--jobs", "2"])   # --jobs: the figures' processes
                dask[setup].append((w, cpu + _worker_cpu(procs) - before, load))
                paired[setup].append(dask[setup][-1][1] / pool[-1][1])
    finally:
        for _, procs in clusters:
            _stop(procs)
    print(f"campaign of {count} trials, process pool (--jobs 2) vs Dask (scheduler + 2 worker "
          f"processes x 1 thread, profiler {'on' if profile else 'off'}; recommended: "
          f"DASK_WORKER_ENV, defaults: Dask's), interleaved, {runs} run(s) each:")
    mp = _summary("pool", pool)
    cpu_pool = statistics.median(r[1] for r in pool)
    for setup in setups:
        md = _summary(f"dask {setup} (CPU includes the cluster's processes)", dask[setup])
        cpu = statistics.median(r[1] for r in dask[setup])
        print(f"  throughput: pool {count / mp:.2f} trials/s, dask {setup} {count / md:.2f} "
              f"trials/s, dask/pool {mp / md:.2f} (goal >= 0.90); CPU dask/pool "
              f"{cpu / cpu_pool:.3f} (medians), per run over the pool run before it: "
              + ", ".join(f"{r:.3f}" for r in paired[setup])
              + f"; load now {os.getloadavg()[0]:.1f}")


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--_phases-child":
        _phases_child(Path(sys.argv[2]), Path(sys.argv[3]))
        return
    if len(sys.argv) == 6 and sys.argv[1] == "--_timeline-child":
        _timeline_child(Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4]),
                        Path(sys.argv[5]))
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--runs", type=int, default=3, help="wall-clock runs each (0: skip)")
    parser.add_argument("--dask-trials", type=int, default=200, help="0: skip the Dask part")
    parser.add_argument("--dask-runs", type=int, default=1)
    parser.add_argument("--dask-profile", action="store_true",
                        help="keep the Dask workers' statistical profiler on (default off)")
    parser.add_argument("--dask-setup", choices=("recommended", "defaults", "both"),
                        default="recommended",
                        help="the cluster started with the DASK_WORKER_ENV of "
                             "ductam_logs.cli.campaign_cmd (default), with Dask's defaults (the "
                             "profiler off unless --dask-profile), or one of each, interleaved")
    parser.add_argument("--no-phases", dest="phases", action="store_false")
    parser.add_argument("--timeline", type=int, nargs="*", default=[], metavar="JOBS",
                        help="also log every step and task of a campaign with these --jobs "
                             "(e.g. --timeline 1 2): per process, wall and CPU; with 2 or more "
                             "the core use per stretch (the process tree's CPU sampled)")
    parser.add_argument("--ceiling", type=int, default=0, metavar="RUNS",
                        help="the hardware ceiling: 2 independent --jobs 1 campaigns over the "
                             "two halves of the trials, solo vs concurrently (RUNS rounds)")
    parser.add_argument("--reference", type=Path, default=None,
                        help="a checkout whose phases are measured too (e.g. main before)")
    parser.add_argument("--work", type=Path, default=Path("/tmp/ductam-bench-campaign"))
    parser.add_argument("--bytecode", type=Path, default=None, metavar="DIR",
                        help="let the children cache compiled modules in DIR (as installed)")
    args = parser.parse_args()
    if args.bytecode is not None:
        BYTECODE.append(str(args.bytecode.resolve()))
    work: Path = args.work
    work.mkdir(parents=True, exist_ok=True)
    print(f"cores: {os.cpu_count()}, load average at start: {os.getloadavg()}; bytecode "
          f"cache: {BYTECODE[0] if BYTECODE else 'none (the modules compiled in every run)'}",
          flush=True)
    root = simulated_trials(work, args.trials)
    t1 = {ROOT: 0.0}
    trees = [ROOT] + ([args.reference.resolve()] if args.reference is not None else [])
    if args.phases:
        t1 = {tree: phases(root, work, tree) for tree in trees}
    serial = 0.0
    for jobs in args.timeline:
        for tree in trees:
            s = timeline(root, work, jobs, tree, t1.get(tree, 0.0))
            serial = s if tree == ROOT and s else serial
    if args.runs:
        wall(root, work, args.runs, args.trials, trees)
    if args.ceiling:
        ceiling(root, work, args.ceiling, args.trials, serial)
    if args.dask_trials:
        setups = ("recommended", "defaults") if args.dask_setup == "both" else (
            args.dask_setup,)
        dask_vs_pool(root, work, args.dask_trials, args.dask_runs, args.dask_profile, setups)
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
