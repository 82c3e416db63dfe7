"""Shared timing helper of the benchmark scripts (run as ``python bench/<name>.py``)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def interleaved_medians(ours: Callable[[], object], theirs: Callable[[], object],
                        runs: int) -> tuple[float, float]:
    """Median wall times (s) of ``ours`` and ``theirs`` over ``runs`` alternating runs, after
    one untimed warm-up call of each (imports, page cache), so both see the same load."""
    ours()
    theirs()
    a: list[float] = []
    b: list[float] = []
    for _ in range(runs):
        t0 = time.perf_counter()
        ours()
        a.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        theirs()
        b.append(time.perf_counter() - t0)
    return statistics.median(a), statistics.median(b)
