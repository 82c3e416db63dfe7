"""The campaign statistics as pure functions: against scipy.stats and analytic values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from ductam_logs.reports import stats
from ductam_logs.reports.campaign_stats import (
    compare_groups,
    group_stats,
    group_table,
    numeric_metrics,
    parameter_diff,
)
from ductam_logs.reports.campaign_tables import latex, latex_escape, markdown, results_cells


def test_summary_of_one_to_five_is_the_analytic_one() -> None:
    s = stats.summarize([1.0, 2.0, 3.0, 4.0, 5.0])
    assert (s.n, s.mean, s.median, s.min, s.max) == (5, 3.0, 3.0, 1.0, 5.0)
    assert s.std == pytest.approx(math.sqrt(2.5))
    half = 2.7764451051977987 * math.sqrt(2.5) / math.sqrt(5)   # t(0.975, 4), tables
    assert (s.ci_low, s.ci_high) == (pytest.approx(3 - half), pytest.approx(3 + half))
    assert s.note == ""


def test_summary_interval_equals_scipy_and_drops_non_finite() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(10.0, 2.0, 17)
    s = stats.summarize([*x, math.nan, math.inf])
    lo, hi = sps.t.interval(0.95, x.size - 1, loc=x.mean(), scale=sps.sem(x))
    assert s.n == 17
    assert (s.ci_low, s.ci_high) == (pytest.approx(lo), pytest.approx(hi))
    assert s.median == pytest.approx(np.median(x)) and s.std == pytest.approx(x.std(ddof=1))


def test_single_and_empty_samples_say_why_instead_of_nan() -> None:
    one = stats.summarize([4.2])
    assert one.n == 1 and one.mean == 4.2 and one.min == one.max == 4.2
    assert one.std is None and one.ci_low is None and one.ci_high is None
    assert "n = 1" in one.note
    none = stats.summarize([math.nan])
    assert none.n == 0 and none.mean is None and none.note == "no values"


def test_welch_equals_scipy_ttest_ind() -> None:
    rng = np.random.default_rng(7)
    a, b = rng.normal(0.05, 0.01, 8), rng.normal(0.08, 0.03, 5)
    r = stats.welch(a, b)
    ref = sps.ttest_ind(a, b, equal_var=False)
    assert r.test == "welch_t" and (r.n_a, r.n_b) == (8, 5)
    assert r.statistic == pytest.approx(ref.statistic)
    assert r.p_value == pytest.approx(ref.pvalue)
    assert r.df == pytest.approx(ref.df)
    ci = ref.confidence_interval(0.95)
    assert (r.ci_low, r.ci_high) == (pytest.approx(ci.low), pytest.approx(ci.high))
    assert r.difference == pytest.approx(a.mean() - b.mean())


def test_paired_equals_scipy_ttest_rel() -> None:
    rng = np.random.default_rng(11)
    a = rng.normal(1.0, 0.2, 6)
    b = a + rng.normal(0.1, 0.05, 6)
    r = stats.paired(a, b)
    ref = sps.ttest_rel(a, b)
    assert r.test == "paired_t" and r.df == 5
    assert r.statistic == pytest.approx(ref.statistic) and r.p_value == pytest.approx(ref.pvalue)
    # a pair with a missing member is dropped as a pair
    r2 = stats.paired([*a, math.nan], [*b, 3.0])
    assert r2.n_a == 6 and r2.statistic == pytest.approx(ref.statistic)


def test_hedges_g_on_known_data() -> None:
    # means 2 and 4, both variances 1 (n = 3): d = -2, J = 1 - 3 / (4 * 4 - 1) = 0.8
    g = stats.hedges_g([1.0, 2.0, 3.0], [3.0, 4.0, 5.0])
    assert g == pytest.approx(-2.0 * 0.8)
    assert stats.hedges_g([1.0], [2.0, 3.0]) is None
    assert stats.hedges_g([1.0, 1.0], [1.0, 1.0]) is None          # no spread: no g


def test_tests_with_too_little_data_give_reasons() -> None:
    r = stats.welch([1.0], [2.0, 3.0])
    assert r.p_value is None and r.difference == pytest.approx(-1.5) and "n = 1" in r.note
    r = stats.welch([], [2.0, 3.0])
    assert r.difference is None and r.note
    r = stats.welch([1.0, 1.0 + 1e-17], [2.0, 2.0])             # rounding is no spread
    assert r.p_value is None and r.hedges_g is None and "spread" in r.note


def _table() -> pd.DataFrame:
    """A per-trial table like ``metric_table``'s: 4 duct and 4 quad cart trials, paired by
    ``pair``; one failed duct trial."""
    rows = []
    duct = [0.04, 0.05, 0.06, 0.05]
    quad = [0.07, 0.09, 0.08, 0.10]
    for i, (d, q) in enumerate(zip(duct, quad, strict=True)):
        for mode, v in (("duct", d), ("quad", q)):
            rows.append({"key": f"{mode}{i}", "status": "ok", "task": "cart", "mode": mode,
                         "m.tracking_rmse_xy_m": v, "m.mean_abs_pitch_deg": None,
                         "tag.pair": str(i), "tag.pilot": "anna" if i < 2 else "ben"})
    rows.append({"key": "bad", "status": "error", "task": "cart", "mode": "duct",
                 "m.tracking_rmse_xy_m": None, "tag.pair": "9", "tag.pilot": "anna"})
    return pd.DataFrame(rows)


def test_groups_and_comparisons_from_a_table() -> None:
    table = _table()
    g = group_table(table, ("task", "mode"))
    assert g.groups == ("cart/duct", "cart/quad")
    frame = group_stats([g, group_table(table, ("task", "mode", "pilot"))])
    row = frame[(frame["group"] == "cart/duct") & (frame["metric"] == "tracking_rmse_xy_m")]
    r = row.iloc[0]
    assert (r["n"], r["trials"], r["failed"]) == (4, 4, 1)
    assert r["mean"] == pytest.approx(0.05) and r["std"] == pytest.approx(np.std(
        [0.04, 0.05, 0.06, 0.05], ddof=1))
    # a metric no trial has: n = 0 with a reason
    r = frame[(frame["group"] == "cart/duct") & (frame["metric"] == "mean_abs_pitch_deg")].iloc[0]
    assert r["n"] == 0 and "does not apply" in r["note"] and pd.isna(r["mean"])
    assert set(frame["group"]) >= {"cart/duct/pilot=anna", "cart/quad/pilot=ben"}
    assert len(frame) == 6 * len(numeric_metrics())
    # duct vs quad: the pair tags make it paired
    comp = compare_groups(g, [("cart/duct", "cart/quad", "duct vs quad")])
    c = comp[comp["metric"] == "tracking_rmse_xy_m"].iloc[0]
    ref = sps.ttest_rel([0.04, 0.05, 0.06, 0.05], [0.07, 0.09, 0.08, 0.10])
    assert c["test"] == "paired_t" and c["p_value"] == pytest.approx(ref.pvalue)
    # without pair tags: Welch
    comp = compare_groups(group_table(table.drop(columns=["tag.pair"]), ("task", "mode")),
                          [("cart/duct", "cart/quad", "duct vs quad")])
    c = comp[comp["metric"] == "tracking_rmse_xy_m"].iloc[0]
    ref = sps.ttest_ind([0.04, 0.05, 0.06, 0.05], [0.07, 0.09, 0.08, 0.10], equal_var=False)
    assert c["test"] == "welch_t" and c["p_value"] == pytest.approx(ref.pvalue)


def test_results_table_cells_are_the_group_numbers() -> None:
    table = _table()
    frame = group_stats([group_table(table, ("task", "mode"))])
    cells = results_cells(frame, "task,mode")
    assert [d.name for d in cells.metrics] == ["tracking_rmse_xy_m"]   # only metrics with data
    md = markdown(cells)
    assert "| cart/duct | 0.0500 ± 0.0082 (n = 4) |" in md
    tex = latex(cells)
    assert r"$0.0500 \pm 0.0082$ (4)" in tex and r"\toprule" in tex


def test_latex_escape() -> None:
    assert latex_escape("a_b 5% #1 & {x} |p|") == (r"a\_b 5\% \#1 \& \{x\} \textbar{}p"
                                                   r"\textbar{}")


def test_parameter_diff_lists_only_differing_parameters() -> None:
    params = {"t1": {"MPC_XY_VEL_MAX": "12", "SYS_AUTOSTART": "4001", "EXTRA": "1"},
              "t2": {"MPC_XY_VEL_MAX": "10", "SYS_AUTOSTART": "4001"},
              "t3": {"MPC_XY_VEL_MAX": "10", "SYS_AUTOSTART": "4001"}}
    groups = {"t1": "cart/duct", "t2": "cart/duct", "t3": "cart/quad"}
    frame = parameter_diff(params, groups)
    assert sorted(set(frame["parameter"])) == ["EXTRA", "MPC_XY_VEL_MAX"]   # not SYS_AUTOSTART
    mpc = frame[frame["parameter"] == "MPC_XY_VEL_MAX"]
    assert list(mpc["value"]) == ["12", "10", "10"]
    assert list(mpc["differs_within_group"]) == [True, True, False]
    assert parameter_diff({"t1": {}, "t2": {}}, {}).empty
