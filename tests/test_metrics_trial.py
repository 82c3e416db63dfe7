"""Metrics on whole synthetic trials: alignment, contacts without a sensor, nulls with reasons,
modes, the JSON of ``compute_metrics`` and of the metrics command."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from _metrics_synth import Pulse, synthetic_trial

from ductam_logs.metrics.alignment import (
    AlignmentSettings,
    SpatialMethod,
    align_trial,
    estimate_spatial,
)
from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.contact import (
    AccelerationSource,
    contacts_from_external_force,
    estimate_external_force,
)
from ductam_logs.metrics.modes import SegmentationSource, mode_segments
from ductam_logs.metrics.summary import compute_metrics
from ductam_logs.model.frames import quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.storage import read_parquet, write_parquet
from ductam_logs.model.trial import Mode, Stream, Trial


def _without(trial: Trial, *kinds: StreamKind) -> Trial:
    return trial.with_streams(tuple(s for s in trial.streams if s.kind not in kinds))


# ----------------------------------------------------------------------------- alignment
@pytest.mark.parametrize("offset_s", [0.0, 0.4321, -2.5, -6.0, 1.9])
def test_alignment_recovers_a_known_clock_offset_within_5ms(offset_s: float) -> None:
    trial = synthetic_trial(duration_s=25.0, mocap_offset_s=offset_s)
    # mocap noise of 1 mm
    rng = np.random.default_rng(3)
    streams = []
    for s in trial.streams:
        if s.source == "mocap":
            d = s.data.copy()
            for c in "xyz":
                d[c] = d[c] + rng.normal(0, 0.001, len(d))
            s = replace(s, data=d)
        streams.append(s)
    aligned = align_trial(trial.with_streams(tuple(streams)))
    got = aligned.report.for_source("mocap")
    assert got is not None and got.applied, got
    # mocap time tau is true time tau + offset: the offset to add is +offset
    assert got.offset_s == pytest.approx(offset_s, abs=0.005)
    assert got.peak > 0.99
    moved = aligned.trial.find(StreamKind.POSITION, "vehicle", "mocap")[0]
    assert moved.clock.offset_s == pytest.approx(got.offset_s)


def test_alignment_of_a_periodic_path_without_takeoff_is_refused_and_says_why() -> None:
    trial = synthetic_trial(duration_s=40.0, mocap_offset_s=1.0)
    # cut the takeoff from both sources: only the periodic figure-8 remains
    streams = tuple(replace(s, data=s.data.loc[s.data["t"] > 8.0].reset_index(drop=True))
                    if s.kind is StreamKind.POSITION else s for s in trial.streams)
    report = align_trial(trial.with_streams(streams)).report
    got = report.for_source("mocap")
    assert got is not None and not got.applied
    assert got.reason is not None and "ambiguity" in got.reason
    assert got.ambiguity is not None and got.ambiguity > AlignmentSettings().max_ambiguity


def test_alignment_of_unrelated_signals_fails_with_peak_figure() -> None:
    trial = synthetic_trial(duration_s=25.0)
    rng = np.random.default_rng(0)
    streams = []
    for s in trial.streams:
        if s.source == "mocap":
            n = len(s.data)
            walk = np.cumsum(rng.normal(0, 0.01, (n, 3)), axis=0)
            s = replace(s, data=make_frame(StreamKind.POSITION, s.data["t"], {
                "x": walk[:, 0], "y": walk[:, 1], "z": walk[:, 2]}))
        streams.append(s)
    got = align_trial(trial.with_streams(tuple(streams))).report.for_source("mocap")
    assert got is not None and not got.applied
    assert got.reason is not None
    assert "peak correlation" in got.reason or "ambiguity" in got.reason


def test_sources_without_position_are_reported_not_aligned() -> None:
    trial = synthetic_trial(duration_s=20.0, pulse=Pulse(8, 10, 2.0), with_force_sensor=True)
    got = align_trial(trial).report.for_source("force")
    # a force sensor is aligned on |F| against the external-force estimate: already in step
    assert got is not None and got.applied and got.offset_s is not None
    assert got.offset_s == pytest.approx(0.0, abs=0.01)


@pytest.mark.parametrize("method", [SpatialMethod.SE3, SpatialMethod.TRANSLATION_YAW])
def test_spatial_alignment_recovers_a_rigid_transform(method: SpatialMethod) -> None:
    rng = np.random.default_rng(1)
    p_ref = rng.uniform(-2, 2, (500, 3))
    yaw = math.radians(25.0)
    rot = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0],
                    [0, 0, 1]])
    trans = np.array([0.3, -1.2, 0.05])
    p_other = (p_ref - trans) @ rot   # p_ref = rot @ p_other + trans
    tf = estimate_spatial(p_other, p_ref, method)
    assert not isinstance(tf, NotApplicable)
    assert tf.yaw_deg == pytest.approx(25.0, abs=1e-9)
    assert np.allclose(tf.translation_m, trans, atol=1e-9)
    assert tf.rms_residual_m < 1e-9


# ----------------------------------------------------------------------------- contacts
@pytest.mark.parametrize("accel", [AccelerationSource.IMU, AccelerationSource.POSITION])
def test_contact_from_external_force_without_a_sensor(accel: AccelerationSource) -> None:
    pulse = Pulse(9.0, 13.5, -2.5)      # pulling 2.5 N along -x for 4.5 s
    trial = synthetic_trial(duration_s=25.0, pulse=pulse)
    got = contacts_from_external_force(trial, acceleration=accel)
    assert not isinstance(got, NotApplicable)
    assert len(got.contacts) == 1, got.contacts
    c = got.contacts[0]
    assert c.start_s == pytest.approx(pulse.start_s, abs=0.1)
    assert c.end_s == pytest.approx(pulse.end_s, abs=0.1)
    assert c.peak_force_n == pytest.approx(2.5, rel=0.1)
    est = estimate_external_force(trial, acceleration=accel)
    assert not isinstance(est, NotApplicable)
    inside = (est.data["t"] > 10) & (est.data["t"] < 12.5)
    # the estimate recovers the pulse's direction (world -x) and size
    assert est.data.loc[inside, "fx"].mean() == pytest.approx(-2.5, rel=0.05)


def test_free_flight_has_no_contact_in_the_estimate() -> None:
    got = contacts_from_external_force(synthetic_trial(duration_s=25.0))
    assert not isinstance(got, NotApplicable)
    assert got.contacts == ()


def test_sensor_and_estimate_agree_on_the_interval() -> None:
    pulse = Pulse(6.0, 9.0, 3.0)
    m = compute_metrics(synthetic_trial(duration_s=20.0, pulse=pulse, with_force_sensor=True))
    assert not isinstance(m.contacts_force_sensor, NotApplicable)
    assert not isinstance(m.contacts_estimate, NotApplicable)
    (a,), (b,) = m.contacts_force_sensor.contacts, m.contacts_estimate.contacts
    assert abs(a.start_s - b.start_s) < 0.1 and abs(a.end_s - b.end_s) < 0.1
    assert m.contacts is m.contacts_force_sensor       # a sensor is preferred


# ----------------------------------------------------------------------------- nulls
def test_missing_streams_give_null_metrics_with_reasons() -> None:
    trial = synthetic_trial(duration_s=20.0)
    bare = _without(trial, StreamKind.REFERENCE, StreamKind.RPM, StreamKind.ATTITUDE)
    d = compute_metrics(bare).to_json_dict()
    for name in ("tracking_rmse_xy_m", "duct_rpm_mean", "duct_rpm_peak", "mean_abs_pitch_deg",
                 "max_push_force_g", "equivalent_pitch_push_deg", "contact_duration_s"):
        assert d[name] is None, name
        assert d["null_reasons"][name], name
    assert "reference" in d["null_reasons"]["tracking_rmse_xy_m"]
    assert "rpm" in d["null_reasons"]["duct_rpm_mean"]
    assert "attitude" in d["null_reasons"]["mean_abs_pitch_deg"]
    assert json.dumps(d, allow_nan=False)


def test_a_too_short_trial_gives_nulls_not_a_crash() -> None:
    trial = synthetic_trial(duration_s=20.0)
    short = trial.with_streams(tuple(replace(s, data=s.data.iloc[:2].reset_index(drop=True))
                                     for s in trial.streams))
    d = compute_metrics(short).to_json_dict()
    assert d["tracking_rmse_xy_m"] is None and d["mean_abs_pitch_deg"] is None
    assert d["null_reasons"]["tracking_rmse_xy_m"]
    empty = trial.with_streams(())
    e = compute_metrics(empty).to_json_dict()
    assert e["tracking_rmse_xy_m"] is None and e["contacts"] is None
    assert e["alignment"]["reason"] == "no vehicle position stream"


def test_nan_rpm_columns_do_not_crash() -> None:
    trial = synthetic_trial(duration_s=20.0)
    streams = tuple(replace(s, data=make_frame(StreamKind.RPM, s.data["t"]))
                    if s.kind is StreamKind.RPM else s for s in trial.streams)
    d = compute_metrics(trial.with_streams(streams)).to_json_dict()
    assert d["duct_rpm_mean"] is None and "finite" in d["null_reasons"]["duct_rpm_mean"]


# ----------------------------------------------------------------------------- modes
def test_modes_from_events_and_from_duct_rpm() -> None:
    trial = synthetic_trial(duration_s=20.0, pulse=Pulse(5.0, 10.0, 3.0))
    ev = make_frame(StreamKind.EVENTS, [0.0, 4.0, 12.0], {
        "kind": ["mode", "mode", "mode"], "level": ["info"] * 3, "text": ["quad", "duct", "quad"]})
    mode_stream = Stream(StreamKind.EVENTS, "vehicle", ev, "fcu", "ductam_mode")
    streams = (*(s for s in trial.streams if s.kind is not StreamKind.EVENTS), mode_stream)
    seg = mode_segments(trial.with_streams(streams))
    assert not isinstance(seg, NotApplicable) and seg.source is SegmentationSource.EVENTS
    assert [(s.mode, s.start_s, s.end_s) for s in seg.segments] == [
        (Mode.QUAD, 0.0, 4.0), (Mode.DUCT, 4.0, 12.0),
        (Mode.QUAD, 12.0, pytest.approx(19.99))]
    # no events: the ducts' rpm decides; replace it with a clean on/off pattern
    t = np.arange(0, 20, 0.01)
    duct = np.where((t > 5) & (t < 10), 20000.0, 0.0)
    rpm = make_frame(StreamKind.RPM, t, {"rpm1": 17000.0, "rpm2": 17000.0, "rpm3": 17000.0,
                                         "rpm4": 17000.0, "rpm5": duct, "rpm6": duct})
    streams = tuple(s for s in trial.streams if s.kind not in (StreamKind.EVENTS,
                                                               StreamKind.RPM))
    streams += (Stream(StreamKind.RPM, "vehicle", rpm, "fcu", "esc_status"),)
    seg = mode_segments(trial.with_streams(streams))
    assert not isinstance(seg, NotApplicable) and seg.source is SegmentationSource.DUCT_RPM
    assert [s.mode for s in seg.segments] == [Mode.QUAD, Mode.DUCT, Mode.QUAD]
    assert seg.segments[1].start_s == pytest.approx(5.0, abs=0.011)


# ----------------------------------------------------------------------------- JSON
def test_metrics_json_has_the_issue_names() -> None:
    pulse = Pulse(8.0, 12.0, -3.0)
    m = compute_metrics(synthetic_trial(duration_s=20.0, pulse=pulse, mocap_offset_s=0.8))
    d = m.to_json_dict()
    for name in ("tracking_rmse_xy_m", "mean_abs_pitch_deg", "contacts", "contact_duration_s",
                 "duct_rpm_mean", "duct_rpm_peak", "max_push_force_g", "max_pull_force_g",
                 "equivalent_pitch_push_deg", "equivalent_pitch_pull_deg", "null_reasons"):
        assert name in d, name
    # the synthetic reference is the path shifted 5 cm in x: after alignment RMSE is 5 cm
    assert d["tracking_rmse_xy_m"] == pytest.approx(0.05, abs=0.002)
    assert d["tracking_position_source"] == "mocap"
    assert d["mean_abs_pitch_deg"] == pytest.approx(0.0, abs=1e-9)
    (c,) = d["contacts"]
    assert set(c) >= {"start_s", "end_s", "duration_s"}
    assert c["duration_s"] == pytest.approx(4.0, abs=0.2)
    assert d["contact_duration_s"] == pytest.approx(c["duration_s"])
    # the object pushes back (-x): the ducts push (+rpm) to hold the vehicle against it
    assert d["duct_sign"] == "push" and d["duct_rpm_contact_mean"] > 0
    json.dumps(d, allow_nan=False)


def test_metrics_command_json_shape(tmp_path) -> None:
    trial = synthetic_trial(duration_s=15.0, pulse=Pulse(6.0, 9.0, 2.0), name="synth")
    write_parquet(trial, tmp_path / "synth")
    trial_back = read_parquet(tmp_path / "synth")
    from ductam_logs.cli.metrics_cmd import trial_entry

    entry = trial_entry(trial_back)
    assert set(entry) == {"trial", "task", "mode", "mode_reason", "mode_from", "outcome",
                          "vehicle", "metrics"}
    assert entry["mode"] == "duct" and entry["task"] == "figure8"
    json.dumps(entry, allow_nan=False)


def test_metrics_command_on_a_real_ulog(shared_data, capsys) -> None:
    from ductam_logs.cli.main import main

    code = main(["metrics", str(shared_data / "ulog" / "pyulog_sample_px4_events.ulg"),
                 "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    (entry,) = doc["trials"]
    assert set(entry) == {"trial", "task", "mode", "mode_reason", "mode_from", "outcome",
                          "vehicle", "metrics"}
    # a bare log states no mode: the mode is derived (ESC 5-6 report 0 rpm in armed flight)
    # and the entry says from what
    assert entry["mode"] == "quad" and entry["mode_from"] == "duct_rpm"
    met = entry["metrics"]
    assert isinstance(met["tracking_rmse_xy_m"], float) and met["tracking_rmse_xy_m"] > 0
    assert met["max_push_force_g"] is None and met["null_reasons"]["max_push_force_g"]


def test_metrics_text_says_a_derived_mode_is_derived(shared_data, capsys) -> None:
    from ductam_logs.cli.main import main

    assert main(["metrics", str(shared_data / "ulog" / "pyulog_sample_px4_events.ulg")]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "mode=quad (derived from the duct RPM (ESC 5-6), not stated)" in head


def test_quaternion_only_attitude_metrics() -> None:
    trial = synthetic_trial(duration_s=15.0)
    t = np.arange(0, 15, 0.01)
    pitch = np.radians(2.0) * np.sin(2 * np.pi * t)
    q = quat_from_euler_zyx(np.zeros_like(t), pitch, np.zeros_like(t))
    att = make_frame(StreamKind.ATTITUDE, t, {"qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2],
                                              "qz": q[:, 3]})
    streams = tuple(replace(s, data=att) if s.kind is StreamKind.ATTITUDE else s
                    for s in trial.streams)
    d = compute_metrics(trial.with_streams(streams), window=(0.0, 14.99)).to_json_dict()
    assert d["mean_abs_pitch_deg"] == pytest.approx(4 / math.pi, rel=1e-3)


@pytest.mark.parametrize("name", ["pyulog_sample.ulg", "pyulog_sample_px4_events.ulg",
                                  "pyulog_sample_appended_multiple.ulg", "yuneec_position.ulg"])
def test_metrics_on_every_shared_ulog_give_values_or_reasons(shared_data, capsys, name) -> None:
    from ductam_logs.cli.main import main

    assert main(["metrics", str(shared_data / "ulog" / name), "--json"]) == 0
    (entry,) = json.loads(capsys.readouterr().out)["trials"]
    met = entry["metrics"]
    for key in ("tracking_rmse_xy_m", "mean_abs_pitch_deg", "contacts", "contact_duration_s",
                "duct_rpm_mean", "duct_rpm_peak", "max_push_force_g", "max_pull_force_g",
                "equivalent_pitch_push_deg", "equivalent_pitch_pull_deg"):
        assert key in met
        assert met[key] is not None or met["null_reasons"].get(key), (name, key)
    # a plain PX4 quadrotor has no rig: the rig metrics are null with the reason
    assert met["max_push_force_g"] is None
