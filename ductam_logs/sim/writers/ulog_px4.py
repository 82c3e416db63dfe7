"""The flight controller's view of a simulated run as a PX4 ULog (``flight.ulg``).

Topics and their layouts follow PX4 v1.14/v1.15 logs (field order by size, ``_padding``
fields as PX4's uORB structs have them; the esc_status layout with ``esc_report[8]`` as in the
2024 SITL sample). Every sample of the recording's ``fcu`` streams is written, at the rate the
simulator produced it. Frames: the sim's z-up world / FLU body are turned into PX4's NED / FRD
with the ``ned_flip`` map (x, y, z) -> (x, -y, -z) for both world and body (its own inverse), so
``frame = "ned_flip"`` in the manifest reads them back. Times: ``SimClocks.ulog_boot_us_at_t0``
plus the sim time, in us since boot.

Topics written (when the recording has the stream they come from):

==========================  ===============================================================
vehicle_local_position      ``position`` (x, y, z, vx, vy, vz; ax, ay, az = d/dt of v;
                            heading = NED yaw of ``attitude`` at the nearest sample)
vehicle_attitude            ``attitude`` (q body FRD -> NED)
vehicle_attitude_setpoint   ``attitude_reference`` (q_d, thrust_body FRD: z < 0 = up)
trajectory_setpoint         ``reference`` (position, velocity, acceleration; jerk NaN;
                            yaw, yawspeed in NED)
vehicle_angular_velocity    ``angular_velocity`` (xyz FRD; xyz_derivative = d/dt)
sensor_combined             ``acceleration`` (+ the angular velocity at the same times)
actuator_outputs            ``actuators``: 16 outputs, 6 used, PWM us (see :func:`pwm_us`)
esc_status                  ``rpm``: 6 ESCs in ``esc_report[8]``, signed int32 rpm
ductam_mode                 ``events`` of kind ``mode``: at each switch and at 1 Hz
vehicle_status              armed (``arming_state`` 2) and OFFBOARD (``nav_state`` 14) from the
                            first to the last sample, at 2 Hz and at an abort
actuator_armed              ``armed``; ``manual_lockdown`` (the kill switch) from an abort on
==========================  ===============================================================

Logged strings (``L``): every ``events`` row that is not a mode row, with its own text and level
(a ``contact`` row too: ULog has no event kinds); and for each mode row ``"DuctAM mode: <duct|
quad>"`` (info), unless the events already hold that very log row at the same time (the
simulator logs one at each switch).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Final

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs import __version__
from ductam_logs.errors import SimError
from ductam_logs.model.frames import FrameConvention, conversion_for, euler_zyx_from_quat
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Mode, Stream, VehicleParams
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers._streams import find_stream, nearest_rows, ulog_us
from ductam_logs.sim.writers.ulog import (
    LogLevel,
    ULogField,
    ULogFormat,
    ULogLog,
    ULogMessage,
    ULogTopic,
    padded_format,
    write_ulog,
)

__all__ = [
    "DUCTAM_MODE_TOPIC",
    "ESC_SLOTS",
    "MODE_CODES",
    "PX4_FORMATS",
    "esc_current_a",
    "flight_ulog",
    "mode_message",
    "pwm_us",
    "write_flight_ulog",
]

FloatArray = npt.NDArray[np.float64]
F = ULogField

#: Name of the DuctAM mode topic (docs/manifest.md).
DUCTAM_MODE_TOPIC: Final = "ductam_mode"
#: ``ductam_mode.mode`` values.
MODE_CODES: Final[Mapping[str, int]] = MappingProxyType({"quad": 0, "duct": 1})
#: What the simulator's abort log row starts with (``abort: <reason>``, sim/build.py).
ABORT_PREFIX: Final = "abort:"
#: vehicle_status values written: ARMING_STATE_ARMED, NAVIGATION_STATE_OFFBOARD.
ARMING_STATE_ARMED: Final = 2
NAV_STATE_OFFBOARD: Final = 14
#: Rate of vehicle_status / actuator_armed samples (Hz; PX4 publishes them at 1-2 Hz and on
#: every change).
STATUS_HZ: Final = 2.0
#: Length of ``esc_status.esc`` (PX4 logs have 8, newer ones 12; readers take it from the format).
ESC_SLOTS: Final = 8
#: Battery voltage written in esc_report (6S pack under load, V; illustrative).
ESC_VOLTAGE_V: Final = 23.6
#: ESC current at full speed of a rotor / a duct (A); current ~ (rpm / max)^3 (illustrative).
ROTOR_FULL_CURRENT_A: Final = 28.0
DUCT_FULL_CURRENT_A: Final = 35.0
#: PX4 ESC connection type DShot, actuator_function of Motor1.
_DSHOT = 5
_MOTOR1 = 101


def _esc_report() -> ULogFormat:
    return ULogFormat("esc_report", (
        F("uint64_t", "timestamp"), F("uint32_t", "esc_errorcount"), F("int32_t", "esc_rpm"),
        F("float", "esc_voltage"), F("float", "esc_current"), F("float", "esc_temperature"),
        F("uint16_t", "failures"), F("uint8_t", "esc_address"), F("uint8_t", "esc_cmdcount"),
        F("uint8_t", "esc_state"), F("uint8_t", "actuator_function"), F("int8_t", "esc_power"),
        F("uint8_t", "_padding0", 5),
    ))


def _formats() -> Mapping[str, ULogFormat]:
    fmts: list[ULogFormat] = [
        padded_format("vehicle_local_position", (
            F("uint64_t", "timestamp"), F("uint64_t", "timestamp_sample"),
            F("uint64_t", "ref_timestamp"), F("double", "ref_lat"), F("double", "ref_lon"),
            F("float", "x"), F("float", "y"), F("float", "z"), F("float", "delta_xy", 2),
            F("float", "delta_z"), F("float", "vx"), F("float", "vy"), F("float", "vz"),
            F("float", "z_deriv"), F("float", "delta_vxy", 2), F("float", "delta_vz"),
            F("float", "ax"), F("float", "ay"), F("float", "az"), F("float", "heading"),
            F("float", "heading_var"), F("float", "unaided_heading"),
            F("float", "delta_heading"), F("float", "tilt_var"), F("float", "ref_alt"),
            F("float", "dist_bottom"), F("float", "eph"), F("float", "epv"), F("float", "evh"),
            F("float", "evv"), F("float", "vxy_max"), F("float", "vz_max"),
            F("float", "hagl_min"), F("float", "hagl_max"), F("bool", "xy_valid"),
            F("bool", "z_valid"), F("bool", "v_xy_valid"), F("bool", "v_z_valid"),
            F("uint8_t", "xy_reset_counter"), F("uint8_t", "z_reset_counter"),
            F("uint8_t", "vxy_reset_counter"), F("uint8_t", "vz_reset_counter"),
            F("uint8_t", "heading_reset_counter"), F("bool", "heading_good_for_control"),
            F("bool", "xy_global"), F("bool", "z_global"), F("bool", "dist_bottom_valid"),
            F("uint8_t", "dist_bottom_sensor_bitfield"), F("bool", "dead_reckoning"),
        )),
        padded_format("vehicle_attitude", (
            F("uint64_t", "timestamp"), F("uint64_t", "timestamp_sample"), F("float", "q", 4),
            F("float", "delta_q_reset", 4), F("uint8_t", "quat_reset_counter"),
        )),
        padded_format("vehicle_attitude_setpoint", (
            F("uint64_t", "timestamp"), F("float", "yaw_sp_move_rate"), F("float", "q_d", 4),
            F("float", "thrust_body", 3),
        )),
        padded_format("trajectory_setpoint", (
            F("uint64_t", "timestamp"), F("float", "position", 3), F("float", "velocity", 3),
            F("float", "acceleration", 3), F("float", "jerk", 3), F("float", "yaw"),
            F("float", "yawspeed"),
        )),
        padded_format("vehicle_angular_velocity", (
            F("uint64_t", "timestamp"), F("uint64_t", "timestamp_sample"), F("float", "xyz", 3),
            F("float", "xyz_derivative", 3),
        )),
        padded_format("sensor_combined", (
            F("uint64_t", "timestamp"), F("float", "gyro_rad", 3),
            F("uint32_t", "gyro_integral_dt"), F("int32_t", "accelerometer_timestamp_relative"),
            F("float", "accelerometer_m_s2", 3), F("uint32_t", "accelerometer_integral_dt"),
            F("uint8_t", "accelerometer_clipping"), F("uint8_t", "gyro_clipping"),
            F("uint8_t", "accel_calibration_count"), F("uint8_t", "gyro_calibration_count"),
        )),
        padded_format("actuator_outputs", (
            F("uint64_t", "timestamp"), F("uint32_t", "noutputs"), F("float", "output", 16),
        )),
        _esc_report(),
    ]
    nested = {f.name: f for f in fmts}
    fmts.append(ULogFormat("esc_status", (
        F("uint64_t", "timestamp"), F("uint16_t", "counter"), F("uint8_t", "esc_count"),
        F("uint8_t", "esc_connectiontype"), F("uint8_t", "esc_online_flags"),
        F("uint8_t", "esc_armed_flags"), F("uint8_t", "_padding0", 2),
        F("esc_report", "esc", ESC_SLOTS),
    )))
    fmts.append(padded_format(DUCTAM_MODE_TOPIC, (F("uint64_t", "timestamp"), F("uint8_t", "mode")),
                              nested))
    fmts.append(padded_format("vehicle_status", (
        F("uint64_t", "timestamp"), F("uint64_t", "armed_time"), F("uint64_t", "takeoff_time"),
        F("uint64_t", "nav_state_timestamp"), F("uint32_t", "valid_warning_flags"),
        F("uint8_t", "arming_state"), F("uint8_t", "latest_arming_reason"),
        F("uint8_t", "latest_disarming_reason"), F("uint8_t", "nav_state_user_intention"),
        F("uint8_t", "nav_state"), F("uint8_t", "executor_in_charge"),
        F("uint8_t", "hil_state"), F("uint8_t", "vehicle_type"), F("bool", "failsafe"),
        F("bool", "failsafe_and_user_took_over"), F("bool", "is_vtol"),
    ), nested))
    fmts.append(padded_format("actuator_armed", (
        F("uint64_t", "timestamp"), F("bool", "armed"), F("bool", "prearmed"),
        F("bool", "ready_to_arm"), F("bool", "lockdown"), F("bool", "manual_lockdown"),
        F("bool", "force_failsafe"), F("bool", "in_esc_calibration_mode"),
    ), nested))
    return MappingProxyType({f.name: f for f in fmts})


#: The ULog formats of every topic written (and the nested ``esc_report``).
PX4_FORMATS: Final[Mapping[str, ULogFormat]] = _formats()
_FLIP = conversion_for(FrameConvention.NED_FLIP)


def _empty(name: str, n: int) -> npt.NDArray[np.void]:
    return np.zeros(n, dtype=PX4_FORMATS[name].dtype(PX4_FORMATS))


def _cols(stream: Stream, names: Sequence[str]) -> FloatArray:
    return stream.data[list(names)].to_numpy(np.float64)


def _t(stream: Stream) -> FloatArray:
    return stream.data["t"].to_numpy(np.float64)


def _gradient(values: FloatArray, t: FloatArray) -> FloatArray:
    if t.size < 2:
        return np.full_like(values, np.nan)
    return np.asarray(np.gradient(values, t, axis=0), dtype=np.float64)


def _ned_quat(q_wxyz: FloatArray) -> FloatArray:
    """Trial quaternions (z-up world, FLU body) to PX4's (NED world, FRD body), w >= 0."""
    return _FLIP.quaternions(q_wxyz)


def _wrap(a: FloatArray) -> FloatArray:
    return np.asarray((a + np.pi) % (2 * np.pi) - np.pi, dtype=np.float64)


# ----------------------------------------------------------------------------- topics
def _local_position(pos: Stream, att: Stream | None,
                    us: npt.NDArray[np.uint64]) -> npt.NDArray[np.void]:
    t = _t(pos)
    p = _FLIP.positions(_cols(pos, ("x", "y", "z")))
    v = _FLIP.positions(_cols(pos, ("vx", "vy", "vz")))
    a = _gradient(v, t)
    out = _empty("vehicle_local_position", t.size)
    out["timestamp"] = us
    out["timestamp_sample"] = us
    for i, name in enumerate(("x", "y", "z")):
        out[name] = p[:, i]
    for i, name in enumerate(("vx", "vy", "vz")):
        out[name] = v[:, i]
    out["z_deriv"] = v[:, 2]
    for i, name in enumerate(("ax", "ay", "az")):
        out[name] = a[:, i]
    heading = np.full(t.size, np.nan)
    if att is not None and att.samples:
        ta = _t(att)
        rows = nearest_rows(ta, t, tol_s=0.05)
        yaw = euler_zyx_from_quat(_ned_quat(_cols(att, ("qw", "qx", "qy", "qz"))))[:, 2]
        ok = rows >= 0
        heading[ok] = yaw[rows[ok]]
    out["heading"] = heading
    out["unaided_heading"] = heading
    xy_ok = np.all(np.isfinite(p[:, :2]), axis=1)
    out["xy_valid"] = xy_ok
    out["z_valid"] = np.isfinite(p[:, 2])
    out["v_xy_valid"] = np.all(np.isfinite(v[:, :2]), axis=1)
    out["v_z_valid"] = np.isfinite(v[:, 2])
    out["heading_good_for_control"] = np.isfinite(heading)
    out["ref_lat"] = np.nan
    out["ref_lon"] = np.nan
    out["ref_alt"] = np.nan
    out["dist_bottom"] = -p[:, 2]
    out["dist_bottom_valid"] = np.isfinite(p[:, 2])
    out["eph"], out["epv"], out["evh"], out["evv"] = 0.01, 0.01, 0.02, 0.02
    out["vxy_max"], out["vz_max"] = np.inf, np.inf
    out["hagl_min"], out["hagl_max"] = np.inf, np.inf
    return out


def _attitude(att: Stream, us: npt.NDArray[np.uint64]) -> npt.NDArray[np.void]:
    out = _empty("vehicle_attitude", att.samples)
    out["timestamp"] = us
    out["timestamp_sample"] = us
    out["q"] = _ned_quat(_cols(att, ("qw", "qx", "qy", "qz")))
    return out


def _attitude_setpoint(ref: Stream, us: npt.NDArray[np.uint64]) -> npt.NDArray[np.void]:
    out = _empty("vehicle_attitude_setpoint", ref.samples)
    out["timestamp"] = us
    out["q_d"] = _ned_quat(_cols(ref, ("qw", "qx", "qy", "qz")))
    out["thrust_body"] = _FLIP.body_vectors(_cols(ref, ("thrust_x", "thrust_y", "thrust_z")))
    return out


def _trajectory_setpoint(ref: Stream, us: npt.NDArray[np.uint64]) -> npt.NDArray[np.void]:
    out = _empty("trajectory_setpoint", ref.samples)
    out["timestamp"] = us
    out["position"] = _FLIP.positions(_cols(ref, ("x", "y", "z")))
    out["velocity"] = _FLIP.positions(_cols(ref, ("vx", "vy", "vz")))
    out["acceleration"] = _FLIP.positions(_cols(ref, ("ax", "ay", "az")))
    out["jerk"] = np.nan
    out["yaw"] = _wrap(-ref.data["yaw"].to_numpy(np.float64))
    out["yawspeed"] = -ref.data["yaw_rate"].to_numpy(np.float64)
    return out


def _angular_velocity(rates: Stream, us: npt.NDArray[np.uint64]) -> npt.NDArray[np.void]:
    w = _FLIP.body_vectors(_cols(rates, ("wx", "wy", "wz")))
    out = _empty("vehicle_angular_velocity", rates.samples)
    out["timestamp"] = us
    out["timestamp_sample"] = us
    out["xyz"] = w
    out["xyz_derivative"] = _gradient(w, _t(rates))
    return out


def _sensor_combined(acc: Stream, gyro: Stream | None, us: npt.NDArray[np.uint64],
                     ) -> npt.NDArray[np.void]:
    t = _t(acc)
    out = _empty("sensor_combined", t.size)
    out["timestamp"] = us
    out["accelerometer_m_s2"] = _FLIP.body_vectors(_cols(acc, ("ax", "ay", "az")))
    w = np.full((t.size, 3), np.nan)
    if gyro is not None and gyro.samples:
        rows = nearest_rows(_t(gyro), t, tol_s=0.01)
        wg = _FLIP.body_vectors(_cols(gyro, ("wx", "wy", "wz")))
        ok = rows >= 0
        w[ok] = wg[rows[ok]]
    out["gyro_rad"] = w
    dt_us = np.diff(us.astype(np.int64), prepend=us[0].astype(np.int64) if us.size else 0)
    if t.size > 1:
        dt_us[0] = dt_us[1]
    out["gyro_integral_dt"] = dt_us.astype(np.uint32)
    out["accelerometer_integral_dt"] = dt_us.astype(np.uint32)
    return out


def pwm_us(u: FloatArray, vehicle: VehicleParams) -> FloatArray:
    """Normalized commands (n, 6: rotors 1-4 in 0..1, ducts 5-6 in -1..1) to PWM (us).

    Rotors: ``min + u (max - min)``; bidirectional ducts: ``center + u (max - center)``.
    NaN stays NaN.
    """
    out = np.empty_like(u, dtype=np.float64)
    for j in range(6):
        out[:, j] = vehicle.pwm_from_command(u[:, j], j + 1)
    return out


def esc_current_a(rpm: FloatArray, vehicle: VehicleParams) -> FloatArray:
    """Illustrative ESC currents (A) of rpm (n, 6: rotors 1-4, ducts 5-6): a rotor draws
    ``ROTOR_FULL_CURRENT_A`` and a duct ``DUCT_FULL_CURRENT_A`` at full speed, ~ (rpm/max)^3
    (propeller power law); NaN rpm gives 0 A."""
    r = np.where(np.isfinite(rpm), np.abs(rpm), 0.0)
    full_rpm = np.array([vehicle.max_rotor_rpm] * 4 + [vehicle.max_duct_rpm] * 2)
    full_a = np.array([ROTOR_FULL_CURRENT_A] * 4 + [DUCT_FULL_CURRENT_A] * 2)
    return np.asarray(full_a * np.clip(r / full_rpm, 0.0, 1.0) ** 3, dtype=np.float64)


def _channels(vehicle: VehicleParams) -> tuple[int, ...]:
    """0-based output / ESC index of rotor 1-4 and duct 5-6."""
    ch = tuple(c - 1 for c in vehicle.actuator_channels)
    if len(set(ch)) != 6 or min(ch) < 0 or max(ch) >= ESC_SLOTS:
        raise SimError("vehicle channels", f"rotor/duct channels {[c + 1 for c in ch]} must be "
                       f"6 distinct values in 1..{ESC_SLOTS}")
    return ch


def _actuator_outputs(act: Stream, us: npt.NDArray[np.uint64], vehicle: VehicleParams,
                      ) -> npt.NDArray[np.void]:
    pwm = pwm_us(_cols(act, [f"u{i}" for i in range(1, 7)]), vehicle)
    out = _empty("actuator_outputs", act.samples)
    out["timestamp"] = us
    out["noutputs"] = 6
    for j, ch in enumerate(_channels(vehicle)):
        out["output"][:, ch] = pwm[:, j]
    return out


def _esc_status(rpm: Stream, us: npt.NDArray[np.uint64], vehicle: VehicleParams,
                ) -> npt.NDArray[np.void]:
    r = _cols(rpm, [f"rpm{i}" for i in range(1, 7)])
    finite = np.isfinite(r)
    r0 = np.where(finite, r, 0.0)
    out = _empty("esc_status", rpm.samples)
    out["timestamp"] = us
    out["counter"] = (np.arange(rpm.samples) % 65536).astype(np.uint16)
    out["esc_count"] = 6
    out["esc_connectiontype"] = _DSHOT
    online = np.zeros(rpm.samples, dtype=np.int64)
    esc = out["esc"]
    current = esc_current_a(r, vehicle)
    for j, ch in enumerate(_channels(vehicle)):
        full_rpm = vehicle.max_rotor_rpm if j < 4 else vehicle.max_duct_rpm
        frac = np.clip(np.abs(r0[:, j]) / full_rpm, 0.0, 1.0)
        esc["timestamp"][:, ch] = us
        esc["esc_rpm"][:, ch] = np.round(r0[:, j]).astype(np.int32)
        esc["esc_voltage"][:, ch] = np.where(finite[:, j], ESC_VOLTAGE_V, 0.0)
        esc["esc_current"][:, ch] = current[:, j]
        esc["esc_temperature"][:, ch] = 35.0
        esc["esc_address"][:, ch] = ch
        esc["actuator_function"][:, ch] = _MOTOR1 + ch
        esc["esc_power"][:, ch] = np.round(100 * frac).astype(np.int8)
        online |= finite[:, j].astype(np.int64) << ch
    out["esc_online_flags"] = online.astype(np.uint8)
    out["esc_armed_flags"] = sum(1 << ch for ch in _channels(vehicle))
    return out


@dataclass(frozen=True)
class _ModeTimeline:
    t: FloatArray
    mode: npt.NDArray[np.uint8]


def _mode_timeline(events: pd.DataFrame | None, initial: Mode, t0: float, t1: float,
                   ) -> _ModeTimeline:
    """``ductam_mode`` samples: at each switch and every 1 s from ``t0`` to ``t1``."""
    switch_t = np.zeros(0)
    switch_m: list[int] = []
    if events is not None and len(events):
        rows = events[events["kind"] == "mode"]
        texts = [str(x) for x in rows["text"]]
        bad = sorted(set(texts) - set(MODE_CODES))
        if bad:
            raise SimError("fcu events", f"mode events with texts {bad}; expected one of "
                           f"{sorted(MODE_CODES)}")
        switch_t = rows["t"].to_numpy(np.float64)
        switch_m = [MODE_CODES[x] for x in texts]
    if initial.value in MODE_CODES:
        start_mode: int | None = MODE_CODES[initial.value]
    else:
        start_mode = switch_m[0] if switch_m else None
    if start_mode is None:
        return _ModeTimeline(np.zeros(0), np.zeros(0, dtype=np.uint8))
    ticks = t0 + np.arange(int(np.floor(max(t1 - t0, 0.0))) + 1, dtype=np.float64)
    ticks = ticks[~np.isin(np.round(ticks, 6), np.round(switch_t, 6))]
    t_all = np.concatenate([ticks, switch_t])
    is_switch = np.concatenate([np.zeros(ticks.size, bool), np.ones(switch_t.size, bool)])
    order = np.lexsort((~is_switch, t_all))
    t_all = t_all[order]
    modes = np.empty(t_all.size, dtype=np.uint8)
    # mode at each time = last switch at or before it, else the start mode
    idx = np.searchsorted(switch_t, t_all, side="right") - 1
    sm = np.asarray(switch_m, dtype=np.uint8)
    modes[:] = np.where(idx >= 0, sm[np.clip(idx, 0, None)] if sm.size else start_mode,
                        start_mode)
    return _ModeTimeline(t_all, modes)


def _abort_time(events: pd.DataFrame | None) -> float | None:
    """The first abort the simulator logged (an error row ``abort: <reason>``), or None."""
    if events is None or not len(events):
        return None
    rows = events[(events["kind"] == "log")
                  & events["text"].astype(str).str.startswith(ABORT_PREFIX)]
    return float(rows["t"].min()) if len(rows) else None


def _status_topics(t0: float, t1: float, abort_s: float | None,
                   us: Callable[[FloatArray], npt.NDArray[np.uint64]]) -> list[ULogTopic]:
    """``vehicle_status`` and ``actuator_armed`` as PX4 logs them: at 2 Hz and at a change.

    The simulated vehicle is armed and in OFFBOARD from the first to the last sample; an abort
    is the pilot's kill switch: ``actuator_armed.manual_lockdown`` is set from the abort on
    (PX4 disarms a killed vehicle only after COM_KILL_DISARM, 5 s by default, which is after the
    recording ends).
    """
    ticks = t0 + np.arange(int(np.floor(max(t1 - t0, 0.0) * STATUS_HZ)) + 1) / STATUS_HZ
    ticks = np.unique(np.concatenate([ticks, [t1], [] if abort_s is None else [abort_s]]))
    stamps = us(ticks)
    status = _empty("vehicle_status", ticks.size)
    status["timestamp"] = stamps
    status["armed_time"] = stamps[0]
    status["nav_state_timestamp"] = stamps[0]
    status["arming_state"] = ARMING_STATE_ARMED
    status["nav_state"] = NAV_STATE_OFFBOARD
    status["nav_state_user_intention"] = NAV_STATE_OFFBOARD
    status["vehicle_type"] = 1  # rotary wing
    armed = _empty("actuator_armed", ticks.size)
    armed["timestamp"] = stamps
    armed["armed"] = True
    armed["ready_to_arm"] = True
    if abort_s is not None:
        armed["manual_lockdown"] = ticks >= abort_s
    return [ULogTopic("vehicle_status", status), ULogTopic("actuator_armed", armed)]


def mode_message(mode_text: str) -> str:
    """The logged string written at a mode switch."""
    return f"DuctAM mode: {mode_text}"


def _logged_messages(events: pd.DataFrame | None, result: SimResult) -> tuple[ULogMessage, ...]:
    if events is None or not len(events):
        return ()
    us = ulog_us(result.clocks, events["t"].to_numpy(np.float64), "fcu events")
    logged = {(int(us[i]), str(row.text)) for i, row in enumerate(events.itertuples(index=False))
              if str(row.kind) != "mode"}
    out: list[ULogMessage] = []
    for i, row in enumerate(events.itertuples(index=False)):
        kind, level, text = str(row.kind), str(row.level or "info"), str(row.text)
        if kind == "mode":
            if (int(us[i]), mode_message(text)) not in logged:
                out.append(ULogMessage(int(us[i]), mode_message(text), LogLevel.INFO))
        else:
            out.append(ULogMessage(int(us[i]), text, LogLevel.from_name(level or "info")))
    return tuple(out)


def _parameters(vehicle: VehicleParams) -> Mapping[str, int | float]:
    params: dict[str, int | float] = {"SYS_AUTOSTART": 4001, "MAV_TYPE": 2,
                                      "SDLOG_PROFILE": 1, "MPC_XY_VEL_MAX": 2.0,
                                      "DUCT_PWM_CENTER": round(vehicle.duct_pwm_center_us)}
    for j, ch in enumerate(_channels(vehicle)):
        params[f"PWM_MAIN_MIN{ch + 1}"] = round(vehicle.pwm_min_us)
        params[f"PWM_MAIN_MAX{ch + 1}"] = round(vehicle.pwm_max_us)
        params[f"PWM_MAIN_FUNC{ch + 1}"] = _MOTOR1 + j
    return MappingProxyType(dict(sorted(params.items())))


def flight_ulog(result: SimResult) -> ULogLog:
    """The ULog content of ``result.recording.fcu`` (see the module docstring).

    Raises:
        SimError: a sample time before PX4 boot or not finite, bad channel settings, or mode
            events whose text is not ``duct`` / ``quad``.
    """
    fcu = result.recording.fcu
    vehicle = result.truth.meta.vehicle
    body = result.truth.meta.vehicle_body
    clocks = result.clocks
    topics: list[ULogTopic] = []

    def us_of(s: Stream) -> npt.NDArray[np.uint64]:
        return ulog_us(clocks, _t(s), f"fcu {s.kind.value}")

    pos = find_stream(fcu, StreamKind.POSITION, body)
    att = find_stream(fcu, StreamKind.ATTITUDE, body)
    if pos is not None:
        topics.append(ULogTopic("vehicle_local_position", _local_position(pos, att, us_of(pos))))
    if att is not None:
        topics.append(ULogTopic("vehicle_attitude", _attitude(att, us_of(att))))
    aref = find_stream(fcu, StreamKind.ATTITUDE_REFERENCE)
    if aref is not None:
        topics.append(ULogTopic("vehicle_attitude_setpoint",
                                _attitude_setpoint(aref, us_of(aref))))
    ref = find_stream(fcu, StreamKind.REFERENCE)
    if ref is not None:
        topics.append(ULogTopic("trajectory_setpoint", _trajectory_setpoint(ref, us_of(ref))))
    rates = find_stream(fcu, StreamKind.ANGULAR_VELOCITY, body)
    if rates is not None:
        topics.append(ULogTopic("vehicle_angular_velocity",
                                _angular_velocity(rates, us_of(rates))))
    acc = find_stream(fcu, StreamKind.ACCELERATION, body)
    gyro = rates
    if acc is None:
        acc = find_stream(result.recording.imu, StreamKind.ACCELERATION)
        gyro = find_stream(result.recording.imu, StreamKind.ANGULAR_VELOCITY) or rates
    if acc is not None:
        topics.append(ULogTopic("sensor_combined", _sensor_combined(acc, gyro, us_of(acc))))
    act = find_stream(fcu, StreamKind.ACTUATORS)
    if act is not None:
        topics.append(ULogTopic("actuator_outputs", _actuator_outputs(act, us_of(act), vehicle)))
    rpm = find_stream(fcu, StreamKind.RPM)
    if rpm is not None:
        topics.append(ULogTopic("esc_status", _esc_status(rpm, us_of(rpm), vehicle)))

    ev_stream = find_stream(fcu, StreamKind.EVENTS)
    events = ev_stream.data if ev_stream is not None else None
    spans = [(float(s.data["t"].iloc[0]), float(s.data["t"].iloc[-1]))
             for s in fcu if s.samples and s.kind is not StreamKind.EVENTS]
    if spans:
        t0, t1 = min(a for a, _ in spans), max(b for _, b in spans)
        timeline = _mode_timeline(events, result.mode, t0, t1)
        if timeline.t.size:
            mode = _empty(DUCTAM_MODE_TOPIC, timeline.t.size)
            mode["timestamp"] = ulog_us(clocks, timeline.t, "fcu mode")
            mode["mode"] = timeline.mode
            topics.append(ULogTopic(DUCTAM_MODE_TOPIC, mode))
        topics += _status_topics(t0, t1, _abort_time(events),
                                 lambda t: ulog_us(clocks, t, "fcu status"))

    info: dict[str, str | int | float] = {
        "sys_name": "DuctAM", "ver_hw": "DUCTAM_SIM", "ver_sw": f"ductam-logs-{__version__}",
        "ver_sw_release": 0x010F0000, "sys_os_name": "ductam-sim", "sys_toolchain": "numpy",
        "ver_data_format": 1, "sys_mcu": "simulated",
    }
    messages = _logged_messages(events, result)
    stamps = [int(t.data["timestamp"].min()) for t in topics if t.data.size]
    stamps += [m.timestamp_us for m in messages]
    return ULogLog(
        formats=PX4_FORMATS, topics=tuple(topics), info=MappingProxyType(info),
        parameters=_parameters(vehicle), messages=messages,
        start_us=min(stamps) if stamps else clocks.ulog_boot_us_at_t0,
    )


def write_flight_ulog(result: SimResult, path: Path) -> Path:
    """Write :func:`flight_ulog` of ``result`` to ``path`` (atomically); returns ``path``."""
    return write_ulog(path, flight_ulog(result))
