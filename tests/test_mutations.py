"""Mutation tests of the paper check: break the model or the metrics on purpose and assert
WHICH claims fail (a mutation no claim catches is a missing claim).

Cheap by construction: one seed, only the scenarios a mutation needs, the rigs' runs cut to the
part the claims read (the thrust stand to 13 s: its pull peaks at 12 s; the scale to 6.5 s).
The unmutated runs are the paper check itself (CI runs ``ductam-report check``).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("ductam_logs.sim", reason="the simulator is not available")

from ductam_logs.experiments import Experiment, ExperimentResult, observations, run_experiment
from ductam_logs.metrics.check import evaluate_claims
from ductam_logs.sim.params import DEFAULT_PARAMS

_ACT = DEFAULT_PARAMS.actuators
_STAND = ("force-rig", "stand", "force-rig", 13.0)
_SCALE = ("force-rig", "scale", "force-rig-scale", 6.5)

_Rig = tuple[str, str, str, float]
#: mutation -> (overrides, rigs it runs on)
MUTATIONS: dict[str, tuple[tuple[tuple[str, Any], ...], tuple[_Rig, ...]]] = {
    "duct thrust coefficient halved": (
        (("actuators.duct_push_k_n_per_rpm2", _ACT.duct_push_k_n_per_rpm2 / 2),
         ("actuators.duct_pull_k_n_per_rpm2", _ACT.duct_pull_k_n_per_rpm2 / 2)), (_STAND,)),
    "duct force zeroed in the controller": (
        (("controller.duct_gain_push", 0.0), ("controller.duct_gain_pull", 0.0)),
        (_STAND, _SCALE)),
    "vehicle mass doubled": ((("body.mass_kg", 2 * DEFAULT_PARAMS.body.mass_kg),), (_STAND,)),
}
_STAND_FAILS = {"force.stand.max_push", "force.stand.max_pull",
                "force.equivalent_pitch_pull.measured"}
EXPECTED = {
    # the rigs read through the duct path: half the force, half the readings
    "duct thrust coefficient halved": _STAND_FAILS,
    # the rig tests ask the flight controller for a force: a dead duct mixer reads nothing
    "duct force zeroed in the controller": _STAND_FAILS | {
        "force.scale.max_push", "force.equivalent_pitch_push.measured",
        "force.rig_difference.measured"},
    # the controller turns the force setpoint into a_duct = F / m with the doubled mass while
    # K_duct = m / F_max stays the configured vehicle's: half the command
    "vehicle mass doubled": _STAND_FAILS,
}


def _failing(results: list[ExperimentResult]) -> set[str]:
    assert all(r.ok for r in results), [r.error for r in results]
    report = evaluate_claims(list(observations(results)))
    return {r.claim.id for r in report.results if r.passed is False}


@pytest.fixture(scope="module")
def rig_results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[ExperimentResult]]:
    jobs: list[tuple[str, Experiment, str]] = []
    for name, (overrides, rigs) in MUTATIONS.items():
        for scenario, variant, sim, duration in rigs:
            exp = Experiment(scenario, "duct", variant=variant, sim_scenario=sim,
                             overrides=(*overrides, ("duration_s", duration)))
            jobs.append((name, exp, str(tmp_path_factory.mktemp("mut"))))
    with ProcessPoolExecutor(max_workers=2) as pool:
        done = list(pool.map(run_experiment, [j[1] for j in jobs], [0] * len(jobs),
                             [j[2] for j in jobs]))
    out: dict[str, list[ExperimentResult]] = {name: [] for name in MUTATIONS}
    for (name, _, _), r in zip(jobs, done, strict=True):
        out[name].append(r)
    return out


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_a_broken_duct_path_fails_the_rig_claims(rig_results, name: str) -> None:
    assert _failing(rig_results[name]) == EXPECTED[name]


def test_a_flipped_pitch_sign_in_the_metrics_fails_the_signed_pitch_claim(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, simulations_cached: None) -> None:
    from ductam_logs.metrics import attitude, outcomes

    real = attitude.attitude_angles

    def flipped(frame: Any) -> np.ndarray:
        eul = real(frame).copy()
        eul[:, 1] *= -1.0
        return eul

    monkeypatch.setattr(attitude, "attitude_angles", flipped)
    monkeypatch.setattr(outcomes, "attitude_angles", flipped)
    r = run_experiment(Experiment("cart", "quad"), 0, tmp_path)
    # the quad leans INTO the cart (+, nose down) up to the kill; flipped, its largest pitch is
    # the small nose-up of the approach: the signed claim fails, |pitch| claims would not
    # notice. (The crate's signed claim, crate.quad.pitch, fails without the mutation since the
    # planned force is fed forward in both modes: docs/sim_calibration.md.)
    assert _failing([r]) == {"cart.quad.pitch"}
    assert r.metrics["max_pitch_deg"] < 10.0 < -r.metrics["min_pitch_deg"]


def test_an_uncompensated_mocap_latency_is_flagged_by_the_lag_check(tmp_path: Path) -> None:
    # No paper claim can catch it (the paper's numbers do not depend on a lag the tool would
    # see); the metrics' estimator-lag check does. 12 s: the first half lap.
    base = Experiment("figure8", "duct", overrides=(("duration_s", 12.0),))
    late = Experiment("figure8", "duct", overrides=(
        ("duration_s", 12.0), ("mocap_latency_s", 0.05), ("mocap_delay_comp_s", 0.0)))
    with ProcessPoolExecutor(max_workers=2) as pool:
        ok, bad = pool.map(run_experiment, [base, late], [0, 0],
                           [str(tmp_path / "base"), str(tmp_path / "late")])
    assert ok.ok and bad.ok, (ok.error, bad.error)
    lag_ok = ok.metrics["alignment"]["estimator_lag"]
    lag_bad = bad.metrics["alignment"]["estimator_lag"]
    assert lag_ok["flagged"] is False and abs(lag_ok["lag_s"]) < 0.015
    assert lag_bad["flagged"] is True and lag_bad["lag_s"] == pytest.approx(0.05, abs=0.015)
    assert any("estimator lag" in n for n in bad.metrics["notes"])
