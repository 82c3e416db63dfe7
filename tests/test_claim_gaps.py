"""Known model gaps: a calibrated claim whose fit the simulator, flown fairly, cannot reach
(claims.toml ``model_gap``). On simulated trials its failure is reported and not blocking, its
pass is a stale record (blocking); on real trials it is an ordinary claim."""

from __future__ import annotations

import json
from pathlib import Path
from types import MappingProxyType

import pytest

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.check import Observation, evaluate_claims
from ductam_logs.metrics.claims import ClaimClass, load_claims

_CLAIM = ('[[claim]]\nid = "{id}"\nsection = "x"\nquantity = "q"\nvalue = 1.0\nunit = "s"\n'
          'reason = "r"\nkind = "reproduced"\nscenario = "cart"\nmode = "duct"\n'
          'tolerance = {{ max = 2.0 }}\nmetric = "{metric}"\nclass = "{cls}"\n{extra}')


def _file(tmp_path: Path, *entries: str) -> Path:
    path = tmp_path / "claims.toml"
    path.write_text("\n".join(entries), encoding="utf-8")
    return path


def _gap_claims(tmp_path: Path) -> Path:
    return _file(
        tmp_path,
        _CLAIM.format(id="gap", metric="contact_duration_s", cls="calibrated",
                      extra='parameter = "p"\nmodel_gap = "the fair law leans further"\n'),
        _CLAIM.format(id="plain", metric="object_displacement_m", cls="calibrated",
                      extra='parameter = "q"\n'))


def _obs(contact: float, shift: float, seed: int | None) -> Observation:
    values = {"contact_duration_s": contact, "object_displacement_m": shift, "null_reasons": {}}
    return Observation("cart", "duct", MappingProxyType(values), seed=seed, trial="t")


@pytest.mark.parametrize("extra", [
    'class = "predicted"\nmodel_gap = "x"\n',
    'class = "calibrated"\nparameter = "p"\nmodel_gap = "  "\n',
])
def test_a_gap_is_for_calibrated_claims_and_says_why(tmp_path: Path, extra: str) -> None:
    text = _CLAIM.format(id="a", metric="contact_duration_s", cls="X", extra="")
    text = text.replace('class = "X"\n', extra)
    with pytest.raises(MetricsError, match="model_gap"):
        load_claims(_file(tmp_path, text))


def test_a_known_gap_on_simulated_trials_is_reported_and_not_blocking(tmp_path: Path) -> None:
    claims = load_claims(_gap_claims(tmp_path))
    report = evaluate_claims([_obs(9.0, 1.0, 0), _obs(9.5, 1.0, 1)], claims)
    gap, plain = report.results
    assert gap.passed is False and gap.known_gap and not gap.stale_gap
    assert gap.verdict == "FAIL (known gap)" and plain.verdict == "pass"
    assert report.failed == 1 and report.known_gaps == 1 and report.blocking == 0
    assert report.by_class()[ClaimClass.CALIBRATED].failed == 1  # still counted as failed
    doc = report.to_json_dict()
    assert doc["known_gaps"] == 1 and doc["blocking"] == 0 and doc["stale_gaps"] == 0
    assert doc["claims"][0]["model_gap"] == "the fair law leans further"
    assert doc["claims"][0]["known_gap"] is True and doc["claims"][1]["known_gap"] is False
    json.dumps(doc, allow_nan=False)
    # another calibrated failure still blocks
    worse = evaluate_claims([_obs(9.0, 9.0, 0)], claims)
    assert worse.known_gaps == 1 and worse.blocking == 1


def test_a_gap_that_passes_is_a_stale_record(tmp_path: Path) -> None:
    claims = load_claims(_gap_claims(tmp_path))
    report = evaluate_claims([_obs(1.0, 1.0, 0)], claims)
    assert report.results[0].stale_gap and report.stale_gaps == 1
    assert report.failed == 0 and report.blocking == 1
    assert report.results[0].verdict == "pass (gap record stale)"


def test_on_real_trials_a_gap_claim_is_an_ordinary_claim(tmp_path: Path) -> None:
    claims = load_claims(_gap_claims(tmp_path))
    real = evaluate_claims([_obs(9.0, 1.0, None)], claims)
    assert real.results[0].passed is False and not real.results[0].known_gap
    assert real.blocking == 1 and real.known_gaps == 0
    assert evaluate_claims([_obs(1.0, 1.0, None)], claims).blocking == 0
    # mixed: a real trial among simulated ones makes the gap not apply
    mixed = evaluate_claims([_obs(9.0, 1.0, 0), _obs(9.0, 1.0, None)], claims)
    assert mixed.blocking == 1


def test_the_check_table_names_the_gaps(tmp_path: Path) -> None:
    from ductam_logs.cli.check_cmd import _table

    claims = load_claims(_gap_claims(tmp_path))
    text = _table(evaluate_claims([_obs(9.0, 1.0, 0)], claims))
    assert "1 passed, 1 failed (1 known model gaps)" in text
    assert "known model gaps: 1 of the failures" in text and "(gap; claims.toml" in text
    assert "gap: mean of 1 run(s) outside" in text and "known model gap: the fair law" in text
    stale = _table(evaluate_claims([_obs(1.0, 1.0, 0)], claims))
    assert "stale gap records: gap passed" in stale


def test_the_packaged_gaps_and_their_verdict_on_a_page() -> None:
    from ductam_logs.metrics.claims import load_claims as packaged
    from ductam_logs.reports.metrics_bridge import claim_rows_from_results

    gaps = [c for c in packaged() if c.model_gap is not None]
    # the two quad-mode pitches the fair feed-forward cannot reach (docs/sim_calibration.md)
    assert {c.id for c in gaps} == {"drawer.quad.pitch", "crate.quad.pitch"}
    assert all(c.claim_class is ClaimClass.CALIBRATED for c in gaps)
    c = gaps[0]
    obs = [Observation(str(c.scenario), str(c.mode),
                       MappingProxyType({str(c.metric): 1e6, "null_reasons": {}}), seed=0,
                       variant=c.variant)]
    (result,) = evaluate_claims(obs, [c]).results
    (row,) = claim_rows_from_results([result])
    assert row.verdict == "known gap" and "known model gap" in row.note
