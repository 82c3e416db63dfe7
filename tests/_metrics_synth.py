"""Synthetic, physically consistent trials for the metrics tests (built in code, analytic).

The vehicle flies a figure-8 in duct mode (pitch 0; roll and the ducts make the horizontal
force, Eq. 12), optionally pushing against an object with a known external force pulse. The
rotor and duct RPMs are the exact inverse of the thrust model of ``VehicleParams``, the IMU's
specific force is exact, so ``F_ext = m a - (R F_b + m g)`` recovers the pulse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ductam_logs.model.frames import quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import (
    Mode,
    SourceInfo,
    Stream,
    Task,
    Trial,
    TrialMeta,
    VehicleParams,
)

G = 9.81


@dataclass(frozen=True)
class Pulse:
    """A horizontal external force (world x, N) applied over [start_s, end_s], with ramps."""

    start_s: float
    end_s: float
    force_n: float
    ramp_s: float = 0.05

    def at(self, t: np.ndarray) -> np.ndarray:
        up = np.clip((t - self.start_s) / self.ramp_s, 0, 1)
        down = np.clip((self.end_s - t) / self.ramp_s, 0, 1)
        return self.force_n * np.minimum(up, down)


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


def figure8_position(t: np.ndarray, period_s: float = 12.0) -> np.ndarray:
    """(N, 3) position: climb to 1 m in the first 3 s, then a 3.2 x 1.6 m figure-8 (smooth)."""
    w = 2 * np.pi / period_s
    # phase time: 0 until 3 s, then the speed ramps in smoothly over 2 s (C2: no kink)
    u = np.clip((t - 3.0) / 2.0, 0.0, 1.0)
    tau = np.where(t < 5.0, 2.0 * (2.5 * u**4 - 3 * u**5 + u**6), 1.0 + (t - 5.0))
    return np.stack([1.6 * np.sin(w * tau), 0.8 * np.sin(2 * w * tau),
                     _smoothstep(t / 3.0)], axis=1)


def figure8(t: np.ndarray, period_s: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """Position (N, 3) and acceleration (N, 3, central differences at 1 ms) of the path."""
    h = 1e-3
    p = figure8_position(t, period_s)
    a = (figure8_position(t + h, period_s) - 2 * p + figure8_position(t - h, period_s)) / h**2
    return p, a


def synthetic_trial(
    duration_s: float = 30.0,
    pulse: Pulse | None = None,
    mocap_offset_s: float = 0.0,
    with_force_sensor: bool = False,
    rate_hz: float = 100.0,
    name: str = "synthetic",
) -> Trial:
    """A duct-mode figure-8 trial: flight log (fcu) + mocap; optional force sensor."""
    params = VehicleParams()
    m = params.mass_kg
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    p, a = figure8(t)
    f_ext = np.zeros_like(p)
    if pulse is not None:
        f_ext[:, 0] = pulse.at(t)
    # world force the propulsion must make: R F_b = m a - m g_vec - F_ext
    w_force = m * a + np.array([0.0, 0.0, m * G]) - f_ext
    roll = np.arctan2(-w_force[:, 1], w_force[:, 2])
    fz = np.hypot(w_force[:, 1], w_force[:, 2])
    fx = w_force[:, 0]
    q = quat_from_euler_zyx(roll, np.zeros_like(t), np.zeros_like(t))
    rotor = np.sqrt(fz / (4 * params.rotor_thrust_n_per_rpm2))
    duct = np.where(fx >= 0, np.sqrt(np.abs(fx) / (2 * params.duct_push_n_per_rpm2)),
                    -np.sqrt(np.abs(fx) / (2 * params.duct_pull_n_per_rpm2)))
    # IMU specific force f = R^T (a - g_vec), body FLU
    c, s = np.cos(roll), np.sin(roll)
    aw = a + np.array([0.0, 0.0, G])
    f_body = np.stack([aw[:, 0], c * aw[:, 1] + s * aw[:, 2], -s * aw[:, 1] + c * aw[:, 2]],
                      axis=1)
    ref_p, _ = figure8(t)
    fcu = "fcu"
    streams = [
        Stream(StreamKind.POSITION, "vehicle", make_frame(StreamKind.POSITION, t, {
            "x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}), fcu, "vehicle_local_position"),
        Stream(StreamKind.REFERENCE, "vehicle", make_frame(StreamKind.REFERENCE, t, {
            "x": ref_p[:, 0] + 0.05, "y": ref_p[:, 1], "z": ref_p[:, 2]}), fcu,
            "trajectory_setpoint"),
        Stream(StreamKind.ATTITUDE, "vehicle", make_frame(StreamKind.ATTITUDE, t, {
            "qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3],
            "roll": roll, "pitch": np.zeros_like(t), "yaw": np.zeros_like(t)}), fcu,
            "vehicle_attitude"),
        Stream(StreamKind.RPM, "vehicle", make_frame(StreamKind.RPM, t, {
            "rpm1": rotor, "rpm2": rotor, "rpm3": rotor, "rpm4": rotor,
            "rpm5": duct, "rpm6": duct}), fcu, "esc_status"),
        Stream(StreamKind.ACCELERATION, "vehicle", make_frame(StreamKind.ACCELERATION, t, {
            "ax": f_body[:, 0], "ay": f_body[:, 1], "az": f_body[:, 2]}), fcu, "sensor_combined"),
        Stream(StreamKind.EVENTS, "vehicle", make_frame(StreamKind.EVENTS, [0.0], {
            "kind": ["mode"], "level": ["info"], "text": ["duct"]}), fcu, "ductam_mode"),
    ]
    sources = [SourceInfo(fcu, "flight.ulg", "ulog", role="flight_log")]
    # mocap: 100 Hz on its own clock: t_mocap = t_true - mocap_offset_s
    tm = np.arange(0.0, duration_s - 1.0, 0.01)
    pm, _ = figure8(tm + mocap_offset_s)
    streams.append(Stream(StreamKind.POSITION, "vehicle", make_frame(StreamKind.POSITION, tm, {
        "x": pm[:, 0], "y": pm[:, 1], "z": pm[:, 2]}), "mocap", "DuctAM"))
    sources.append(SourceInfo("mocap", "mocap.csv", "vicon_csv", role="mocap"))
    if with_force_sensor:
        ff = np.zeros((t.size, 3))
        ff[:, 0] = pulse.at(t) if pulse is not None else 0.0
        streams.append(Stream(StreamKind.FORCE, "vehicle", make_frame(StreamKind.FORCE, t, {
            "fx": -ff[:, 0], "fy": ff[:, 1], "fz": ff[:, 2]}), "force", "load_cell"))
        sources.append(SourceInfo("force", "force.csv", "force_csv", role="onboard"))
    meta = TrialMeta(name=name, task=Task.FIGURE8, mode=Mode.DUCT, vehicle=params)
    return Trial(meta, tuple(sources), tuple(streams))
