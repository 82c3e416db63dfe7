"""A campaign's statistics end to end: groups.csv, comparisons.csv, tables, figures, the index
sections, failed trials left out, and the per-trial exports (``--export``)."""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest
import report_trials as rt
from scipy import stats as sps

from ductam_logs.campaign import CampaignOptions, CampaignResult, run_campaign
from ductam_logs.cli.main import main
from ductam_logs.metrics.catalog import CATALOG
from ductam_logs.model.trial import Mode

OFFSETS = (0.04, 0.05, 0.07)        # x error of the duct trials, m; quad: + 0.03 m and more


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three duct and three quad figure-8 trials, paired (``pair``) and flown by two pilots,
    and one broken duct trial."""
    root = tmp_path_factory.mktemp("lab")
    for i, off in enumerate(OFFSETS):
        for mode, extra in ((Mode.DUCT, 0.0), (Mode.QUAD, 0.03 + 0.01 * i)):
            d = rt.write_trial_dir(rt.figure8(mode, offset_m=off + extra,
                                              name=f"f8-{mode.value}-{i}"),
                                   root / f"f8-{mode.value}-{i}")
            m = d / "trial.toml"
            pilot = "anna" if i < 2 else "ben"
            m.write_text(m.read_text(encoding="utf-8")
                         + f'\n[setup]\npair = {i}\npilot = "{pilot}"\n', encoding="utf-8")
    (root / "f8-broken").mkdir()
    (root / "f8-broken" / "trial.toml").write_text(
        'task = "figure8"\nmode = "duct"\n[setup]\npilot = "anna"\n[[sources]]\n'
        'path = "missing.ulg"\n', encoding="utf-8")
    return root


@pytest.fixture(scope="module")
def run(lab: Path, tmp_path_factory: pytest.TempPathFactory) -> CampaignResult:
    out = tmp_path_factory.mktemp("out")
    return run_campaign(lab, CampaignOptions(
        out, ("html",), group_by=("task", "mode", "pilot"),
        compare_groups=(("figure8/duct/pilot=anna", "figure8/quad/pilot=anna"),
                        ("figure8/duct", "nope")),
        export=("tum", "parquet")))


def _out(run: CampaignResult) -> Path:
    return run.index.parent


def test_groups_csv_equals_the_trial_table(run: CampaignResult) -> None:
    out = _out(run)
    trials = pd.read_csv(out / "metrics.csv")
    groups = pd.read_csv(out / "groups.csv")
    duct = trials[(trials["mode"] == "duct") & (trials["status"] == "ok")]
    x = duct["m.tracking_rmse_xy_m"].to_numpy(float)
    assert x.size == 3
    r = groups[(groups["grouping"] == "task,mode") & (groups["group"] == "figure8/duct")
               & (groups["metric"] == "tracking_rmse_xy_m")].iloc[0]
    assert (r["n"], r["trials"], r["failed"]) == (3, 3, 1)     # the broken trial is counted
    assert r["mean"] == pytest.approx(x.mean()) and r["std"] == pytest.approx(x.std(ddof=1))
    lo, hi = sps.t.interval(0.95, 2, loc=x.mean(), scale=sps.sem(x))
    assert (r["ci95_t_low"], r["ci95_t_high"]) == (pytest.approx(lo), pytest.approx(hi))
    # tracking RMSE is the offset flown (constant x error), so the analytic mean holds too
    assert r["mean"] == pytest.approx(sum(OFFSETS) / 3, abs=1e-6)
    # the pilot grouping: ben flew one duct trial: no spread, a reason
    ben = groups[(groups["group"] == "figure8/duct/pilot=ben")
                 & (groups["metric"] == "tracking_rmse_xy_m")].iloc[0]
    assert ben["n"] == 1 and pd.isna(ben["std"]) and "n = 1" in ben["note"]
    assert run.stats is not None and run.stats.used == 6 and run.stats.skipped == 1


def test_duct_vs_quad_is_paired_by_the_pair_tags(run: CampaignResult) -> None:
    out = _out(run)
    trials = pd.read_csv(out / "metrics.csv").set_index("key")
    comp = pd.read_csv(out / "comparisons.csv")
    c = comp[(comp["why"] == "duct vs quad") & (comp["metric"] == "tracking_rmse_xy_m")].iloc[0]
    assert (c["a"], c["b"], c["test"]) == ("figure8/duct", "figure8/quad", "paired_t")
    a = [trials.loc[f"f8-duct-{i}", "m.tracking_rmse_xy_m"] for i in range(3)]
    b = [trials.loc[f"f8-quad-{i}", "m.tracking_rmse_xy_m"] for i in range(3)]
    ref = sps.ttest_rel(a, b)
    assert c["statistic"] == pytest.approx(ref.statistic) and c["p_value"] == pytest.approx(
        ref.pvalue)
    # --compare A B within the pilot grouping (anna flew pairs 0 and 1)
    c = comp[(comp["why"] == "--compare") & (comp["metric"] == "tracking_rmse_xy_m")].iloc[0]
    assert c["test"] == "paired_t" and (c["n_a"], c["n_b"]) == (2, 2)
    assert c["difference"] == pytest.approx((a[0] - b[0] + a[1] - b[1]) / 2)
    assert run.stats is not None and any("nope" in w for w in run.stats.warnings)


def _cells(line: str) -> list[str]:
    """The cells of a Markdown table row (``\\|`` is a pipe inside a cell)."""
    return re.split(r"(?<!\\)\|", line.strip().removeprefix("|").removesuffix("|"))


def test_results_md_numbers_equal_groups_csv(run: CampaignResult) -> None:
    out = _out(run)
    groups = pd.read_csv(out / "groups.csv")
    md = (out / "tables" / "results.md").read_text(encoding="utf-8")
    assert "1 failed trial left out" in md
    lines = [ln for ln in md.splitlines() if ln.startswith("| figure8/")]
    header = next(ln for ln in md.splitlines() if ln.startswith("| group |"))
    labels = [h.strip() for h in _cells(header)][1:]
    assert "xy RMSE (m)" in labels
    by_header = {f"{d.label} ({d.unit})".replace("|", "\\|"): d for d in CATALOG if d.unit}
    seen = 0
    for line in lines:
        cells = [c.strip() for c in _cells(line)]
        name = cells[0]
        for label, cell in zip(labels, cells[1:], strict=True):
            d = by_header[label]
            r = groups[(groups["group"] == name) & (groups["metric"] == d.name)].iloc[0]
            m = re.fullmatch(r"(\S+)(?: ± (\S+))? \(n = (\d+)\)", cell)
            assert m, cell
            assert m.group(1) == f"{r['mean']:{d.fmt}}" and int(m.group(3)) == r["n"]
            if m.group(2):
                assert m.group(2) == f"{r['std']:{d.fmt}}"
            else:
                assert r["n"] == 1
            seen += 1
    assert len(lines) == 4 and seen >= 8          # 2 modes x 2 pilots, several metrics


def _tex(run: CampaignResult) -> str:
    return (_out(run) / "tables" / "results.tex").read_text(encoding="utf-8")


def test_results_tex_is_structurally_sound(run: CampaignResult) -> None:
    tex = _tex(run)
    body = re.sub(r"\\[{}%$&#_]", "", tex)             # escaped specials do not count
    assert body.count("{") == body.count("}")
    assert body.count("$") % 2 == 0
    for env in ("table", "tabular"):
        assert tex.count(f"\\begin{{{env}}}") == tex.count(f"\\end{{{env}}}") == 1
    i = [tex.index(r) for r in (r"\toprule", r"\midrule", r"\bottomrule")]
    assert i == sorted(i)
    cols = re.search(r"\\begin\{tabular\}\{(l c*)\}".replace(" ", ""), tex)
    assert cols
    rows = [ln for ln in tex.splitlines() if ln.endswith(r"\\")]
    assert all(ln.count("&") == len(cols.group(1)) - 1 for ln in rows)
    assert r"mean \textbar{}pitch\textbar{}" in tex and r"\pm" in tex


def test_results_tex_compiles_with_pdflatex(run: CampaignResult, tmp_path: Path) -> None:
    exe = shutil.which("pdflatex")
    if exe is None:
        pytest.skip("pdflatex is not installed on this machine")
    doc = tmp_path / "doc.tex"
    doc.write_text("\\documentclass{article}\\usepackage{booktabs}\\begin{document}\n"
                   + _tex(run) + "\\end{document}\n", encoding="utf-8")
    done = subprocess.run([exe, "-interaction=nonstopmode", "-halt-on-error", doc.name],
                          cwd=tmp_path, capture_output=True, timeout=120, check=False)
    assert done.returncode == 0, done.stdout[-2000:]


def test_figures_are_pdf_and_svg_per_key_metric(run: CampaignResult) -> None:
    fig = _out(run) / "figures"
    for name in ("tracking_rmse_xy_m", "mean_abs_pitch_deg"):
        assert (fig / f"{name}.pdf").read_bytes().startswith(b"%PDF")
        svg = ET.parse(fig / f"{name}.svg").getroot()
        assert svg.tag.endswith("svg")
    text = (fig / "tracking_rmse_xy_m.svg").read_text(encoding="utf-8")
    assert "xy RMSE" in text or "xy" in text
    assert not (fig / "max_push_force_g.pdf").exists()      # no rig trial: no figure


def test_overlays_of_the_repeated_trials(run: CampaignResult) -> None:
    from test_campaign_overlays import assert_embedded_truetype, trial_lines

    out = _out(run)
    fig = out / "figures"
    for o in run.outcomes:          # every reported trial's worker wrote its trace
        assert (f"traces/{o.key}.npz" in o.outputs) == o.ok
        assert (out / "traces" / f"{o.key}.npz").is_file() == o.ok
    both = trial_lines(fig / "overlay-figure8-duct-vs-quad.svg")
    # 3 trials per group (the broken duct trial has no trace), one line each per panel
    assert both == {f"trials-{mode}-{panel}": 3 for mode in ("duct", "quad")
                    for panel in ("x-y", "x", "xy_error")}, both
    assert_embedded_truetype(fig / "overlay-figure8-duct-vs-quad.pdf")
    assert_embedded_truetype(fig / "tracking_rmse_xy_m.pdf")
    assert run.stats is not None
    # both groups are shown whole side by side: no figure of either alone
    assert {o.stem for o in run.stats.overlays} == {"overlay-figure8-duct-vs-quad"}
    assert not list(fig.glob("overlay-figure8-duct.*"))
    assert not [w for w in run.stats.warnings if "overlays" in w]
    html = run.index.read_text(encoding="utf-8")
    assert '<img src="figures/overlay-figure8-duct-vs-quad.svg"' in html
    assert "img-src data: &#x27;self&#x27;" in html    # the figures are files beside it
    assert 'href="figures/overlay-figure8-duct-vs-quad.pdf"' in html


def test_index_shows_groups_comparisons_and_parameters(run: CampaignResult) -> None:
    html = run.index.read_text(encoding="utf-8")
    for text in ("<h2>Groups</h2>", "<h2>Group comparisons</h2>", "<h2>Parameters</h2>",
                 "figure8/duct/pilot=anna", "paired_t",
                 "Every parameter has the same value in the 6 trials",
                 "1 failed trial left out", "groups.csv", "comparisons.csv", "nope"):
        assert text in html, text
    # the simulated ULogs log the same parameters in every trial: nothing differs
    assert run.stats is not None and run.stats.with_parameters == 6
    assert run.stats.parameters.empty


def test_exports_run_inside_the_per_trial_work(run: CampaignResult) -> None:
    import duckdb

    out = _out(run)
    ok = [o for o in run.outcomes if o.ok]
    for o in ok:
        assert f"export/{o.key}.vehicle.tum" in o.outputs
        assert (out / "export" / f"{o.key}.vehicle.tum").is_file()
    glob = (out / "export" / "**" / "*.parquet").as_posix()
    n = duckdb.sql(f"select count(distinct trial) from read_parquet('{glob}', "
                   "hive_partitioning = true) where stream like 'position%'").fetchall()
    assert n == [(6,)]


def test_cli_options(lab: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["campaign", str(lab), "--out", str(tmp_path / "o"), "--export", "tum,gif"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--export" in err and "gif" in err
    assert "Traceback" not in err
