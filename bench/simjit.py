"""STUDY (issue 13): what a numba-compiled physics step gains and costs for ``simulate figure8``.

Needs numba (not a project dependency): ``pip install --target /tmp/numba-site numba`` and
``PYTHONPATH=$PWD:/tmp/numba-site``. The kernel is bench/simjit_kernel.py, the loop using it
bench/simjit_loop.py (``run_raw`` without guidance / objects). Subcommands::

    PY=/work/main/.venv/bin/python; export PYTHONPATH=$PWD:/tmp/numba-site
    $PY bench/simjit.py check            # RawBatch bit for bit against run_raw (6 cases)
    $PY bench/simjit.py files            # the written files' sha256, patched CLI vs package
    $PY bench/simjit.py e2e --runs 5 [--aot DIR]  # fresh CLI processes, CPU medians
    $PY bench/simjit_aot.py DIR          # the chunk kernel built ahead of time (SIMJIT_AOT=DIR)
    $PY bench/simjit.py cache            # cold compile, warm load, read-only package dir
    $PY bench/simjit.py phases           # in process: numba import, load, loop, core per step
    NUMBA_DISABLE_JIT=1 $PY bench/simjit.py scalar   # the same kernel as Python floats (n = 1)
    $PY bench/simjit.py cli ARGS...      # ductam-report ARGS with run_raw -> run_raw_jit
    valgrind --tool=callgrind --callgrind-out-file=/dev/null $PY bench/simjit.py loop S

(``loop S``: the jit loop for S s of the figure-8 after a warm-up call, for instruction counts
as bench/sim_instructions.py ``loop S``.)
"""

from __future__ import annotations

import argparse
import hashlib
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
sys.path.insert(0, str(BENCH))
SIMULATED_S = 31.0
FILES = ("flight.ulg", "mocap.csv", "onboard.mcap", "trial.toml", "ground_truth.json")


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _cases() -> list[tuple[str, str, tuple[int, ...], float | None, str, dict[str, float], int]]:
    """(scenario, mode, seeds, duration, level, overrides, chunk_steps); the gusty ones crash
    (every run aborted at 0.28-1.0 s and the loop stopped early; a batch with one survivor)."""
    gusty, gusty2 = {"gust_torque_std_n_m": 0.3}, {"gust_torque_std_n_m": 0.15}
    return [("figure8", "duct", (0,), None, "full", {}, 0),
            ("figure8", "quad", (0,), None, "full", {}, 0),
            ("figure8", "duct", (7,), None, "full", {}, 37),
            ("figure8", "duct", (3, 4, 5), 8.0, "full", {}, 0),
            ("figure8", "quad", tuple(range(40)), 3.0, "truth", {}, 0),
            ("figure8", "duct", tuple(range(33)), 2.0, "full", {}, 0),
            ("figure8", "duct", (0, 1, 2), 10.0, "full", gusty, 0),
            ("figure8", "duct", (0, 1, 2), 10.0, "full", gusty, 33),
            ("figure8", "duct", (0, 1, 2), 10.0, "full", gusty2, 0)]


def check() -> int:
    """Every channel of the jit loop's RawBatch against the package's, byte for byte."""
    import simjit_loop

    from ductam_logs.sim import _mode, _prepare
    from ductam_logs.sim.runner import RecordLevel, run_raw

    bad = 0
    for scen, mode, seeds, dur, lvl, overrides, chunk in _cases():
        spec, params, _ = _prepare(scen, dict(overrides))
        m, level = _mode(mode), RecordLevel(lvl)
        b = run_raw(spec, m, seeds, params, level=level, duration_s=dur)
        for label in ("step", "chunked"):
            a = (simjit_loop.run_raw_jit(spec, m, seeds, params, level=level, duration_s=dur)
                 if label == "step" else
                 simjit_loop.run_raw_chunked(spec, m, seeds, params, level=level,
                                             duration_s=dur, chunk_steps=chunk))
            diff = [name for name, y in b.channels.items()
                    if not (a.channels[name].count == y.count
                            and a.channels[name].data[:y.count].tobytes()
                            == y.data[:y.count].tobytes()
                            and a.channels[name].t[:y.count].tobytes() == y.t[:y.count].tobytes())]
            same = not diff and a.steps_run == b.steps_run and set(a.channels) == set(b.channels)
            bad += not same
            print(f"{scen} {mode} n={len(seeds)} {dur or 'full'} s {lvl} {overrides or ''} "
                  f"{label} {chunk or ''}: steps {a.steps_run}, aborted "
                  f"{', '.join(f'{x:g}' for x in a.aborted_at_s if x == x) or 'none'}: "
                  f"{'bit-identical' if same else 'DIFFERENT ' + ', '.join(diff)}")
    return 1 if bad else 0


def _simulate(out: Path, jit: bool, env: dict[str, str] | None = None) -> tuple[float, float]:
    """One fresh ``simulate figure8 --mode duct`` process: (wall, CPU) s."""
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, str(BENCH / "simjit.py"), "cli"] if jit else \
        [sys.executable, "-m", "ductam_logs.cli.main"]
    cmd += ["simulate", "figure8", "--mode", "duct", "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=ROOT,
                          env=env or dict(os.environ))
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}\n{done.stderr[-3000:]}")
    for name in FILES:
        if not (out / name).is_file():
            raise SystemExit(f"{out / name} was not written")
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def files(work: Path) -> int:
    """sha256 of every written file, the patched CLI against the package's."""
    _simulate(work / "pkg", jit=False)
    _simulate(work / "jit", jit=True)
    bad = 0
    for name in sorted(str(p.relative_to(work / "pkg")) for p in (work / "pkg").rglob("*")
                       if p.is_file()):
        h = [hashlib.sha256((work / d / name).read_bytes()).hexdigest() for d in ("pkg", "jit")]
        bad += h[0] != h[1]
        print(f"{name:20s} {'same sha256 ' + h[0][:16] if h[0] == h[1] else 'DIFFERENT'}")
    return 1 if bad else 0


def _line(label: str, rows: list[tuple[float, float]]) -> None:
    wall = statistics.median(r[0] for r in rows)
    cpu = statistics.median(r[1] for r in rows)
    print(f"{label}: median wall {wall:.2f} s = {SIMULATED_S / wall:.1f}x, CPU {cpu:.2f} s = "
          f"{SIMULATED_S / cpu:.1f}x (runs wall/CPU "
          f"{', '.join(f'{w:.2f}/{c:.2f}' for w, c in rows)}); load {os.getloadavg()[0]:.1f}")


def e2e(work: Path, runs: int, aot: Path | None) -> None:
    """Fresh processes, interleaved: the package, the patched CLI with the JIT kernel (warm
    numba cache; ``SIMJIT_LOOP=step``: the per-step kernel), and with ``--aot DIR`` the
    ahead-of-time build (no numba import)."""
    print(f"load average at start: {os.getloadavg()[0]:.1f}")
    base = {k: v for k, v in os.environ.items() if k != "SIMJIT_AOT"}
    variants: list[tuple[str, bool, dict[str, str]]] = [
        ("package run_raw", False, base),
        (f"numba JIT ({os.environ.get('SIMJIT_LOOP') or 'chunked'})", True, base)]
    if aot is not None:
        variants.append(("AOT build (chunked)", True, dict(base, SIMJIT_AOT=str(aot))))
    rows: dict[str, list[tuple[float, float]]] = {v[0]: [] for v in variants}
    for _label, jit, env in variants:
        _simulate(work / "warm", jit=jit, env=env)
    for i in range(runs):
        for label, jit, env in variants:
            rows[label].append(_simulate(work / f"run-{i}", jit=jit, env=env))
    for label, got in rows.items():
        _line(f"{label:22s}", got)


def cache(work: Path) -> None:
    """The numba cache: a cold compile, warm loads, a read-only package directory."""
    cold = Path(tempfile.mkdtemp(prefix="numba-cold-", dir=work))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cold))
    print("cold cache (compile), then warm (load), NUMBA_CACHE_DIR fresh:")
    for label in ("cold", "warm", "warm"):
        w, c = _simulate(work / "cache-run", jit=True, env=env)
        print(f"  {label}: wall {w:.2f} s, CPU {c:.2f} s; load {os.getloadavg()[0]:.1f}")
    # the default cache dir is __pycache__ next to the module; read-only -> numba falls back
    ro = Path(tempfile.mkdtemp(prefix="numba-ro-", dir=work))
    shutil.copy(BENCH / "simjit_kernel.py", ro)
    shutil.copy(BENCH / "simjit_loop.py", ro)
    shutil.copy(BENCH / "simjit_layout.py", ro)
    shutil.copy(BENCH / "simjit.py", ro)
    for p in [ro, *ro.iterdir()]:
        p.chmod(0o555 if p.is_dir() else 0o444)
    env_ro = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env_ro["PYTHONDONTWRITEBYTECODE"] = "1"
    code = ("import sys, time; sys.path.insert(0, sys.argv[1]); t = time.process_time(); "
            "import simjit_kernel as sk, numpy as np; from simjit_loop import constants; "
            "xs = np.zeros((1, sk.X_WIDTH)); us = np.zeros((1, sk.U_WIDTH)); "
            "ref = np.zeros((1, 12)); c = np.ones(sk.C_WIDTH); "
            "sk.core_step(0, True, True, False, xs, us, ref, c); "
            "print(f'CPU {time.process_time() - t:.2f} s', sk.core_step.stats.cache_hits, "
            "sk.core_step.stats.cache_misses)")
    # root writes into a 0555 directory anyway: run these as nobody (HOME not writable either)
    prefix = (["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
              if os.geteuid() == 0 else [])
    env_ro["HOME"] = "/nonexistent"
    shared = Path(tempfile.mkdtemp(prefix="numba-shared-", dir=work))
    shared.chmod(0o777)
    for label, extra in (("no NUMBA_CACHE_DIR", {}),
                         ("NUMBA_CACHE_DIR writable", {"NUMBA_CACHE_DIR": str(shared)})):
        print(f"read-only copy of bench/, {label}: import + first core_step call, as "
              f"{'nobody' if prefix else 'this user'} (CPU, cache hits / misses)")
        for _ in range(2):
            done = subprocess.run([*prefix, sys.executable, "-c", code, str(ro)],
                                  capture_output=True, text=True, check=False,
                                  env=dict(env_ro, **extra), cwd="/")
            out = done.stdout.strip() or done.stderr.strip().splitlines()[-1]
            print("  ", out.replace("Counter", "").replace(
                "(int64, bool, bool, bool, Array(float64, 2, 'C', False, aligned=True), "
                "Array(float64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', False, "
                "aligned=True), Array(float64, 1, 'C', False, aligned=True))", "sig"))
    for p in [ro, *ro.iterdir()]:
        if p.name != "__pycache__":
            p.chmod(0o755 if p.is_dir() else 0o644)


def phases() -> None:
    """In-process: numba import, kernel load (cache), the jit loop, the kernel alone."""
    c0 = _cpu()
    import numba  # noqa: F401

    c1 = _cpu()
    import numpy as np
    import simjit_kernel as sk
    import simjit_loop

    from ductam_logs.model.trial import Mode
    from ductam_logs.sim import _prepare
    from ductam_logs.sim.runner import run_raw

    c2 = _cpu()
    spec, params, _ = _prepare("figure8", {})
    print(f"numba import {c1 - c0:.2f} s CPU; kernel modules + package imports {c2 - c1:.2f} s")

    def timed(fn: object, label: str) -> None:
        t0 = _cpu()
        fn(spec, Mode.DUCT, (0,), params, duration_s=0.02)  # type: ignore[operator]
        t1 = _cpu()
        raw = fn(spec, Mode.DUCT, (0,), params)  # type: ignore[operator]
        t2 = _cpu()
        print(f"{label}: first call (numba cache load or compile; 10 steps) {t1 - t0:.2f} s, "
              f"figure8 duct seed 0 loop {t2 - t1:.3f} s CPU "
              f"({1e6 * (t2 - t1) / raw.steps_run:.1f} us/step); load {os.getloadavg()[0]:.1f}")

    timed(simjit_loop.run_raw_jit, "per-step jit (run_raw_jit)")
    timed(simjit_loop.run_raw_chunked, "chunked jit (run_raw_chunked)")
    timed(run_raw, "package run_raw")
    xs = np.zeros((1, sk.X_WIDTH))
    us = np.zeros((1, sk.U_WIDTH))
    us[:, sk.U_GAIN:sk.U_GAIN + 6] = 1.0
    us[:, sk.U_ERR:sk.U_ERR + 9] = np.eye(3).reshape(1, 9)
    xs[:, sk.X_R:sk.X_R + 9] = np.eye(3).reshape(1, 9)
    ref = np.zeros((1, 12))
    c = simjit_loop.constants(params)
    for n in (1, 40, 1000):
        xn, un = np.repeat(xs, n, axis=0), np.repeat(us, n, axis=0)
        reps = max(200, 20000 // n)
        t0 = _cpu()
        for k in range(reps):
            sk.core_step(0, True, k % 5 == 0, k % 20 == 19, xn, un, ref, c)
        per = (_cpu() - t0) / reps
        print(f"core_step alone, n = {n}: {1e6 * per:.2f} us per call ({1e6 * per / n:.2f} us "
              f"per run and step)")


def scalar() -> None:
    """The kernel's source as plain Python on lists (NUMBA_DISABLE_JIT=1), n = 1: per step."""
    from numba import config

    if not config.DISABLE_JIT:
        raise SystemExit("run with NUMBA_DISABLE_JIT=1")
    import numpy as np
    import simjit_kernel as sk
    import simjit_loop

    from ductam_logs.sim import _prepare

    _, params, _ = _prepare("figure8", {})
    xs = np.zeros((1, sk.X_WIDTH))
    us = np.zeros((1, sk.U_WIDTH))
    us[:, sk.U_GAIN:sk.U_GAIN + 6] = 1.0
    us[:, sk.U_ERR:sk.U_ERR + 9] = np.eye(3).reshape(1, 9)
    xs[:, sk.X_R:sk.X_R + 9] = np.eye(3).reshape(1, 9)
    ref = np.zeros((1, 12)).tolist()
    c = simjit_loop.constants(params).tolist()
    xl, ul = xs.tolist(), us.tolist()
    reps = 5000
    t0 = _cpu()
    for k in range(reps):
        sk.core_step(0, True, k % 5 == 0, k % 20 == 19, xl, ul, ref, c)
    per = (_cpu() - t0) / reps
    print(f"core_step as Python floats (lists), n = 1: {1e6 * per:.1f} us per step "
          f"(x 15500 steps = {per * 15500:.2f} s); load {os.getloadavg()[0]:.1f}")


def loop(seconds: float) -> None:
    """The chunked loop (``SIMJIT_LOOP=step``: the per-step one) for ``seconds`` of the figure-8
    after a 10-step warm-up call (the numba cache load or the AOT import)."""
    import simjit_loop

    from ductam_logs.model.trial import Mode
    from ductam_logs.sim import _prepare

    fn = (simjit_loop.run_raw_jit if os.environ.get("SIMJIT_LOOP") == "step"
          else simjit_loop.run_raw_chunked)
    spec, params, _ = _prepare("figure8", {})
    fn(spec, Mode.DUCT, (0,), params, duration_s=0.02)
    if seconds > 0:
        fn(spec, Mode.DUCT, (0,), params, duration_s=seconds)


def cli(argv: list[str]) -> int:
    """``ductam-report ARGV`` with the package's run_raw replaced by the study's for scenarios
    without guidance and objects (the others keep the package's loop)."""
    import simjit_loop

    import ductam_logs.sim.runner as runner
    from ductam_logs.cli.main import main as cli_main
    from ductam_logs.sim.scenarios import base

    study = (simjit_loop.run_raw_jit if os.environ.get("SIMJIT_LOOP") == "step"
             else simjit_loop.run_raw_chunked)
    package = runner.run_raw

    def run_raw(spec, mode, seeds, params, level=runner.RecordLevel.FULL,  # type: ignore[no-untyped-def]
                duration_s=None):
        plain = spec.guidance is None and spec.interactions is base._no_interactions
        return (study if plain else package)(spec, mode, seeds, params, level=level,
                                             duration_s=duration_s)

    runner.run_raw = run_raw
    return cli_main(argv)


def main() -> int:
    if sys.argv[1:2] == ["cli"]:
        return cli(sys.argv[2:])
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["check", "files", "e2e", "cache", "phases", "scalar",
                                     "loop"])
    ap.add_argument("seconds", nargs="?", type=float, default=2.0)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--aot", type=Path, default=None, help="e2e: also the AOT build in DIR")
    ap.add_argument("--work", type=Path, default=Path("/tmp/ductam-bench-simjit"))
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    if args.what == "check":
        return check()
    if args.what == "files":
        return files(args.work)
    if args.what == "e2e":
        e2e(args.work, args.runs, args.aot)
    elif args.what == "cache":
        cache(args.work)
    elif args.what == "phases":
        phases()
    elif args.what == "scalar":
        scalar()
    else:
        loop(args.seconds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
