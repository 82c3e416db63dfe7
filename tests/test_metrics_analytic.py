"""Analytic cases of the metrics: each expected value is derived by hand, not recorded."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _metrics_synth import figure8_position

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.attitude import attitude_stats
from ductam_logs.metrics.base import NotApplicable, Window
from ductam_logs.metrics.contact import ContactSettings, contacts_from_force, detect_intervals
from ductam_logs.metrics.force_rig import (
    GRAM_FORCE_N,
    equivalent_tilt,
    relative_difference_percent,
    rig_forces,
)
from ductam_logs.metrics.resample import interp_linear, slerp_quat
from ductam_logs.metrics.tracking import active_reference_window, detect_laps, tracking_error
from ductam_logs.model.frames import quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import Stream


def _pos(t: np.ndarray, xyz: np.ndarray, kind: StreamKind = StreamKind.POSITION):
    return make_frame(kind, t, {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})


# ----------------------------------------------------------------------------- tracking
def test_constant_5cm_offset_gives_rmse_0_05() -> None:
    t = np.linspace(0, 20, 2001)
    ref = figure8_position(t)
    direction = np.array([0.6, 0.8, 0.0])  # unit, horizontal
    got = tracking_error(_pos(t, ref + 0.05 * direction), _pos(t, ref, StreamKind.REFERENCE))
    assert not isinstance(got, NotApplicable)
    assert got.xy.rmse_m == pytest.approx(0.05, abs=1e-12)
    assert got.xy.mean_m == pytest.approx(0.05, abs=1e-12)
    assert got.xy.max_m == pytest.approx(0.05, abs=1e-12)
    assert got.z.rmse_m == pytest.approx(0.0, abs=1e-12)
    assert got.samples == t.size and got.samples_excluded == 0


def test_vertical_offset_shows_in_z_and_3d_not_xy() -> None:
    t = np.linspace(0, 10, 501)
    ref = figure8_position(t)
    up = ref + np.array([0.0, 0.0, 0.03])
    got = tracking_error(_pos(t, up), _pos(t, ref, StreamKind.REFERENCE))
    assert not isinstance(got, NotApplicable)
    assert got.xy.rmse_m == pytest.approx(0.0, abs=1e-12)
    assert got.z.rmse_m == pytest.approx(0.03, abs=1e-12)
    assert got.error_3d.rmse_m == pytest.approx(0.03, abs=1e-12)


def test_reference_is_interpolated_at_measured_times() -> None:
    # a straight line at 1 m/s: the reference sampled at 10 Hz, the measurement at 100 Hz
    # 2 cm ahead along x; linear interpolation of a line is exact
    t_ref = np.arange(0, 10.01, 0.1)
    t_meas = np.arange(0.005, 9.99, 0.01)
    ref = np.c_[t_ref, np.zeros_like(t_ref), np.ones_like(t_ref)]
    meas = np.c_[t_meas + 0.02, np.zeros_like(t_meas), np.ones_like(t_meas)]
    got = tracking_error(_pos(t_meas, meas), _pos(t_ref, ref, StreamKind.REFERENCE))
    assert not isinstance(got, NotApplicable)
    assert got.xy.rmse_m == pytest.approx(0.02, abs=1e-12)


def test_samples_outside_the_reference_are_excluded_and_counted() -> None:
    t = np.linspace(0, 10, 101)
    ref = figure8_position(t)
    t_meas = np.linspace(-2, 12, 141)
    got = tracking_error(_pos(t_meas, figure8_position(t_meas)),
                         _pos(t, ref, StreamKind.REFERENCE))
    assert not isinstance(got, NotApplicable)
    assert got.samples_excluded == int(np.sum((t_meas < 0) | (t_meas > 10)))
    assert got.samples + got.samples_excluded == t_meas.size


def test_window_restricts_the_samples() -> None:
    t = np.linspace(0, 10, 1001)
    ref = figure8_position(t)
    meas = ref.copy()
    meas[t > 5, 0] += 0.1   # error only in the second half
    got = tracking_error(_pos(t, meas), _pos(t, ref, StreamKind.REFERENCE), Window(0, 4.99))
    assert not isinstance(got, NotApplicable)
    assert got.xy.max_m == pytest.approx(0.0, abs=1e-12)


def test_laps_of_a_two_lap_figure8() -> None:
    period = 12.0
    t = np.arange(5.0, 5.0 + 2 * period + 0.001, 0.01)   # after the ramp-in
    ref = _pos(t, figure8_position(t, period), StreamKind.REFERENCE)
    bounds, reason = detect_laps(ref, Window())
    assert reason is None
    assert len(bounds) == 3
    assert np.allclose(np.diff(bounds), period, atol=0.02)
    meas = figure8_position(t, period)
    meas[t >= 5.0 + period, 1] += 0.04   # second lap 4 cm off in y
    got = tracking_error(_pos(t, meas), ref)
    assert not isinstance(got, NotApplicable)
    assert len(got.laps) == 2
    # lap boundaries fall within a sample of the lap time, so one sample may change sides
    assert got.laps[0].xy.rmse_m < 0.04 / math.sqrt(got.laps[0].samples) + 1e-12
    assert got.laps[1].xy.rmse_m == pytest.approx(0.04, rel=1.0 / got.laps[1].samples)


def test_active_reference_window_skips_hover() -> None:
    t = np.arange(0, 30, 0.01)
    x = np.clip(t - 2.0, 0.0, 25.0) * 0.5        # hover 0-2 s, 0.5 m/s to 27 s, hover
    ref = np.c_[x, np.zeros_like(t), np.ones_like(t)]
    win = active_reference_window(_pos(t, ref, StreamKind.REFERENCE))
    assert win.start_s == pytest.approx(2.0, abs=0.011)
    assert win.end_s == pytest.approx(27.0, abs=0.011)


# ----------------------------------------------------------------------------- attitude
@pytest.mark.parametrize("amplitude_deg", [0.7, 2.0, 10.0])
def test_pitch_sinusoid_mean_abs_is_2a_over_pi(amplitude_deg: float) -> None:
    a = math.radians(amplitude_deg)
    t = np.arange(0, 10.0, 0.001)              # 10 whole periods of 1 s
    pitch = a * np.sin(2 * np.pi * t)
    q = quat_from_euler_zyx(np.zeros_like(t), pitch, np.zeros_like(t))
    frame = make_frame(StreamKind.ATTITUDE, t, {"qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2],
                                                "qz": q[:, 3], "pitch": pitch})
    got = attitude_stats(frame)
    assert not isinstance(got, NotApplicable)
    assert got.mean_abs_pitch_deg == pytest.approx(2 * amplitude_deg / math.pi, rel=1e-5)
    assert got.max_abs_pitch_deg == pytest.approx(amplitude_deg, rel=1e-6)


def test_eq17_is_the_plain_sample_mean_not_time_weighted() -> None:
    # 1 deg for 9 closely spaced samples, then 3 deg held for a long time (one sample)
    t = np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 10.0])
    pitch = np.radians([1, -1, 1, -1, 1, -1, 1, -1, 1, 3.0])
    frame = make_frame(StreamKind.ATTITUDE, t, {"pitch": pitch, "roll": np.zeros_like(t),
                                                "yaw": np.zeros_like(t)})
    got = attitude_stats(frame)
    assert not isinstance(got, NotApplicable)
    assert got.mean_abs_pitch_deg == pytest.approx((9 * 1 + 3) / 10, abs=1e-12)


def test_pitch_from_quaternions_when_euler_missing_and_nan_counted() -> None:
    t = np.arange(0, 1, 0.01)
    pitch = np.full_like(t, math.radians(5.0))
    q = quat_from_euler_zyx(np.zeros_like(t), pitch, np.zeros_like(t))
    q[3] = np.nan
    frame = make_frame(StreamKind.ATTITUDE, t, {"qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2],
                                                "qz": q[:, 3]})
    got = attitude_stats(frame)
    assert not isinstance(got, NotApplicable)
    assert got.mean_abs_pitch_deg == pytest.approx(5.0, abs=1e-9)
    assert got.samples_excluded == 1 and got.samples == t.size - 1


# ----------------------------------------------------------------------------- contact
def _force_stream(t: np.ndarray, fx: np.ndarray) -> Stream:
    return Stream(StreamKind.FORCE, "vehicle", make_frame(StreamKind.FORCE, t, {"fx": fx}),
                  "rig", "scale")


def test_known_force_pulse_gives_its_interval() -> None:
    t = np.arange(0, 10, 0.01)
    fx = np.where((t >= 2.0) & (t < 5.5), 4.0, 0.0)
    got = contacts_from_force(_force_stream(t, fx))
    assert not isinstance(got, NotApplicable)
    assert len(got.contacts) == 1
    c = got.contacts[0]
    assert c.start_s == pytest.approx(2.0, abs=0.011)
    assert c.end_s == pytest.approx(5.49, abs=0.011)
    assert c.mean_force_n == pytest.approx(4.0) and c.peak_force_n == pytest.approx(4.0)


def test_hysteresis_merges_short_dips_and_drops_blips() -> None:
    t = np.arange(0, 10, 0.01)
    f = np.zeros_like(t)
    f[(t >= 1) & (t < 3)] = 2.0
    f[(t >= 1.8) & (t < 1.85)] = 0.2   # a 50 ms dip below off: merged (gap < 0.15 s)
    f[(t >= 6) & (t < 6.1)] = 5.0      # a 0.1 s blip: shorter than 0.2 s, dropped
    f[(t >= 8) & (t < 9)] = 0.8        # above off, never above on: not a contact
    idx = detect_intervals(t, f, ContactSettings(1.0, 0.5, 0.2, 0.15))
    assert [(round(t[a], 2), round(t[b], 2)) for a, b in idx] == [(1.0, 2.99)]


def test_contact_settings_reject_nonsense() -> None:
    with pytest.raises(MetricsError):
        ContactSettings(on_threshold_n=0.5, off_threshold_n=1.0)


# ----------------------------------------------------------------------------- force rig
def test_rig_forces_in_gram_force_and_equivalent_pitch() -> None:
    t = np.arange(0, 10, 0.01)
    push = 1367.0 * GRAM_FORCE_N
    pull = 439.0 * GRAM_FORCE_N
    fx = np.where(t < 5, push * np.clip(t / 2, 0, 1), -pull * np.clip((t - 5) / 2, 0, 1))
    got = rig_forces(make_frame(StreamKind.FORCE, t, {"fx": fx}), 0.987)
    assert not isinstance(got, NotApplicable)
    assert got.max_push_g == pytest.approx(1367.0)
    assert got.max_pull_g == pytest.approx(439.0)
    assert got.push_tilt.pitch_deg == pytest.approx(math.degrees(math.atan(1367 / 987)))
    assert got.pull_tilt.pitch_deg == pytest.approx(-math.degrees(math.atan(439 / 987)))


def test_equivalent_tilt_of_the_paper() -> None:
    tilt = equivalent_tilt(1372.0 * GRAM_FORCE_N, 0.987)
    assert f"{tilt.pitch_deg:.1f}" == "54.3"
    assert tilt.thrust_g == pytest.approx(math.hypot(1372.0, 987.0))
    assert f"{equivalent_tilt(-439.0 * GRAM_FORCE_N, 0.987).pitch_deg:.1f}" == "-24.0"
    assert f"{relative_difference_percent(1372.0, 1367.0):.2f}" == "0.37"


# ----------------------------------------------------------------------------- resample
def test_interp_has_no_extrapolation_and_respects_gaps() -> None:
    t = np.array([0.0, 1.0, 2.0, 5.0])
    v = np.array([0.0, 1.0, 2.0, 5.0])
    out = interp_linear([-0.5, 0.5, 1.5, 3.0, 6.0], t, v, max_gap_s=1.5)
    assert np.isnan(out[0]) and np.isnan(out[3]) and np.isnan(out[4])
    assert out[1] == pytest.approx(0.5) and out[2] == pytest.approx(1.5)


def test_slerp_halfway_between_two_yaws() -> None:
    q = quat_from_euler_zyx([0.0, 0.0], [0.0, 0.0], [0.0, math.radians(90)])
    out = slerp_quat([0.5], [0.0, 1.0], q)
    expected = quat_from_euler_zyx(0.0, 0.0, math.radians(45))
    assert np.allclose(np.abs(out @ expected.T), 1.0)


def test_window_rejects_reversed_bounds() -> None:
    with pytest.raises(MetricsError):
        Window(5.0, 1.0)


def test_interp_gap_mask_keeps_samples_and_blanks_only_inside_gaps() -> None:
    t = np.array([0.0, 0.1, 0.2, 1.2, 1.3])
    v = t * 2
    q = np.array([0.1, 0.15, 0.2, 0.5, 1.2, 1.25])
    out = interp_linear(q, t, v, max_gap_s=0.5)
    assert np.allclose(out[[0, 1, 2, 4, 5]], q[[0, 1, 2, 4, 5]] * 2)
    assert np.isnan(out[3])
