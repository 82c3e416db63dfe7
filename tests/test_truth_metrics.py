"""Issue 15, the metrics side: duct-mode rule, vehicle provenance, aborts, task outcome, duct
figures, the log's own contact messages, per-metric provenance, the offboard tracking window and
a rig's missing pull. Real samples through ``shared_data``; the rest are trials written here."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import ductam_logs
from ductam_logs.cli.main import main
from ductam_logs.metrics.attitude import attitude_angles
from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.contact import Contact, ContactMethod
from ductam_logs.metrics.rpm import rpm_profiles
from ductam_logs.metrics.summary import compute_metrics
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import Mode, Stream, Task, TrialMeta, VehicleParams
from tests import report_trials as rt


def _events(t: list[float], kind: list[str], text: list[str], source: str = "flight.ulg",
            level: list[str] | None = None) -> Stream:
    return Stream(StreamKind.EVENTS, "vehicle", make_frame(StreamKind.EVENTS, t, {
        "kind": kind, "level": level or ["info"] * len(t), "text": text}), source,
        "logged_messages")


def _with(trial, *extra: Stream, drop: StreamKind | None = None):  # type: ignore[no-untyped-def]
    keep = tuple(s for s in trial.streams if s.kind is not drop)
    return trial.with_streams(keep + extra)


# --------------------------------------------------------------------------- item 1
@pytest.mark.parametrize("name", ["pyulog_sample.ulg", "pyulog_sample_appended_multiple.ulg"])
def test_never_armed_logs_get_no_duct_mode(shared_data: Path, name: str, capsys) -> None:  # type: ignore[no-untyped-def]
    from pyulog import ULog

    path = shared_data / "ulog" / name
    status = ULog(str(path), ["vehicle_status"]).get_dataset("vehicle_status").data
    armed_field = "arming_state" if "arming_state" in status else "armed"
    # independent reader: PX4 arming_state 2 = ARMED; the log never reaches it
    assert not np.any(np.asarray(status[armed_field]) == 2)
    doc = compute_metrics(ductam_logs.load(path)).to_json_dict()
    assert doc["duct_mode_s"] is None and "never armed" in doc["null_reasons"]["duct_mode_s"]
    assert main(["metrics", str(path)]) == 0
    out = capsys.readouterr().out
    assert "mode=None" not in out and "mode unknown (" in out and "never armed" in out


def _armed_trial(u5: np.ndarray, t: np.ndarray, armed_at: float | None):  # type: ignore[no-untyped-def]
    base = rt.figure8(Mode.DUCT)
    base = replace(base, meta=replace(base.meta, mode=Mode.UNKNOWN, task=Task.UNKNOWN))
    act = Stream(StreamKind.ACTUATORS, "vehicle", make_frame(StreamKind.ACTUATORS, t, {
        **{f"u{i}": np.full_like(t, 0.5) for i in range(1, 5)}, "u5": u5, "u6": u5}),
        "flight.ulg", "actuator_outputs")
    ev = ([] if armed_at is None else
          [_events([0.0, armed_at], ["info", "info"], ["disarmed", "armed"])])
    keep = tuple(s for s in base.streams
                 if s.kind not in (StreamKind.RPM, StreamKind.EVENTS, StreamKind.ACTUATORS))
    return base.with_streams((*keep, act, *ev))


def test_duct_commands_count_only_armed_and_commanded() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    disarmed_pwm = np.full_like(t, -1.2)            # 900 us through the duct PWM rule
    dm = compute_metrics(_armed_trial(disarmed_pwm, t, 2.0)).to_json_dict()
    assert dm["duct_mode_s"] is None and "u5" in dm["null_reasons"]["duct_mode_s"]
    const = np.full_like(t, -3.0)
    assert compute_metrics(_armed_trial(const, t, 2.0)).to_json_dict()["duct_mode_s"] is None
    # a real duct command (0 -> 0.6 from 10 s) while armed from 2 s: duct mode from 10 s only
    cmd = np.where(t >= 10.0, 0.6, 0.0)
    d = compute_metrics(_armed_trial(cmd, t, 2.0), window=(None, None)).to_json_dict()
    segs = d["mode_segments"]
    assert segs[0]["start_s"] >= 2.0 - 1e-9                 # nothing before the arming
    duct = [s for s in segs if s["mode"] == "duct"]
    assert duct and duct[0]["start_s"] == pytest.approx(10.0, abs=0.02)


# --------------------------------------------------------------------------- item 2
def test_vehicle_is_assumed_unless_the_manifest_states_it(tmp_path: Path) -> None:
    trial = rt.rig()
    doc = compute_metrics(trial).to_json_dict()
    assert doc["vehicle"]["from"] == "assumed" and doc["vehicle"]["mass_kg"] == 0.987
    prov = doc["provenance"]["equivalent_pitch_push_deg"]["assumptions"]
    assert any("mass_kg = 0.987 assumed" in a for a in prov)
    stated = replace(trial, meta=replace(trial.meta, vehicle=VehicleParams(mass_kg=1.2),
                                         vehicle_stated=("mass_kg",)))
    d2 = compute_metrics(stated).to_json_dict()
    assert d2["vehicle"]["from"] == "manifest" and d2["vehicle"]["mass_kg"] == 1.2
    assert not any("mass_kg" in a
                   for a in d2["provenance"]["equivalent_pitch_push_deg"]["assumptions"])
    # the simulator's manifest states the whole vehicle it simulated; without the table the
    # loaded trial's vehicle is assumed
    from ductam_logs.model.manifest import read_manifest

    d = rt.write_trial_dir(trial, tmp_path / "rig")
    text = (d / "trial.toml").read_text()
    assert "mass_kg" in read_manifest(d / "trial.toml").vehicle_stated
    assert compute_metrics(ductam_logs.load(d)).to_json_dict()["vehicle"]["from"] == "manifest"
    head, _, tail = text.partition("[vehicle]")
    rest = tail.split("\n[", 1)
    (d / "trial.toml").write_text(head + ("[" + rest[1] if len(rest) > 1 else ""))
    assert ductam_logs.load(d).meta.vehicle_stated == ()
    assert compute_metrics(ductam_logs.load(d)).to_json_dict()["vehicle"]["from"] == "assumed"


# --------------------------------------------------------------------------- items 3, 4
def test_abort_ends_the_window_and_the_task_is_not_done() -> None:
    trial = rt.cart(Mode.QUAD)
    trial = _with(trial, _events([6.0], ["log"], ["kill switch engaged"], level=["error"]))
    d = compute_metrics(trial).to_json_dict()
    assert d["window_end_s"] == pytest.approx(6.0)
    out = d["outcome"]
    assert out["aborted"] is True and out["abort_s"] == pytest.approx(6.0)
    assert out["task_done"] is False and "aborted at 6.00 s" in out["reason"]
    assert d["task_outcome"] == "aborted"


def test_task_outcome_from_the_object_and_unknown_without_one() -> None:
    done = compute_metrics(rt.cart(Mode.DUCT)).to_json_dict()
    assert done["outcome"]["task_done"] is True and done["task_outcome"] == "done"
    assert "moved 2.000 m" in done["outcome"]["reason"]
    still = rt.cart(Mode.QUAD)
    frozen = tuple(replace(s, data=s.data.assign(x=0.6)) if s.body == "cart"
                   and s.kind is StreamKind.POSITION else s for s in still.streams)
    nd = compute_metrics(still.with_streams(frozen)).to_json_dict()
    assert nd["outcome"]["task_done"] is False and nd["task_outcome"] == "not done"
    no_obj = replace(still, meta=replace(still.meta, objects=()))
    un = compute_metrics(no_obj).to_json_dict()["outcome"]
    assert un["task_done"] is None and "object" in un["reason"]
    unknown = replace(still, meta=TrialMeta(name="x"))
    assert compute_metrics(unknown).to_json_dict()["outcome"]["task_done"] is None


def test_index_does_not_show_a_green_pass_for_a_task_not_done(tmp_path: Path) -> None:
    from types import SimpleNamespace

    from ductam_logs.reports.index import INDEX_METRICS, write_index

    entry = SimpleNamespace(key="cart-quad", path="cart-quad", name="cart-quad", ok=True,
                            task="cart", mode="quad", error="", duration_s=9.0, passed=3,
                            failed=0, known_gaps=0, outputs=(), missing=(), verdict="pass",
                            metrics={"task_outcome": "aborted"})
    assert "task_outcome" in [d.name for d in INDEX_METRICS]
    html = write_index(tmp_path, [entry], []).read_text()  # type: ignore[list-item]
    assert "claims pass, task aborted" in html
    assert '<span class="pass">pass</span>' not in html
    assert "Paper check below counts each claim once" in html


# --------------------------------------------------------------------------- item 5
def test_duct_speed_peak_and_sign_definitions() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    # a stand: push ramp to +45000 then pull ramp to -45000 (signed mean 0)
    ramp = np.where(t < 10, 45000 * t / 10, -45000 * (t - 10) / 10)
    frame = make_frame(StreamKind.RPM, t, {**{f"rpm{i}": np.full_like(t, 15000.0)
                                              for i in range(1, 5)},
                                           "rpm5": ramp, "rpm6": ramp})
    contacts = (Contact(1.0, 9.9, None, None, ContactMethod.FORCE_SENSOR),
                Contact(10.5, 19.9, None, None, ContactMethod.FORCE_SENSOR))
    r = rpm_profiles(frame, VehicleParams(), contacts)
    assert not isinstance(r, NotApplicable) and r.duct_mean_rpm == pytest.approx(
        np.mean(np.abs(ramp)), rel=1e-9)
    assert r.duct_mean_rpm > 20000 and r.duct_sign == "push+pull"
    # a push with a pull spike at release: the push task's peak is the push
    push = np.where((t > 2) & (t < 8), 28000.0, 0.0)
    push[(t >= 8) & (t < 8.2)] = -38000.0
    f2 = frame.assign(rpm5=push, rpm6=push)
    c = (Contact(2.0, 8.0, None, None, ContactMethod.FORCE_SENSOR),)
    p = rpm_profiles(f2, VehicleParams(), c, direction=1)
    assert not isinstance(p, NotApplicable)
    assert p.duct_peak_rpm == pytest.approx(28000.0) and p.duct_sign == "push"
    q = rpm_profiles(f2, VehicleParams(), c)
    assert not isinstance(q, NotApplicable) and q.duct_peak_rpm == pytest.approx(-38000.0)


# --------------------------------------------------------------------------- item 7
def test_the_logs_own_contact_messages_give_the_contact() -> None:
    trial = rt.cart(Mode.DUCT)
    ev = _events([2.276, 2.324, 2.452, 7.604], ["log"] * 4,
                 ["contact detected: cart", "contact lost: cart", "contact detected: cart",
                  "contact lost: cart"])
    d = compute_metrics(_with(trial, ev, drop=StreamKind.EVENTS)).to_json_dict()
    assert d["contact_method"] == "log_events"
    assert d["contacts"][0]["start_s"] == pytest.approx(2.276)      # bounce merged (0.128 s)
    assert d["contacts"][0]["end_s"] == pytest.approx(7.604)
    assert "contact_events" in d["provenance"]["time_to_contact_s"]["source"]


# --------------------------------------------------------------------------- item 9
def test_attitude_prefers_the_imu_over_planar_odometry(shared_data: Path) -> None:
    from rosbags.highlevel import AnyReader

    path = shared_data / "bags" / "robot_localization_test1.bag"
    doc = compute_metrics(ductam_logs.load(path)).to_json_dict()
    prov = doc["provenance"]["mean_abs_pitch_deg"]
    assert prov["streams"] == ["robot_localization_test1.bag:/imu/data (attitude)"]
    assert "planar odometry" in prov["source"]
    # independent: rosbags' IMU orientations, pitch of ZYX Euler
    qs = []
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == "/imu/data"]
        for conn, _, raw in reader.messages(connections=conns):
            o = reader.deserialize(raw, conn.msgtype).orientation
            qs.append((o.w, o.x, o.y, o.z))
    q = np.array(qs)
    frame = make_frame(StreamKind.ATTITUDE, np.arange(len(q), dtype=float), {
        "qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3]})
    pitch = np.degrees(attitude_angles(frame)[:, 1])
    assert doc["mean_abs_pitch_deg"] == pytest.approx(np.mean(np.abs(pitch)), rel=1e-6)
    assert doc["mean_abs_pitch_deg"] > 0.5
    assert all(doc[k] is not None for k in doc["provenance"])
    assert {"mean_abs_pitch_deg", "attitude_samples", "outcome"} <= set(doc["provenance"])


# --------------------------------------------------------------------------- item 19
def test_tracking_over_the_offboard_segment(shared_data: Path) -> None:
    from pyulog import ULog

    path = shared_data / "aerial" / "ats_tactip1_px4.ulg"
    ulog = ULog(str(path), ["vehicle_status"])
    st = ulog.get_dataset("vehicle_status").data
    ts, nav = np.asarray(st["timestamp"], dtype=float), np.asarray(st["nav_state"])
    off = ts[nav == 14]
    # the offboard segment: from the first OFFBOARD status to the first status after it
    after = ts[(ts > off[0]) & (nav != 14)]
    span_s = (after[0] - off[0]) / 1e6
    d = compute_metrics(ductam_logs.load(path)).to_json_dict()
    win = d["provenance"]["tracking_rmse_xy_m"]["window"]
    a, b = (float(x) for x in win.strip("[] s").split(","))
    assert b - a == pytest.approx(span_s, abs=0.05)
    assert a > 0.5 and any("offboard" in n for n in d["notes"])


# --------------------------------------------------------------------------- item 15
def test_a_push_only_rig_has_no_pull() -> None:
    trial = rt.rig()
    rig = tuple(replace(s, data=s.data.assign(fx=s.data["fx"].clip(lower=0.0)))
                if s.kind is StreamKind.FORCE else s for s in trial.streams)
    d = compute_metrics(trial.with_streams(rig)).to_json_dict()
    assert d["max_push_force_g"] > 0
    assert d["max_pull_force_g"] is None and "no pull" in d["null_reasons"]["max_pull_force_g"]
    assert d["equivalent_pitch_pull_deg"] is None


def test_metrics_json_carries_outcome_vehicle_and_provenance(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    d = rt.write_trial_dir(rt.figure8(Mode.DUCT), tmp_path / "f8")
    assert main(["metrics", str(d), "--json"]) == 0
    (entry,) = json.loads(capsys.readouterr().out)["trials"]
    met = entry["metrics"]
    assert set(entry["outcome"]) == {"task_done", "aborted", "abort_s", "reason"}
    assert entry["vehicle"]["from"] in ("manifest", "assumed")
    for name, value in met.items():
        if name in ("schema", "null_reasons", "vehicle", "provenance") or value is None:
            continue
        p = met["provenance"][name]
        assert set(p) == {"streams", "source", "window", "assumptions"}
