"""Ingest benchmark: ``ductam_logs.load`` against the reference readers, side by side.

* every shared ULog: median time of ``ductam_logs.load(path)`` against pyulog's own parse of
  the same topics (``ULog(path, message_name_filter_list=ULOG_TOPICS)``), and their ratio
  (the goal of issue 2 is a ratio of at most 1.5);
* every shared CSV: MB/s of ``ductam_logs.load(path)`` against plain ``pandas.read_csv`` of
  the same file from its first data row.

Runs are interleaved (ours, reference, ours, ...) so that load from other processes on the
machine affects both alike; one untimed warm-up run of each comes first. The ULog table also
gives the ratio of the fastest runs, which a busy shared machine disturbs least.

Usage::

    /work/venv/bin/python bench/ingest.py [--runs 7] [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import re
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

_ROOT = Path(__file__).resolve().parents[1]
_DEFAULT_DATA = _ROOT.parent / "shared" / "data"
_FIRST_DATA_ROW = re.compile(r"^\s*\d+\s*[,;]")


@dataclass(frozen=True)
class Timing:
    """Median and spread of one callable's wall time, in seconds (None = it failed)."""

    median_s: float | None
    spread_s: float
    error: str = ""
    min_s: float | None = None


def _loader() -> Callable[[Path], Any]:
    """``ductam_logs.load`` when the lead's loader exists, else the bare ULog parser."""
    try:
        from ductam_logs.parsers import loader  # noqa: F401
    except ImportError:
        from ductam_logs.parsers.base import ParseOptions
        from ductam_logs.parsers.ulog import ULogParser

        parser = ULogParser()
        return lambda path: parser.parse(path, ParseOptions())
    import ductam_logs

    return ductam_logs.load


def _time_pair(ours: Callable[[], Any], theirs: Callable[[], Any],
               runs: int) -> tuple[Timing, Timing]:
    """Interleaved timings of two callables (a failing one gives a Timing with its error)."""
    results: list[list[float]] = [[], []]
    errors = ["", ""]
    for fn_index, fn in enumerate((ours, theirs)):  # warm-up (imports, page cache)
        try:
            fn()
        except Exception as err:  # the benchmark reports, it does not stop
            errors[fn_index] = f"{type(err).__name__}: {err}".splitlines()[0][:80]
    for _ in range(runs):
        for fn_index, fn in enumerate((ours, theirs)):
            if errors[fn_index]:
                continue
            t0 = time.perf_counter()
            fn()
            results[fn_index].append(time.perf_counter() - t0)

    def timing(i: int) -> Timing:
        if errors[i] or not results[i]:
            return Timing(None, 0.0, errors[i])
        values = results[i]
        return Timing(statistics.median(values), max(values) - min(values), min_s=min(values))

    return timing(0), timing(1)


def _first_data_row(path: Path) -> int:
    """Index of the first line that starts with a frame number (mocap CSV exports)."""
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        for i, line in enumerate(fh):
            if _FIRST_DATA_ROW.match(line) and line.count(",") + line.count(";") >= 2:
                return i
    return 0


def _ratio(ours: Timing, theirs: Timing, minima: bool = False) -> str:
    a, b = (ours.min_s, theirs.min_s) if minima else (ours.median_s, theirs.median_s)
    return "n/a" if a is None or b is None else f"{a / b:.2f}"


def _rate(mb: float, t: Timing) -> str:
    return "n/a" if t.median_s is None else f"{mb / t.median_s:.1f}"


def _fmt_ms(t: Timing) -> str:
    return "n/a" if t.median_s is None else f"{t.median_s * 1e3:.1f}"


def bench_ulogs(data_dir: Path, runs: int) -> list[str]:
    from pyulog import ULog

    from ductam_logs.parsers.ulog import ULOG_TOPICS

    load = _loader()
    rows = ["| ULog | MB | ductam_logs.load ms | pyulog ms (same topics) | ratio "
            "| ratio of minima |",
            "|---|---:|---:|---:|---:|---:|"]
    for path in sorted((data_dir / "ulog").glob("*.ulg")):
        ours, theirs = _time_pair(
            partial(load, path),
            partial(ULog, str(path), message_name_filter_list=list(ULOG_TOPICS),
                    disable_str_exceptions=True),
            runs)
        note = f" ({ours.error})" if ours.error else ""
        rows.append(f"| {path.name} | {path.stat().st_size / 1e6:.2f} | {_fmt_ms(ours)}{note} "
                    f"| {_fmt_ms(theirs)} | {_ratio(ours, theirs)} "
                    f"| {_ratio(ours, theirs, minima=True)} |")
    return rows


def bench_csvs(data_dir: Path, runs: int) -> list[str]:
    import pandas as pd

    load = _loader()
    rows = ["| CSV | MB | ductam_logs.load MB/s | pandas.read_csv MB/s | ratio (time) |",
            "|---|---:|---:|---:|---:|"]
    for path in sorted((data_dir / "mocap").glob("*.csv")):
        mb = path.stat().st_size / 1e6
        skip = _first_data_row(path)
        ours, theirs = _time_pair(partial(load, path),
                                  partial(pd.read_csv, path, skiprows=skip, header=None), runs)

        note = f" ({ours.error})" if ours.error else ""
        rows.append(f"| {path.name} | {mb:.2f} | {_rate(mb, ours)}{note} | {_rate(mb, theirs)} "
                    f"| {_ratio(ours, theirs)} |")
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="timed runs per file (median; >= 5)")
    ap.add_argument("--data", type=Path, default=_DEFAULT_DATA, help="the shared data dir")
    args = ap.parse_args()
    runs = max(5, args.runs)
    if not (args.data / "ulog").is_dir():
        print(f"no shared data at {args.data}")
        return 2
    print(f"runs per file: {runs} (median), interleaved with the reference\n")
    print("\n".join(bench_ulogs(args.data, runs)))
    print()
    print("\n".join(bench_csvs(args.data, runs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
