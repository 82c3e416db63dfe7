"""Descriptive statistics and two-sample tests over repeated trials (pure functions).

Values are plain floats in the metric's catalog unit; non-finite values are dropped before any
statistic (the caller counts them). The choices, stated once here and in docs/campaign.md:

* spread: sample standard deviation (``ddof = 1``);
* 95 % interval of the mean: Student t, ``mean +- t(0.975, n - 1) * std / sqrt(n)``;
* effect size: Hedges' g, ``(mean_a - mean_b) / s_pooled * J``, ``J = 1 - 3 / (4 df - 1)``,
  ``df = n_a + n_b - 2``, ``s_pooled`` from both sample variances;
* test: Welch's unequal-variance t test (two-sided, Welch-Satterthwaite degrees of freedom),
  or the paired t test on the differences when the trials are paired;
* the difference is ``a - b`` with its 95 % interval from the same t distribution.

A spread below ``1e-12`` of the values' magnitude is rounding, taken as none (no effect size,
no test). A statistic that needs more data than there is (std of one value, a test with a
group of one) is None, and ``note`` says why; nothing is NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TypeAlias

import numpy as np

from ductam_logs.metrics.student_t import t_ppf, t_sf

__all__ = [
    "CI_METHOD",
    "Difference",
    "Summary",
    "hedges_g",
    "paired",
    "summarize",
    "welch",
]

#: A sample: a sequence of floats or a float array.
Values: TypeAlias = "Sequence[float] | np.ndarray"

#: How the intervals are computed (written to the CSV files and the tables).
CI_METHOD = "95 % Student t interval of the mean"


def _none(spread: float, *means: float) -> bool:
    """Whether ``spread`` is zero up to rounding of values of size ``means``."""
    return spread <= 1e-12 * max(1e-300, *(abs(m) for m in means))


@lru_cache(maxsize=512)
def _t975(df: float) -> float:
    """The 0.975 quantile of Student's t with ``df`` degrees of freedom (memoized: a campaign
    asks for the same few df thousands of times)."""
    return t_ppf(0.975, df)


def _finite(values: Values) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    return a[np.isfinite(a)]


@dataclass(frozen=True)
class Summary:
    """One sample: n, mean, median, std (ddof 1), 95 % t interval of the mean, min, max.

    ``note`` says why a field is None ("" when every field is set).
    """

    n: int
    mean: float | None = None
    median: float | None = None
    std: float | None = None
    ci_low: float | None = None
    ci_high: float | None = None
    min: float | None = None
    max: float | None = None
    note: str = ""


def summarize(values: Values) -> Summary:
    """:class:`Summary` of the finite ``values``."""
    a = _finite(values)
    n = int(a.size)
    if n == 0:
        return Summary(0, note="no values")
    mean, med = float(a.mean()), float(np.median(a))
    lo, hi = float(a.min()), float(a.max())
    if n == 1:
        return Summary(1, mean, med, None, None, None, lo, hi,
                       note="n = 1: no standard deviation or interval")
    std = float(a.std(ddof=1))
    half = _t975(float(n - 1)) * std / math.sqrt(n)
    return Summary(n, mean, med, std, mean - half, mean + half, lo, hi)


def hedges_g(a: Values, b: Values) -> float | None:
    """Hedges' g of ``a`` against ``b`` (bias-corrected standardized mean difference); None when
    a group has fewer than 2 values or the pooled standard deviation is 0."""
    x, y = _finite(a), _finite(b)
    if x.size < 2 or y.size < 2:
        return None
    df = x.size + y.size - 2
    pooled = math.sqrt(((x.size - 1) * x.var(ddof=1) + (y.size - 1) * y.var(ddof=1)) / df)
    if _none(pooled, float(x.mean()), float(y.mean())):
        return None
    return float((x.mean() - y.mean()) / pooled * (1.0 - 3.0 / (4.0 * df - 1.0)))


@dataclass(frozen=True)
class Difference:
    """``a`` against ``b``: sizes, means, the difference ``a - b`` with its 95 % interval,
    Hedges' g, and the test (``welch_t`` or ``paired_t``: statistic, df, two-sided p).

    ``note`` says why a field is None ("" when every field is set).
    """

    test: str
    n_a: int
    n_b: int
    mean_a: float | None = None
    mean_b: float | None = None
    difference: float | None = None
    ci_low: float | None = None
    ci_high: float | None = None
    hedges_g: float | None = None
    statistic: float | None = None
    df: float | None = None
    p_value: float | None = None
    note: str = ""


def _mean(a: np.ndarray) -> float | None:
    return float(a.mean()) if a.size else None


def _t_result(diff: float, se: float, df: float) -> tuple[float, float, float, float]:
    """(t, p two-sided, ci low, ci high) of a difference with standard error ``se``."""
    t = diff / se
    half = _t975(df) * se
    return t, 2.0 * t_sf(abs(t), df), diff - half, diff + half


def welch(a: Values, b: Values) -> Difference:
    """Welch's t test of ``a`` against ``b`` (independent samples, unequal variances)."""
    x, y = _finite(a), _finite(b)
    base = Difference("welch_t", int(x.size), int(y.size), _mean(x), _mean(y))
    if x.size == 0 or y.size == 0:
        return _with(base, note="a group has no values")
    diff = float(x.mean() - y.mean())
    if x.size < 2 or y.size < 2:
        return _with(base, difference=diff, note="a group has n = 1: no test")
    va, vb = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(va + vb)
    g = hedges_g(x, y)
    if _none(se, float(x.mean()), float(y.mean())):
        return _with(base, difference=diff, hedges_g=g, note="no spread in either group")
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    t, p, lo, hi = _t_result(diff, se, float(df))
    return _with(base, difference=diff, ci_low=lo, ci_high=hi, hedges_g=g, statistic=t,
                 df=float(df), p_value=p)


def paired(a: Values, b: Values) -> Difference:
    """Paired t test of ``a[i]`` against ``b[i]`` (pairs with a non-finite member are dropped);
    Hedges' g is the between-group one, as for :func:`welch`."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length: {x.size} and {y.size}")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    base = Difference("paired_t", int(x.size), int(y.size), _mean(x), _mean(y))
    if x.size == 0:
        return _with(base, note="no complete pair")
    d = x - y
    diff = float(d.mean())
    if d.size < 2:
        return _with(base, difference=diff, note="one pair: no test")
    se = float(d.std(ddof=1)) / math.sqrt(d.size)
    g = hedges_g(x, y)
    if _none(se, float(x.mean()), float(y.mean())):
        return _with(base, difference=diff, hedges_g=g, note="the differences do not vary")
    t, p, lo, hi = _t_result(diff, se, float(d.size - 1))
    return _with(base, difference=diff, ci_low=lo, ci_high=hi, hedges_g=g, statistic=t,
                 df=float(d.size - 1), p_value=p)


def _with(base: Difference, **values: float | str | None) -> Difference:
    from dataclasses import replace

    return replace(base, **values)  # type: ignore[arg-type]
