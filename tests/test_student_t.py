"""metrics/student_t.py returns scipy.stats.t's ppf and sf bit for bit (the campaign's
groups.csv, comparisons.csv and check.json print these numbers in full)."""

from __future__ import annotations

import math
import struct
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats as sps

from ductam_logs.metrics.student_t import t_ppf, t_sf

#: Degrees of freedom: the campaign's integers (n - 1), Welch's fractions, the extremes and the
#: invalid ones.
DFS = (1.0, 2.0, 3.0, 4.0, 5.0, 9.0, 10.0, 19.0, 29.0, 99.0, 199.0, 1e3, 1e6, 1e12, 1.5,
       2.718281828, 3.3333333333333335, 7.62, 17.0000001, 0.5, 0.1, 1e-6, 1e-300, math.inf,
       0.0, -0.0, -1.0, -math.inf, math.nan)
QS = (0.975, 0.025, 0.5, 0.95, 0.995, 0.9, 0.1, 1e-10, 1e-300, 1.0 - 1e-16, 0.0, 1.0, -0.1,
      1.1, math.nan)
XS = (0.0, -0.0, 0.1, -0.1, 1.0, -1.0, 1.96, 2.0, 3.5, 12.0, 40.0, 1e3, 1e10, -1e10, 1e300,
      math.inf, -math.inf, math.nan, 5e-324)


def _bits(v: float) -> bytes:
    return b"nan" if math.isnan(v) else struct.pack("<d", v)


def _rng_values() -> list[tuple[float, float]]:
    rng = np.random.default_rng(13)
    return [(float(x), float(d)) for x, d in zip(rng.normal(0.0, 4.0, 300),
                                                np.exp(rng.uniform(-2.0, 7.0, 300)),
                                                strict=True)]


@pytest.mark.parametrize("df", DFS)
def test_ppf_is_scipy_stats_bit_for_bit(df: float) -> None:
    for q in QS:
        assert _bits(t_ppf(q, df)) == _bits(float(sps.t.ppf(q, df))), (q, df)


@pytest.mark.parametrize("df", DFS)
def test_sf_is_scipy_stats_bit_for_bit(df: float) -> None:
    for x in XS:
        assert _bits(t_sf(x, df)) == _bits(float(sps.t.sf(x, df))), (x, df)


def test_random_arguments_are_scipy_stats_bit_for_bit() -> None:
    for x, df in _rng_values():
        assert _bits(t_sf(abs(x), df)) == _bits(float(sps.t.sf(abs(x), df))), (x, df)
        q = float(sps.norm.cdf(x))
        assert _bits(t_ppf(q, df)) == _bits(float(sps.t.ppf(q, df))), (q, df)


def test_integer_degrees_of_freedom_as_the_paper_check_passes_them() -> None:
    for n in range(1, 60):
        assert _bits(t_ppf(0.975, n)) == _bits(float(sps.t.ppf(0.975, n))), n


def test_the_statistics_and_the_check_do_not_import_scipy_stats() -> None:
    """The campaign's end (statistics, tables, paper check) runs without ``scipy.stats``
    (0.7-0.9 s of CPU to import)."""
    code = ("import sys\n"
            "from ductam_logs.reports import stats\n"
            "from ductam_logs.metrics.check import _stats\n"
            "import ductam_logs.reports.campaign_report\n"
            "stats.summarize([1.0, 2.0, 4.0]); stats.welch([1.0, 2.0, 4.0], [3.0, 5.0, 9.0])\n"
            "stats.paired([1.0, 2.0, 4.0], [3.0, 5.0, 9.0]); _stats([1.0, 2.5])\n"
            "print(sorted(m for m in sys.modules if m.startswith('scipy.stats')))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]"
