"""Campaigns: discovery, parallel processing, failure isolation, incremental runs, outputs, Dask."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest
import report_trials as rt

import ductam_logs
from ductam_logs.campaign import (
    STATE_FILE,
    CampaignOptions,
    CampaignResult,
    discover,
    input_hash,
    run_campaign,
)
from ductam_logs.cli.main import main
from ductam_logs.errors import UsageError
from ductam_logs.metrics.summary import compute_metrics
from ductam_logs.model.trial import Mode

BAD_MANIFEST = 'name = "broken"\n[[sources]]\npath = "missing.ulg"\n'


@pytest.fixture(scope="module")
def campaign_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three good trials (figure-8 duct and quad, a rig), a broken one and a bare log."""
    root = tmp_path_factory.mktemp("lab")
    rt.write_trial_dir(rt.figure8(Mode.DUCT), root / "day1" / "f8-duct")
    rt.write_trial_dir(rt.figure8(Mode.QUAD, offset_m=0.075, pitch_amp_rad=0.05),
                       root / "day1" / "f8-quad")
    rt.write_trial_dir(rt.rig(), root / "day2" / "rig", formats=("ulog", "csv"))
    (root / "day2" / "broken").mkdir(parents=True)
    (root / "day2" / "broken" / "trial.toml").write_text(BAD_MANIFEST, encoding="utf-8")
    bare = rt.write_trial_dir(rt.cart(), root / "tmp-cart")
    (root / "loose").mkdir()
    (bare / "flight.ulg").rename(root / "loose" / "cart.ulg")
    (root / "notes.txt").write_text("not a log", encoding="utf-8")
    import shutil

    shutil.rmtree(bare)
    return root


def test_discover_finds_manifests_and_bare_logs(campaign_root: Path) -> None:
    found = discover(campaign_root)
    keys = [t.key for t in found]
    assert keys == ["day1-f8-duct", "day1-f8-quad", "day2-broken", "day2-rig", "loose-cart.ulg"]
    rig = next(t for t in found if t.key == "day2-rig")
    assert {p.name for p in rig.files} >= {"trial.toml", "flight.ulg", "rig_force.csv"}
    with pytest.raises(UsageError):
        discover(campaign_root / "nope")


def test_parallel_campaign_isolates_failures_and_writes_all_outputs(
        campaign_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run_campaign(campaign_root, CampaignOptions(out, ("html", "rerun"), jobs=2))
    by_key = {o.key: o for o in result.outcomes}
    assert len(by_key) == 5 and result.redone == 5 and result.reused == 0
    broken = by_key["day2-broken"]
    assert not broken.ok and "missing.ulg" in broken.error and "does not exist" in broken.error
    assert all(o.ok for k, o in by_key.items() if k != "day2-broken")
    assert result.errors == 1
    for key in ("day1-f8-duct", "day2-rig", "loose-cart.ulg"):
        assert (out / f"{key}.html").is_file() and (out / f"{key}.rrd").is_file()
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*.tmp"))
    # the comparison of the figure-8 pair
    assert [p.name for p in result.comparisons] == ["compare-day1-f8-duct-vs-day1-f8-quad.html"]
    # index: every trial, links, the error text, sortable
    index = result.index.read_text(encoding="utf-8")
    for key in by_key:
        assert key in index
    assert 'href="day1-f8-duct.html"' in index and 'href="day1-f8-duct.rrd"' in index
    assert "missing.ulg" in index and 'class="sortable"' in index and "Paper check" in index
    assert not re.search(r'(src|href)="(https?:)?//', index)
    assert 'href="index.html"' in (out / "day2-rig.html").read_text(encoding="utf-8")
    # CSV and Parquet agree with each other and with the metrics computed independently
    csv = pd.read_csv(result.csv)
    parquet = pd.read_parquet(result.parquet)
    assert list(csv["key"]) == list(parquet["key"]) == sorted(by_key)
    direct = compute_metrics(ductam_logs.load(campaign_root / "day1" / "f8-duct"))
    want = direct.to_json_dict()["mean_abs_pitch_deg"]
    got = parquet.set_index("key").loc["day1-f8-duct", "m.mean_abs_pitch_deg"]
    assert got == pytest.approx(want, rel=1e-9)
    assert csv.set_index("key").loc["day2-broken", "status"] == "error"
    assert parquet.set_index("key").loc["day2-rig", "m.max_push_force_g"] == pytest.approx(
        1367, abs=1)
    check = json.loads((out / "check.json").read_text(encoding="utf-8"))
    assert check["passed"] + check["failed"] + check["not_evaluated"] == len(check["claims"])


@pytest.fixture(scope="module")
def html_run(campaign_root: Path, tmp_path_factory: pytest.TempPathFactory
             ) -> tuple[CampaignOptions, CampaignResult, pd.DataFrame]:
    """The campaign of ``campaign_root`` in this process, HTML only, no comparison; with its
    Parquet table read at once. Its output directory is test_second_run's to change (the
    later runs there rewrite the table); the LocalCluster test compares with the table read
    here, so each campaign is run once."""
    opts = CampaignOptions(tmp_path_factory.mktemp("html-run") / "out", ("html",), jobs=1,
                           compare=False)
    first = run_campaign(campaign_root, opts)
    return opts, first, pd.read_parquet(first.parquet)


def test_second_run_redoes_only_changed_trials(
        campaign_root: Path,
        html_run: tuple[CampaignOptions, CampaignResult, pd.DataFrame]) -> None:
    opts, first, _ = html_run
    out = opts.out_dir
    assert first.redone == 5
    before = (out / "day1-f8-duct.html").stat().st_mtime_ns
    second = run_campaign(campaign_root, opts)
    assert second.redone == 1 and second.reused == 4    # only the broken trial is retried
    assert (out / "day1-f8-duct.html").stat().st_mtime_ns == before
    assert {o.key for o in second.outcomes if o.cached} == {
        "day1-f8-duct", "day1-f8-quad", "day2-rig", "loose-cart.ulg"}
    manifest = campaign_root / "day1" / "f8-quad" / "trial.toml"
    old = manifest.read_text(encoding="utf-8")
    try:
        manifest.write_text(old + "\n# edited\n", encoding="utf-8")
        third = run_campaign(campaign_root, opts)
        redone = {o.key for o in third.outcomes if not o.cached}
        assert redone == {"day1-f8-quad", "day2-broken"}
        # a deleted report is redone too
        (out / "day2-rig.html").unlink()
        fourth = run_campaign(campaign_root, opts)
        assert {o.key for o in fourth.outcomes if not o.cached} == {"day2-rig", "day2-broken"}
    finally:
        manifest.write_text(old, encoding="utf-8")
    state = json.loads((out / STATE_FILE).read_text(encoding="utf-8"))
    assert set(state["trials"]) == {o.key for o in first.outcomes}


def test_hash_changes_with_formats_and_content(campaign_root: Path) -> None:
    trial = next(t for t in discover(campaign_root) if t.key == "day1-f8-duct")
    assert input_hash(trial, ("html",)) == input_hash(trial, ("html",))
    assert input_hash(trial, ("html",)) != input_hash(trial, ("html", "rerun"))


def test_campaign_command_exit_codes(campaign_root: Path, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    code = main(["campaign", str(campaign_root), "--out", str(out), "--format", "html",
                 "--jobs", "2", "--no-compare"])
    captured = capsys.readouterr()
    assert code == 2                                     # the broken trial is bad input
    assert "error: " in captured.err and "missing.ulg" in captured.err
    assert re.search(r"\[5/5\] \S+ ", captured.err)     # plain progress lines (not a TTY)
    assert "index: " in captured.out
    assert main(["campaign", str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert main(["campaign", str(campaign_root), "--out", str(out), "--jobs", "0"]) == 2
    assert main(["--quiet", "campaign", str(campaign_root), "--out", str(out),
                 "--format", "html", "--no-compare"]) == 2
    assert "[" not in capsys.readouterr().err.split("error:")[0]


@pytest.mark.slow
def test_demo_on_the_figure8_pair(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  simulations_cached: None) -> None:
    """The demo end to end on two simulated experiments (slow: runs the simulator; the
    session's cached runs when they are there)."""
    code = main(["demo", "--out", str(tmp_path / "demo"), "--scenarios", "figure8",
                 "--format", "html,rerun", "--jobs", "2"])
    out = capsys.readouterr().out
    assert code in (0, 1)                                # 1: a claim did not reproduce
    reports = tmp_path / "demo" / "reports"
    assert (reports / "index.html").is_file() and "open: " in out and "paper check:" in out
    assert {p.name for p in reports.glob("*.rrd")} == {"figure8-duct-s0.rrd",
                                                        "figure8-quad-s0.rrd"}
    check = json.loads((reports / "check.json").read_text(encoding="utf-8"))
    ids = {c["id"]: c for c in check["claims"]}
    assert ids["figure8.mean_abs_pitch.duct"]["measured"] is not None
    assert (code == 0) == (check["blocking"] == 0)      # known model gaps do not block
    assert main(["demo", "--out", str(tmp_path / "x"), "--scenarios", "nope"]) == 2
    foreign = tmp_path / "mine" / "trials"
    foreign.mkdir(parents=True)
    (foreign / "keep.txt").write_text("user data", encoding="utf-8")
    assert main(["demo", "--out", str(tmp_path / "mine"), "--scenarios", "figure8"]) == 2
    assert (foreign / "keep.txt").is_file()              # never deletes what it did not write


@pytest.mark.slow
def test_a_known_model_gap_is_counted_apart_in_the_index_and_tables(tmp_path: Path) -> None:
    """The drawer pulled in quad mode fails its pitch claim as claims.toml's ``model_gap``
    records: the index row says ``+1 known gap`` beside pass/fail, the summary counts it, the
    metric tables carry it, and it is not counted as failed."""
    from sim_cache import simulate_cached

    from ductam_logs.sim import writers

    root = tmp_path / "lab"
    writers.write_trial(simulate_cached("drawer", "quad", seed=0), root / "drawer-quad")
    result = run_campaign(root, CampaignOptions(tmp_path / "out", ("html",), jobs=1))
    (o,) = result.outcomes
    assert o.ok and o.known_gaps == 1 and o.failed == 0
    index = result.index.read_text(encoding="utf-8")
    row = next(r for r in index.split("<tr>") if 'href="drawer-quad.html"' in r)
    assert f'{o.passed}/0<br><span class="na nowrap"' in row and "+1 known gap</span>" in row
    summary = index[index.index('id="summary"'):].split("</table>")[0]
    assert ">known model gaps</th>" in summary and summary.count("<td") == 6
    assert re.findall(r'<td class="num">(\d+)</td>', summary)[-1] == "1"
    csv = pd.read_csv(result.csv)
    assert csv["claims_known_gaps"].tolist() == [1] and csv["claims_failed"].tolist() == [0]
    # a state written before the count existed is not reused with a count of 0: redone
    state_path = tmp_path / "out" / STATE_FILE
    state = json.loads(state_path.read_text(encoding="utf-8"))
    del state["trials"]["drawer-quad"]["known_gaps"]
    state_path.write_text(json.dumps(state), encoding="utf-8")
    again = run_campaign(root, CampaignOptions(tmp_path / "out", ("html",), jobs=1))
    assert again.redone == 1 and again.outcomes[0].known_gaps == 1


# Last in the module: a Dask client leaves a thread behind in this process (distributed's
# offload thread), and with more than one thread the campaign's pool starts its workers with
# `spawn` (campaign._pool_context), each importing everything again, instead of `fork`: the
# tests above with `--jobs 2` would pay that start-up for nothing.
def test_dask_local_cluster_gives_the_same_outcomes(
        campaign_root: Path, tmp_path: Path,
        html_run: tuple[CampaignOptions, CampaignResult, pd.DataFrame]) -> None:
    distributed = pytest.importorskip("distributed", reason="dask.distributed not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        result = run_campaign(campaign_root, CampaignOptions(
            tmp_path / "dask", ("html",), scheduler=cluster.scheduler_address, compare=False))
    # the same campaign in this process (jobs=1, the default): html_run's first run
    _, local, local_table = html_run
    assert [(o.key, o.ok) for o in result.outcomes] == [(o.key, o.ok) for o in local.outcomes]
    a = pd.read_parquet(result.parquet).drop(columns=["path"])
    b = local_table.drop(columns=["path"])
    pd.testing.assert_frame_equal(a, b)
