"""Impossible sample times in a ULog: far outside the log's span, or lone spikes.

A flipped bit in a ``timestamp`` field gives a sample dated years after (or days before) the
rest of the log; the reader keeps it (as pyulog does) and takes the largest timestamp as the
log's end. Such samples are left out of the streams (and so of spans, metrics and plots) and
counted in one ``clock`` issue per topic; nothing else is dropped.

The rule (see docs/ulog.md):

* the log's span is robust: from the header's start time to the 99.9th percentile of every
  read timestamp; a sample more than ``max(10 s, 10 % of that span)`` before its start or after
  its end is impossible, except a topic's first message dated between boot and the start (the
  logger writes the last message of a rarely published topic when it subscribes);
* a lone spike is impossible too: a sample more than ``max(1 s, 100 median steps)`` away from
  both neighbours while the neighbours are within that of each other (a time that jumps and
  comes back). Other backward steps are kept and sorted (``non_monotonic``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

__all__ = ["TimeWindow", "impossible_times", "time_window"]

FloatArray = npt.NDArray[np.float64]

_MIN_SLACK_US: Final = 10e6
_SLACK_FRACTION: Final = 0.10
_END_PERCENTILE: Final = 99.9
_MIN_SPIKE_US: Final = 1e6
_SPIKE_STEPS: Final = 100.0


@dataclass(frozen=True)
class TimeWindow:
    """Plausible sample times of one log, us since boot (``lo_us`` .. ``hi_us``)."""

    lo_us: float = -np.inf
    hi_us: float = np.inf


def time_window(start_us: int, timestamps: Iterable[FloatArray]) -> TimeWindow:
    """The window of a log whose header says ``start_us`` and whose topics hold
    ``timestamps`` (us)."""
    parts = [np.asarray(t, dtype=np.float64) for t in timestamps]
    pooled = np.concatenate(parts) if parts else np.zeros(0)
    pooled = pooled[np.isfinite(pooled)]
    if pooled.size == 0:
        return TimeWindow()
    end = float(np.percentile(pooled, _END_PERCENTILE))
    end = max(end, float(start_us))
    slack = max(_MIN_SLACK_US, _SLACK_FRACTION * (end - start_us))
    return TimeWindow(float(start_us) - slack, end + slack)


def impossible_times(t_us: FloatArray, window: TimeWindow) -> npt.NDArray[np.bool_]:
    """Which samples of one topic (``t_us`` in log order) have impossible times."""
    t = np.asarray(t_us, dtype=np.float64)
    keep: npt.NDArray[np.intp] | None
    lo, hi = (float(t.min()), float(t.max())) if t.size else (math.nan, math.nan)
    if (math.isfinite(lo) and math.isfinite(hi)  # so every sample is finite (NaN fails)
            and window.lo_us <= lo and hi <= window.hi_us):
        bad = np.zeros(t.size, dtype=np.bool_)  # the usual case: nothing to leave out
        keep, tk = None, t
    else:
        bad = ~np.isfinite(t) | (t < window.lo_us) | (t > window.hi_us)
        if t.size and 0.0 <= t[0] < window.lo_us:
            bad[0] = False  # a topic's first message may be an old one, latched at subscription
        keep = np.flatnonzero(~bad)
        tk = t[keep]
    if tk.size >= 3:
        steps = np.abs(np.diff(tk))
        if not steps.max() > _MIN_SPIKE_US:     # no step beyond the smallest limit: no spike
            return bad
        positive = steps[steps > 0]
        limit = max(_MIN_SPIKE_US, _SPIKE_STEPS * float(np.median(positive))
                    if positive.size else _MIN_SPIKE_US)
        before = steps[:-1] > limit
        after = steps[1:] > limit
        bridge = np.abs(tk[2:] - tk[:-2]) <= limit
        spikes = np.flatnonzero(before & after & bridge) + 1
        bad[spikes if keep is None else keep[spikes]] = True
    return bad
