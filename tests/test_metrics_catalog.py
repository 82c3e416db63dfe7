"""The metric catalog as the one contract above the metrics layer: the JSON it generates, the
rows, columns and CLI lines made from it, the claims validated against it, docs/metrics.md kept
in step with it, and ``compute_metrics`` handing back the aligned trial."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import report_trials as rt
from _metrics_synth import Pulse, synthetic_trial

import ductam_logs.reports.metrics_bridge as bridge
from ductam_logs.campaign import CampaignOptions, run_campaign
from ductam_logs.cli.main import main
from ductam_logs.errors import MetricsError
from ductam_logs.metrics import catalog
from ductam_logs.metrics.alignment import align_trial
from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.catalog import CATALOG, Kind, View
from ductam_logs.metrics.claims import load_claims
from ductam_logs.metrics.summary import compute_metrics
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Mode
from ductam_logs.reports.index import metric_table

DOCS = Path(__file__).resolve().parents[1] / "docs" / "metrics.md"


@pytest.fixture(scope="module")
def contact_metrics():  # type: ignore[no-untyped-def]
    """A figure-8 with a 4 s push and the mocap's clock 0.8 s off."""
    return compute_metrics(synthetic_trial(duration_s=20.0, pulse=Pulse(8.0, 12.0, -3.0),
                                           mocap_offset_s=0.8))


def test_json_is_the_catalog_in_order_with_schema_and_reasons(contact_metrics) -> None:  # type: ignore[no-untyped-def]
    d = contact_metrics.to_json_dict()
    assert list(d) == ["schema", *[m.name for m in CATALOG], "null_reasons", "vehicle",
                       "provenance"]
    assert d["schema"] == catalog.SCHEMA == "ductam-metrics/2"
    # every null of a result that does not apply carries its reason; non-null have none
    for m in CATALOG:
        if isinstance(m.get(contact_metrics), NotApplicable):
            assert d[m.name] is None and d["null_reasons"][m.name], m.name
        else:
            assert m.name not in d["null_reasons"], m.name
    # values are the typed results' (read independently of the catalog's getters)
    tk = contact_metrics.tracking
    assert not isinstance(tk, NotApplicable)
    assert d["tracking_rmse_xy_m"] == pytest.approx(tk.xy.rmse_m, rel=1e-12)
    assert d["tracking_samples"] == tk.samples and isinstance(d["tracking_samples"], int)
    assert d["contact_duration_s"] == pytest.approx(contact_metrics.outcomes.contact_duration_s)
    json.dumps(d, allow_nan=False)


def test_a_missing_group_makes_each_of_its_metrics_null_with_the_groups_reason() -> None:
    trial = synthetic_trial(duration_s=12.0)
    bare = trial.with_streams(tuple(s for s in trial.streams if s.kind is not StreamKind.RPM))
    m = compute_metrics(bare)
    assert isinstance(m.rpm, NotApplicable)
    d = m.to_json_dict()
    rpm_names = [x.name for x in CATALOG if x.group is catalog.Group.RPM]
    assert len(rpm_names) == 7
    for name in rpm_names:
        assert d[name] is None and d["null_reasons"][name] == m.rpm.reason


def test_catalog_entries_are_complete_and_unique() -> None:
    names = [m.name for m in CATALOG]
    assert len(names) == len(set(names))
    for m in CATALOG:
        assert m.label and m.description and m.computed, m.name
        if m.kind is Kind.NUMBER:
            assert m.unit, f"{m.name}: a number needs a unit"
        # the unit the name states agrees with the catalog's (the names stay readable)
        suffix = {"_m": "m", "_s": "s", "_deg": "deg", "_g": "g-f", "_n": "N"}
        for end, unit in suffix.items():
            if m.kind is Kind.NUMBER and m.name.endswith(end):
                assert m.unit == unit, m.name
    assert catalog.metric("duct_rpm_contact_mean").unit == "rpm"
    with pytest.raises(MetricsError, match="tracking_rmse_xy_m"):
        catalog.metric("tracking_rmse_xy")


def test_lookups_through_the_catalog(contact_metrics) -> None:  # type: ignore[no-untyped-def]
    d = contact_metrics.to_json_dict()
    assert catalog.number(d, "tracking_samples") == float(d["tracking_samples"])
    na = catalog.number(d, "object_displacement_m")
    assert isinstance(na, NotApplicable) and na.reason == d["null_reasons"]["object_displacement_m"]
    with pytest.raises(MetricsError, match="not a numeric metric"):
        catalog.number(d, "duct_sign")
    with pytest.raises(MetricsError, match="not a scalar"):
        catalog.scalar(d, "contacts")


def test_table_columns_are_fixed_whatever_the_trial_holds(contact_metrics) -> None:  # type: ignore[no-untyped-def]
    with_contacts = catalog.table_row(contact_metrics.to_json_dict())
    quiet = synthetic_trial(duration_s=12.0)
    free = catalog.table_row(compute_metrics(quiet).to_json_dict())
    bare = compute_metrics(quiet.with_streams(tuple(s for s in quiet.streams
                                                    if s.kind is not StreamKind.RPM)))
    assert isinstance(bare.contacts, NotApplicable)
    without = catalog.table_row(bare.to_json_dict())
    assert list(with_contacts) == list(free) == list(without)
    assert with_contacts["contacts.count"] == 1.0 and free["contacts.count"] == 0.0
    assert without["contacts.count"] is None
    assert "alignment" not in with_contacts and "notes" not in with_contacts
    assert [c for c in with_contacts if not c.endswith(".count")] == [
        m.name for m in catalog.scalars()]


def test_rows_carry_the_catalogs_units_labels_and_groups(contact_metrics) -> None:  # type: ignore[no-untyped-def]
    rows = {r.name: r for r in bridge.metric_rows(contact_metrics.to_json_dict())}
    assert list(rows) == [m.name for m in catalog.scalars()]
    assert rows["duct_rpm_contact_mean"].unit == "rpm"        # was "" (suffix rule missed it)
    assert rows["tracking_rmse_xy_m"].label == "xy RMSE"
    assert rows["max_push_force_g"].group == "force rig"
    assert rows["object"].value is None and rows["object"].note


def test_claims_are_validated_against_the_catalog(tmp_path: Path) -> None:
    claims = load_claims()
    for c in claims:
        if c.metric and ":" not in c.metric:
            assert catalog.metric(c.metric).kind in (Kind.NUMBER, Kind.COUNT), c.id
    good = ('[[claim]]\nid = "x.one"\nsection = "IV-B"\nquantity = "q"\nvalue = 1.0\nunit = "deg"\n'
            'scenario = "figure8"\nmode = "duct"\nkind = "reproduced"\nclass = "predicted"\n'
            'metric = "{m}"\n'
            'tolerance = {{ abs = 1 }}\nreason = "r"\n')
    path = tmp_path / "claims.toml"
    path.write_text(good.format(m="mean_abs_pitch_deg"), encoding="utf-8")
    assert load_claims(path)[0].metric == "mean_abs_pitch_deg"
    path.write_text(good.format(m="mean_abs_pitch"), encoding="utf-8")
    with pytest.raises(MetricsError, match=r"claim 'x\.one': unknown metric 'mean_abs_pitch'"):
        load_claims(path)
    path.write_text(good.format(m="contacts"), encoding="utf-8")
    with pytest.raises(MetricsError, match=r"claim 'x\.one': records metric"):
        load_claims(path)


def test_docs_list_the_catalog() -> None:
    text = DOCS.read_text(encoding="utf-8")
    found = re.search(r"<!-- catalog:begin -->\n(.*?)<!-- catalog:end -->", text, re.S)
    assert found, "docs/metrics.md lost its catalog markers"
    assert found.group(1) == catalog.markdown(), (
        "docs/metrics.md is out of date: paste ductam_logs.metrics.catalog.markdown() "
        "between its catalog markers")


def test_cli_shows_the_catalogs_cli_view(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    d = rt.write_trial_dir(rt.figure8(Mode.DUCT), tmp_path / "f8")
    assert main(["metrics", str(d), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert next(iter(doc)) == "schema" and doc["schema"] == "ductam-metrics/2"
    assert main(["metrics", str(d)]) == 0
    lines = capsys.readouterr().out.splitlines()
    shown = [m.label for m in catalog.viewed(View.CLI)]
    labelled = [ln[2:26].strip() for ln in lines if ln.startswith("  ") and ln[2:26].strip()
                in shown]
    assert labelled == shown
    rmse = doc["trials"][0]["metrics"]["tracking_rmse_xy_m"]
    assert f"  {'xy RMSE':24s} {rmse:.4f} m" in lines


def test_compute_metrics_returns_the_aligned_trial() -> None:
    trial = synthetic_trial(duration_s=25.0, mocap_offset_s=1.9)
    m = compute_metrics(trial)
    by_hand = align_trial(trial)
    state = m.alignment.for_source("mocap")
    assert state is not None and state.applied
    moved = m.aligned.find(StreamKind.POSITION, "vehicle", "mocap")[0]
    want = by_hand.trial.find(StreamKind.POSITION, "vehicle", "mocap")[0]
    assert moved.clock.offset_s == pytest.approx(want.clock.offset_s, abs=1e-12)
    assert moved.clock.offset_s == pytest.approx(1.9, abs=0.005)
    assert moved.data["t"].to_numpy() == pytest.approx(want.data["t"].to_numpy())
    # the report shows the trial the metrics were computed on
    assert bridge.assemble(trial).trial.find(StreamKind.POSITION, "vehicle", "mocap")[0] \
        .clock.offset_s == pytest.approx(moved.clock.offset_s)


def test_campaign_comparison_reuses_each_trials_metrics(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    root = tmp_path / "lab"
    rt.write_trial_dir(rt.figure8(Mode.DUCT, name="f8-duct"), root / "f8-duct")
    rt.write_trial_dir(rt.figure8(Mode.QUAD, name="f8-quad", offset_m=0.075), root / "f8-quad")
    measured: list[str] = []
    real = bridge.compute_metrics

    def counting(trial, *args, **kwargs):  # type: ignore[no-untyped-def]
        measured.append(trial.meta.name)
        return real(trial, *args, **kwargs)

    monkeypatch.setattr(bridge, "compute_metrics", counting)
    result = run_campaign(root, CampaignOptions(tmp_path / "out", formats=("html",)))
    assert len(measured) == len(set(measured)) == 2        # once each, page included
    assert [p.name for p in result.comparisons] == ["compare-f8-duct-vs-f8-quad.html"]
    page = result.comparisons[0].read_text(encoding="utf-8")
    assert 'href="f8-duct.html"' in page and 'href="f8-quad.html"' in page
    table = metric_table(result.outcomes)
    assert "m.contacts.count" in table.columns and "m.contacts" not in table.columns
