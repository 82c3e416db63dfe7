"""Claim classes (what a pass means), bands from stated uncertainties, the per-class counts of
the check, and the check's exit code and headline."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import MappingProxyType

import pytest

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.check import Observation, evaluate_claims
from ductam_logs.metrics.claims import ClaimClass, ClaimKind, Tolerance, load_claims

_BASE = ('[[claim]]\nid = "a"\nsection = "x"\nquantity = "q"\nvalue = 1.0\nunit = "s"\n'
         'reason = "r"\n')
_REPRODUCED = 'kind = "reproduced"\nscenario = "cart"\nmode = "duct"\ntolerance = { max = 2.0 }\n'


def _obs(scenario: str, mode: str, seed: int, **values: object) -> Observation:
    return Observation(scenario, mode, MappingProxyType(dict(values, null_reasons={})),
                       seed=seed, trial=f"{scenario}-{mode}-s{seed}")


def test_every_claim_has_a_class_and_calibrated_ones_name_their_parameter() -> None:
    claims = load_claims()
    for c in claims:
        assert isinstance(c.claim_class, ClaimClass), c.id
        assert (c.claim_class is ClaimClass.CALIBRATED) == bool(c.parameter), c.id
        assert (c.claim_class is ClaimClass.EXACT) == (c.kind is ClaimKind.EXACT), c.id
        assert (c.claim_class is ClaimClass.SETUP) == str(c.metric).startswith("setup:"), c.id
    by = {cls: {c.id for c in claims if c.claim_class is cls} for cls in ClaimClass}
    # the audit of issue 9: the paper's arithmetic, the echoed inputs, the fitted numbers
    assert by[ClaimClass.EXACT] == {"force.rig_difference.exact",
                                    "force.equivalent_pitch_push.exact",
                                    "force.equivalent_pitch_pull.exact"}
    assert by[ClaimClass.SETUP] == {"cart.payload", "drawer.payload"}
    for fitted in ("force.stand.max_push", "force.stand.max_pull", "force.scale.max_push",
                   "force.rig_difference.measured", "figure8.mean_abs_pitch.duct",
                   "figure8.rmse_xy.duct"):
        assert fitted in by[ClaimClass.CALIBRATED], fitted
    # fitted on duct mode only: the quad-mode figure-8 is out of sample
    assert {"figure8.mean_abs_pitch.quad", "figure8.rmse_xy.quad",
            "figure8.rmse_xy.comparable"} <= by[ClaimClass.PREDICTED]


def test_numeric_bands_come_from_stated_uncertainties() -> None:
    for c in load_claims():
        t = c.tolerance
        assert t.abs is None and t.rel is None, f"{c.id}: a fixed band, not an uncertainty"
        if c.claim_class in (ClaimClass.PREDICTED, ClaimClass.SETUP):
            assert t.paper is not None and t.paper > 0, c.id
        if t.sigma is not None:
            lo, hi = t.band(c.value)
            assert hi - c.value == pytest.approx(2.0 * math.hypot(t.paper or 0, t.model or 0))
            assert c.value - lo == pytest.approx(hi - c.value)
        elif c.kind is not ClaimKind.EXACT:
            assert c.claim_class in (ClaimClass.QUALITATIVE, ClaimClass.CALIBRATED), c.id
            assert t.min is not None or t.max is not None, c.id


def test_band_arithmetic() -> None:
    t = Tolerance(paper=0.3, model=0.4)
    assert t.sigma == pytest.approx(0.5)
    assert t.band(10.0) == pytest.approx((9.0, 11.0))
    assert Tolerance(paper=0.3, model=0.4, k=3.0).band(0.0) == pytest.approx((-1.5, 1.5))
    assert "hypot" in t.describe(10.0)


def test_the_fixed_bands_of_the_audit_are_gone() -> None:
    claims = {c.id: c for c in load_claims()}
    # a [0, 3] % rig difference accepted any agreement; now the instruments' accuracy
    lo, hi = claims["force.rig_difference.measured"].tolerance.band(0.37)
    assert hi < 1.5
    # "comparable": the paper's ratio within its own scatter (equal RMSEs only just)
    lo, hi = claims["figure8.rmse_xy.comparable"].tolerance.band(0.827)
    assert lo > 0.55 and hi < 1.1
    # the idle-duct drawer pull fails: reversed fans must spin
    pull = claims["drawer.duct.pulls"]
    (r,) = evaluate_claims([_obs("drawer", "duct", 0, duct_rpm_contact_mean=0.0)],
                           [pull]).results
    assert r.passed is False
    # signed pitch: the quad leans into the cart (+) and back from the drawer (-)
    assert claims["cart.quad.pitch"].metric == "max_pitch_deg"
    assert claims["drawer.quad.pitch"].metric == "min_pitch_deg"


@pytest.mark.parametrize("text", [
    _BASE + _REPRODUCED + 'metric = "contact_duration_s"\n',                      # no class
    _BASE + _REPRODUCED + 'metric = "contact_duration_s"\nclass = "guess"\n',
    _BASE + _REPRODUCED + 'metric = "contact_duration_s"\nclass = "calibrated"\n',  # no param
    _BASE + _REPRODUCED + 'metric = "contact_duration_s"\nclass = "predicted"\n'
                          'parameter = "x"\n',                                   # param, not fit
    _BASE + _REPRODUCED + 'metric = "contact_duration_s"\nclass = "exact"\n',
    _BASE + _REPRODUCED + 'metric = "setup:payload_kg"\nclass = "predicted"\n',
    _BASE + _REPRODUCED + 'metric = "contact_duration_s"\nclass = "setup"\n',
    _BASE + _REPRODUCED.replace("max = 2.0", "sigma = 2.0") + 'metric = "contact_duration_s"\n'
                                                              'class = "predicted"\n',
])
def test_bad_classes_are_refused(tmp_path: Path, text: str) -> None:
    path = tmp_path / "claims.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MetricsError):
        load_claims(path)


_M = ("contact_duration_s", "object_displacement_m", "time_to_contact_s")


def _cart(a: float, b: float, c: float) -> Observation:
    return _obs("cart", "duct", 0, contact_duration_s=a, object_displacement_m=b,
                time_to_contact_s=c)


def _claims_file(tmp_path: Path) -> Path:
    rows = []
    for i, cls in enumerate(("predicted", "qualitative", "calibrated")):
        rows.append(f'[[claim]]\nid = "c{i}"\nsection = "x"\nquantity = "q"\nvalue = 1.0\n'
                    f'unit = "s"\nreason = "r"\n{_REPRODUCED}metric = "{_M[i]}"\nclass = "{cls}"\n'
                    + ('parameter = "p"\n' if cls == "calibrated" else ""))
    path = tmp_path / "claims.toml"
    path.write_text("\n".join(rows), encoding="utf-8")
    return path


def test_per_class_counts_and_the_headline(tmp_path: Path) -> None:
    claims = load_claims(_claims_file(tmp_path))
    obs = [_cart(1.0, 5.0, 1.0)]   # c1 (qualitative) fails
    report = evaluate_claims(obs, claims)
    counts = report.by_class()
    assert (counts[ClaimClass.PREDICTED].passed, counts[ClaimClass.PREDICTED].failed) == (1, 0)
    assert counts[ClaimClass.QUALITATIVE].failed == 1
    assert counts[ClaimClass.CALIBRATED].passed == 1
    # a calibrated pass is not a reproduction
    assert report.reproduced == 1 and report.out_of_sample == 2
    doc = report.to_json_dict()
    assert doc["classes"]["calibrated"] == {"passed": 1, "failed": 0, "not_evaluated": 0}
    assert doc["classes"]["exact"] == {"passed": 0, "failed": 0, "not_evaluated": 0}
    assert [c["class"] for c in doc["claims"]] == ["predicted", "qualitative", "calibrated"]
    assert doc["claims"][2]["parameter"] == "p"
    json.dumps(doc, allow_nan=False)


def test_check_table_groups_by_class_with_the_honest_headline(tmp_path: Path) -> None:
    from ductam_logs.cli.check_cmd import _table

    claims = load_claims(_claims_file(tmp_path))
    ok = evaluate_claims([_cart(1.0, 1.0, 1.0)], claims)
    text = _table(ok)
    assert text.index("# predicted") < text.index("# qualitative") < text.index("# calibrated")
    assert "reproduced: 2 of 2 predicted and qualitative claims" in text
    assert "\n  c2: p" in text   # a calibrated claim names its parameter
    bad = evaluate_claims([_cart(9.0, 1.0, 1.0)], claims)
    assert "reproduced: 1 of 2" in _table(bad) and bad.failed == 1
