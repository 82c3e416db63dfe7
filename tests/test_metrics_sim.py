"""Metrics on simulated trials written to real-format files and loaded back: time alignment
against the simulator's true clocks, contact intervals against its true contacts (without a
force sensor: the external-force estimate; with one: the thrust stand's log), the metrics and
check commands' JSON.

The trials are simulated once per module (about 20 s on 2 cores)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from sim_cache import simulate_cached

import ductam_logs
from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.summary import TrialMetrics, compute_metrics
from ductam_logs.sim.params import DEFAULT_PARAMS

sim = pytest.importorskip("ductam_logs.sim", reason="the simulator is not available")
writers = pytest.importorskip("ductam_logs.sim.writers", reason="the sim writers are not there")

RUNS = {
    "cart": ("cart", "duct"),
    "door": ("door", "duct"),
    "drawer": ("drawer", "duct"),
    "crate": ("crate", "duct"),
    "stand": ("force-rig", "duct"),
    "drawer_quad": ("drawer", "quad"),
    "crate_quad": ("crate", "quad"),
}


@pytest.fixture(scope="module")
def sim_trials(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("sim_trials")
    out = {}
    for key, (scenario, mode) in RUNS.items():
        result = simulate_cached(scenario, mode, seed=0)
        out[key] = Path(writers.write_trial(result, root / key))
    return out


def _truth(trial_dir: Path) -> dict:
    return json.loads((trial_dir / "ground_truth.json").read_text(encoding="utf-8"))


def _merged(intervals: list[tuple[float, float]], gap_s: float = 0.2,
            shortest_s: float = 0.2) -> list[tuple[float, float]]:
    """Intervals closer than ``gap_s`` merged, then those shorter than ``shortest_s`` dropped
    (the simulator logs every bounce; a contact is what lasts)."""
    out: list[tuple[float, float]] = []
    for a, b in sorted(intervals):
        if out and a - out[-1][1] < gap_s:
            out[-1] = (out[-1][0], max(b, out[-1][1]))
        else:
            out.append((a, b))
    return [(a, b) for a, b in out if b - a >= shortest_s]


def _metrics(trial_dir: Path) -> TrialMetrics:
    return compute_metrics(ductam_logs.load(trial_dir))


@pytest.mark.parametrize("key", ["cart", "door", "drawer", "crate"])
def test_alignment_recovers_the_true_clock_offsets_within_5ms(sim_trials, key) -> None:
    trial_dir = sim_trials[key]
    truth = _truth(trial_dir)["files"]
    m = _metrics(trial_dir)
    for name, source in (("mocap.csv", "mocap"), ("onboard.mcap", "onboard")):
        got = m.alignment.for_source(source)
        assert got is not None and got.applied, got
        # the loader starts every source at t = 0: the offset to add is the true time of the
        # source's first sample on the flight log's clock (which starts at sim t = 0)
        expected = truth[name]["first_sample_sim_s"] - truth["flight.ulg"]["first_sample_sim_s"]
        # both are aligned on the flight log's position estimate, which lags the vehicle by
        # the Vicon latency the EKF does not compensate (5 ms, SensorParams): the alignment
        # absorbs it (the estimator-lag check flags such a lag beyond 20 ms)
        sens = DEFAULT_PARAMS.sensors
        expected += sens.mocap_latency_s - sens.mocap_delay_comp_s
        assert got.offset_s == pytest.approx(expected, abs=0.005), (source, got)


@pytest.mark.parametrize("key", ["cart", "door", "drawer", "crate"])
def test_contacts_without_a_force_sensor_within_0_1s_of_the_truth(sim_trials, key) -> None:
    trial_dir = sim_trials[key]
    truth = _merged([(c["start_s"], c["end_s"]) for c in _truth(trial_dir)["outcome"]["contacts"]])
    m = _metrics(trial_dir)
    assert isinstance(m.contacts_force_sensor, NotApplicable)   # these trials have no sensor
    assert not isinstance(m.contacts, NotApplicable)
    # the flight log's own "contact detected" messages come first (metrics/contact_events.py);
    # whichever source is chosen, its contacts must match the truth
    assert m.contacts.method.value in ("log_events", "external_force")
    got = _merged([(c.start_s, c.end_s) for c in m.contacts.contacts])
    assert len(got) == len(truth), (got, truth)
    for (a, b), (ta, tb) in zip(got, truth, strict=True):
        assert a == pytest.approx(ta, abs=0.1) and b == pytest.approx(tb, abs=0.1), (got, truth)


@pytest.mark.parametrize("key", ["crate_quad"])
def test_quad_mode_first_touch_and_total_contact_match_the_truth(sim_trials, key) -> None:
    """In quad mode the head first touches in short jerks (0.06 s on the crate); the log's
    contact messages record them, and the metrics keep them: the first contact is the true
    first touch, the total the true total up to the kill (metrics end at the abort). (The
    drawer's quad-mode rope jerked too until the planned pull was fed forward in both modes;
    now it stays taut from its first tension: one contact, 2.64-14.15 s.)"""
    trial_dir = sim_trials[key]
    truth = [(c["start_s"], c["end_s"]) for c in _truth(trial_dir)["outcome"]["contacts"]]
    assert any(b - a < 0.2 for a, b in truth), truth   # the case this is about: short touches
    m = _metrics(trial_dir)
    assert not isinstance(m.contacts, NotApplicable)
    assert m.contacts.method.value == "log_events"
    if m.outcome.abort_s is not None:   # the fall after the kill is not flight
        truth = [(a, min(b, m.outcome.abort_s)) for a, b in truth if a < m.outcome.abort_s]
    got = [(c.start_s, c.end_s) for c in m.contacts.contacts]
    assert got[0][0] == pytest.approx(truth[0][0], abs=0.05), (got, truth)
    total = sum(b - a for a, b in got)
    assert total == pytest.approx(sum(b - a for a, b in truth), abs=0.1), (got, truth)
    # the paper's "contact at t" (door, crate) is that first touch (trial clock = sim clock)
    assert m.outcomes.time_to_contact_s == pytest.approx(truth[0][0], abs=0.05)


def test_contacts_from_the_thrust_stand_log(sim_trials) -> None:
    trial_dir = sim_trials["stand"]
    truth = _merged([(c["start_s"], c["end_s"]) for c in _truth(trial_dir)["outcome"]["contacts"]])
    m = _metrics(trial_dir)
    rig = m.alignment.for_source("rig")
    assert rig is not None and rig.applied, rig   # aligned on |F| against the F_ext estimate
    assert not isinstance(m.contacts_force_sensor, NotApplicable)
    assert m.contacts is m.contacts_force_sensor
    assert m.contacts_force_sensor.source == "rig"
    got = _merged([(c.start_s, c.end_s) for c in m.contacts.contacts])
    assert len(got) == len(truth), (got, truth)
    for (a, b), (ta, tb) in zip(got, truth, strict=True):
        assert a == pytest.approx(ta, abs=0.1), (got, truth)
        # the stand's load cell is low-passed (0.25 s, first order): its reading falls below
        # the 0.5 N off threshold after the true force has; the end is late by up to ~0.3 s
        assert ta - 0.1 <= b <= tb + 0.35, (got, truth)
    # the estimate (no sensor needed) matches the truth on the rig too
    assert not isinstance(m.contacts_estimate, NotApplicable)
    est = _merged([(c.start_s, c.end_s) for c in m.contacts_estimate.contacts])
    assert len(est) == len(truth)
    for (a, b), (ta, tb) in zip(est, truth, strict=True):
        assert a == pytest.approx(ta, abs=0.1) and b == pytest.approx(tb, abs=0.1)


def test_stand_maxima_and_equivalent_pitch(sim_trials) -> None:
    d = _metrics(sim_trials["stand"]).to_json_dict()
    out = _truth(sim_trials["stand"])["outcome"]
    assert d["max_push_force_n"] == pytest.approx(out["max_push_force_n"], rel=0.01)
    assert d["max_pull_force_n"] == pytest.approx(out["max_pull_force_n"], rel=0.01)
    assert d["equivalent_pitch_push_deg"] > 50 and d["equivalent_pitch_pull_deg"] < -20


def test_metrics_command_json_on_sim_trials(sim_trials, capsys) -> None:
    from ductam_logs.cli.main import main

    assert main(["metrics", str(sim_trials["cart"]), str(sim_trials["stand"]), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [t["task"] for t in doc["trials"]] == ["cart", "force-rig"]
    for entry in doc["trials"]:
        assert set(entry) == {"trial", "task", "mode", "mode_reason", "mode_from", "outcome",
                              "vehicle", "metrics"}
        assert entry["mode"] == "duct" and entry["mode_from"] == "manifest"
    cart, stand = (t["metrics"] for t in doc["trials"])
    assert cart["contact_duration_s"] > 3 and cart["object_displacement_m"] > 1
    assert cart["max_push_force_g"] is None and cart["null_reasons"]["max_push_force_g"]
    assert stand["max_push_force_g"] > 1300 and stand["max_pull_force_g"] > 400


def test_check_command_on_trial_paths(sim_trials, capsys) -> None:
    from ductam_logs.cli.main import main

    code = main(["check", str(sim_trials["stand"]), str(sim_trials["cart"]), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"claims", "passed", "failed"}
    assert code == (1 if doc["blocking"] else 0)
    by_id = {c["id"]: c for c in doc["claims"]}
    for c in doc["claims"]:
        assert set(c) >= {"id", "paper", "measured", "unit", "pass"}
    # exact claims always evaluate; the stand and the cart claims are evaluated here
    assert by_id["force.equivalent_pitch_push.exact"]["pass"] is True
    assert by_id["force.stand.max_push"]["pass"] is not None
    assert by_id["cart.duct.displacement"]["pass"] is not None
    # no figure-8 trial given: not evaluated, not failed
    assert by_id["figure8.mean_abs_pitch.duct"]["pass"] is None
