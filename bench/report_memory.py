"""Where ``report``'s memory goes: resident set size sampled against the running code.

Runs ``ductam-report report TRIAL --out OUT --format ...`` in this process while a thread
samples, every ``--every`` seconds, the process's resident set size (``/proc/self/statm``) and
the main thread's innermost ``ductam_logs`` frames. It prints the peak RSS, the RSS at the end
of each top-level phase (load, metrics, panels, html, rerun), and the ten code locations with
the highest RSS seen while they ran (a sampling profile of memory, like memray's high-water
mark, without its allocator hooks: what is resident, not who allocated it). Linux only.

Usage::

    PYTHONPATH=$PWD /work/main/.venv/bin/python bench/report_memory.py TRIAL
        [--out /tmp/ductam-report-memory] [--format html,rerun] [--every 0.05]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

_PAGE = os.sysconf("SC_PAGE_SIZE")
_PACKAGE = "ductam_logs"


def _rss_mb() -> float:
    with open("/proc/self/statm", encoding="ascii") as fh:
        return int(fh.read().split()[1]) * _PAGE / 2**20


def _frames(frame: FrameType | None) -> Iterator[FrameType]:
    while frame is not None:
        yield frame
        frame = frame.f_back


def _where(frame: FrameType | None, depth: int = 3) -> str:
    """The innermost ``depth`` ductam_logs frames, innermost last (``module:function:line``)."""
    ours = []
    for f in _frames(frame):
        name = f.f_globals.get("__name__", "")
        if name.startswith(_PACKAGE) and not name.startswith(f"{_PACKAGE}.cli"):
            ours.append(f"{name.removeprefix(_PACKAGE + '.')}:{f.f_code.co_name}:{f.f_lineno}")
            if len(ours) == depth:
                break
    return " < ".join(ours) or "(outside ductam_logs)"


def _phase(frame: FrameType | None) -> str:
    """The outermost ductam_logs call below the CLI: the pipeline phase."""
    names = [f.f_code.co_name for f in _frames(frame)
             if f.f_globals.get("__name__", "").startswith(_PACKAGE)]
    for key in ("write_recording", "write_trial_html", "trial_panels", "assemble", "load"):
        if key in names:
            return key
    return "other"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trial", type=Path)
    ap.add_argument("--out", type=Path, default=Path("/tmp/ductam-report-memory"))
    ap.add_argument("--format", default="html,rerun")
    ap.add_argument("--every", type=float, default=0.05, help="sampling interval, s")
    ap.add_argument("--timeline", type=float, default=0.0, metavar="S",
                    help="also print one sample every S seconds (0: none)")
    args = ap.parse_args()

    from ductam_logs.cli.main import main as cli

    main_id = threading.get_ident()
    samples: list[tuple[float, float, str, str]] = []
    stop = threading.Event()

    def sample() -> None:
        t0 = time.perf_counter()
        while not stop.wait(args.every):
            frame = sys._current_frames().get(main_id)
            samples.append((time.perf_counter() - t0, _rss_mb(), _phase(frame), _where(frame)))

    from ductam_logs.reports import pipeline  # noqa: F401  (imports counted before the run)

    base = _rss_mb()
    thread = threading.Thread(target=sample, daemon=True)
    cpu0 = time.process_time()
    thread.start()
    rc = cli(["report", str(args.trial), "--out", str(args.out), "--format", args.format])
    stop.set()
    thread.join()
    cpu = time.process_time() - cpu0
    if not samples:
        raise SystemExit("no samples (the report ended before the first one)")
    peak = max(samples, key=lambda s: s[1])
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"exit {rc}; CPU {cpu:.1f} s; RSS after imports {base:.0f} MiB; peak sampled "
          f"{peak[1]:.0f} MiB at {peak[0]:.1f} s in {peak[3]}; peak (ru_maxrss) {maxrss:.0f} "
          f"MiB; load {os.getloadavg()[0]:.1f}")
    if args.timeline > 0:
        next_t = 0.0
        for t, rss, _, loc in samples:
            if t >= next_t:
                print(f"  {t:7.1f} s {rss:7.0f} MiB  {loc}")
                next_t = t + args.timeline
    print("phase: RSS at its last sample, its peak (MiB)")
    phases: dict[str, tuple[float, float]] = {}
    for _, rss, phase, _ in samples:
        last, top = phases.get(phase, (0.0, 0.0))
        phases[phase] = (rss, max(top, rss))
    for phase, (last, top) in phases.items():
        print(f"  {phase:18s} {last:7.0f} {top:7.0f}")
    print("code locations with the highest RSS while they ran (MiB, samples):")
    where: dict[str, tuple[float, int]] = {}
    for _, rss, _, loc in samples:
        top, n = where.get(loc, (0.0, 0))
        where[loc] = (max(top, rss), n + 1)
    for loc, (top, n) in sorted(where.items(), key=lambda kv: -kv[1][0])[:12]:
        print(f"  {top:7.0f} {n:5d}  {loc}")


if __name__ == "__main__":
    main()
