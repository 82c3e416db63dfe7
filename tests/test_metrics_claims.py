"""The paper's claims as data and their evaluation."""

from __future__ import annotations

import math
from types import MappingProxyType

import pytest
from _metrics_synth import Pulse, synthetic_trial

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.check import Observation, evaluate_claims, observations_from_metrics
from ductam_logs.metrics.claims import ClaimKind, load_claims
from ductam_logs.metrics.summary import compute_metrics


def test_claims_file_loads_with_every_claim_of_the_issue() -> None:
    claims = load_claims()
    ids = {c.id for c in claims}
    assert len(ids) == len(claims)
    values = {(c.value, c.unit) for c in claims}
    for expected in [(0.69, "deg"), (1.86, "deg"), (6.2, "cm"), (7.5, "cm"), (1372.0, "g-f"),
                     (1367.0, "g-f"), (439.0, "g-f"), (0.37, "%"), (54.3, "deg"),
                     (-24.0, "deg"), (3.87, "kg"), (6.2, "s"), (2.0, "m"), (1.0, "deg"),
                     (21.2, "deg"), (2.4, "s"), (3.1, "s"), (30.0, "deg"), (2.14, "kg"),
                     (2.5, "s"), (-12.4, "deg"), (1.5, "s"), (34.9, "deg")]:
        assert expected in values, expected
    for c in claims:
        assert c.reason.strip(), c.id
        if c.kind is not ClaimKind.EXACT:
            lo, hi = c.tolerance.band(c.value)
            assert lo <= hi and not (math.isinf(lo) and math.isinf(hi)), c.id


def test_every_claim_metric_is_a_metric_name() -> None:
    names = set(compute_metrics(synthetic_trial(duration_s=10.0,
                                                pulse=Pulse(4, 6, 2.0))).to_json_dict())
    for c in load_claims():
        if c.kind is ClaimKind.EXACT:
            continue
        assert c.metric is not None
        if c.metric.startswith(("setup:", "derived:")):
            continue
        assert c.metric in names, (c.id, c.metric)


def test_exact_claims_reproduce_the_papers_digits() -> None:
    report = evaluate_claims([])
    exact = {r.claim.id: r for r in report.results if r.claim.kind is ClaimKind.EXACT}
    assert set(exact) == {"force.rig_difference.exact", "force.equivalent_pitch_push.exact",
                          "force.equivalent_pitch_pull.exact"}
    assert all(r.passed for r in exact.values())
    assert exact["force.equivalent_pitch_push.exact"].measured == 54.3
    assert exact["force.equivalent_pitch_pull.exact"].measured == -24.0
    assert exact["force.rig_difference.exact"].measured == 0.37
    # independent arithmetic
    assert round(math.degrees(math.atan(1372 / 987)), 1) == 54.3
    assert round(abs(1372 - 1367) / 1367 * 100, 2) == 0.37


def _obs(scenario: str, mode: str, seed: int, **values: object) -> Observation:
    return Observation(scenario, mode, MappingProxyType(dict(values, null_reasons={})),
                       seed=seed, trial=f"{scenario}-{mode}-s{seed}")


def test_reproduced_claims_pass_and_fail_on_the_band_with_an_interval() -> None:
    claim = next(c for c in load_claims() if c.id == "figure8.mean_abs_pitch.duct")
    inside = [_obs("figure8", "duct", s, mean_abs_pitch_deg=v)
              for s, v in enumerate([0.6, 0.7, 0.8])]
    (r,) = evaluate_claims(inside, [claim]).results
    assert r.passed is True and r.measured == pytest.approx(0.7) and r.runs == 3
    # 95 % t interval: mean +- t(0.975, 2) * s / sqrt(3), s = 0.1
    half = 4.302652729911275 * 0.1 / math.sqrt(3)
    assert r.interval == pytest.approx((0.7 - half, 0.7 + half))
    outside = [_obs("figure8", "duct", 0, mean_abs_pitch_deg=1.5)]
    (r,) = evaluate_claims(outside, [claim]).results
    assert r.passed is False and "outside" in r.detail


def test_unit_factor_absolute_and_bounds() -> None:
    claims = {c.id: c for c in load_claims()}
    obs = [_obs("figure8", "duct", 0, tracking_rmse_xy_m=0.062),
           _obs("door", "duct", 0, yaw_change_deg=-41.0)]
    res = {r.claim.id: r for r in evaluate_claims(
        obs, [claims["figure8.rmse_xy.duct"], claims["door.duct.yaw_change"]]).results}
    assert res["figure8.rmse_xy.duct"].measured == pytest.approx(6.2)
    assert res["figure8.rmse_xy.duct"].passed
    assert res["door.duct.yaw_change"].measured == pytest.approx(41.0)   # |yaw change|
    assert res["door.duct.yaw_change"].passed


def test_comparison_uses_per_seed_ratios() -> None:
    claim = next(c for c in load_claims() if c.id == "figure8.mean_abs_pitch.duct_below_quad")
    obs = [_obs("figure8", "duct", 0, mean_abs_pitch_deg=0.7),
           _obs("figure8", "quad", 0, mean_abs_pitch_deg=1.4),
           _obs("figure8", "duct", 1, mean_abs_pitch_deg=0.9),
           _obs("figure8", "quad", 1, mean_abs_pitch_deg=1.8)]
    (r,) = evaluate_claims(obs, [claim]).results
    assert r.passed is True and r.measured == pytest.approx(0.5) and r.runs == 2
    worse = [_obs("figure8", "duct", 0, mean_abs_pitch_deg=2.0),
             _obs("figure8", "quad", 0, mean_abs_pitch_deg=1.9)]
    (r,) = evaluate_claims(worse, [claim]).results
    assert r.passed is False


def test_missing_trials_are_not_evaluated_and_null_metrics_fail() -> None:
    claim = next(c for c in load_claims() if c.id == "cart.duct.contact_duration")
    (r,) = evaluate_claims([], [claim]).results
    assert r.passed is None
    null = Observation("cart", "duct", MappingProxyType({
        "contact_duration_s": None, "null_reasons": {"contact_duration_s": "no contact"}}),
        seed=0, trial="cart-duct-s0")
    (r,) = evaluate_claims([null], [claim]).results
    assert r.passed is False and "no contact" in r.detail


def test_rig_variants_and_the_measured_rig_difference() -> None:
    claims = [c for c in load_claims() if c.scenario == "force-rig"]
    scale = observations_from_metrics(
        {"max_push_force_g": 1372.0, "max_pull_force_g": 0.0, "equivalent_pitch_push_deg": 54.3,
         "equivalent_pitch_pull_deg": 0.0, "rigs": [{"source": "rig:Scale (g)",
                                                      "max_push_force_g": 1372.0,
                                                      "max_pull_force_g": 0.0}]},
        "force-rig", "duct", seed=0, trial="force-rig-scale-duct-s0")
    stand = observations_from_metrics(
        {"max_push_force_g": 1367.0, "max_pull_force_g": 439.0,
         "equivalent_pitch_push_deg": 54.2, "equivalent_pitch_pull_deg": -24.0,
         "rigs": [{"source": "rig:Thrust (kgf)", "max_push_force_g": 1367.0,
                   "max_pull_force_g": 439.0},
                  {"source": "onboard:/rig/wrench", "max_push_force_g": 1367.0,
                   "max_pull_force_g": 439.0}]},
        "force-rig", "duct", seed=0, trial="force-rig-stand-duct-s0")
    assert [o.variant for o in scale] == ["scale"]
    assert [o.variant for o in stand] == ["stand"]       # one rig logged twice: one observation
    res = {r.claim.id: r for r in evaluate_claims([*scale, *stand], claims).results}
    assert res["force.scale.max_push"].passed and res["force.stand.max_pull"].passed
    assert res["force.rig_difference.measured"].measured == pytest.approx(
        (1372 - 1367) / 1367 * 100)
    assert res["force.rig_difference.measured"].passed


def test_bad_claims_files_are_refused(tmp_path) -> None:
    base = ('[[claim]]\nid = "a"\nsection = "x"\nquantity = "q"\nvalue = 1.0\nunit = "s"\n'
            'reason = "r"\n')
    exact = 'kind = "exact"\nclass = "exact"\nformula = "f"\ninputs = {}\ndecimals = 1\n'
    cases = {
        "unknown.toml": base + exact + 'colour = "red"\n',
        "missing.toml": base + 'kind = "reproduced"\nclass = "predicted"\nscenario = "cart"\n',
        "kind.toml": base + 'kind = "guess"\nclass = "predicted"\n',
        "dup.toml": (base + exact) * 2,
        "broken.toml": "[[claim]\n",
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        with pytest.raises(MetricsError):
            load_claims(path)
