"""Synthetic SimResults with known streams, for the writer tests (and anyone's round trips).

``synthetic_result()`` builds a 5 s run whose every stream is an analytic function of time, on
the sim clock, with realistic clocks (PX4 boot offset, Vicon frame 1 time, wall-clock epoch).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ductam_logs.model.frames import quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import VEHICLE, Mode, Stream, Task, Trial, TrialMeta
from ductam_logs.sim.result import ContactTruth, Outcome, SimClocks, SimRecording, SimResult

CLOCKS = SimClocks(ulog_boot_us_at_t0=123_456_789, vicon_frame1_s=0.37,
                   mcap_wall_ns_at_t0=1_765_000_000_123_456_789, rig_start_s=0.5)
DURATION_S = 5.0
SUBJECT = "DuctAM"
OBJECT = "cart"


def grid(rate_hz: float, start: float = 0.0, end: float = DURATION_S) -> np.ndarray:
    n = int(np.floor((end - start) * rate_hz + 1e-9)) + 1
    return start + np.arange(n) / rate_hz


def euler(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """roll, pitch, yaw (rad): small tilts, yaw sweeping through +-pi (tests wrapping)."""
    return 0.05 * np.sin(1.3 * t), 0.1 * np.sin(0.7 * t) + 0.02, 3.0 * np.sin(0.4 * t)


def position(t: np.ndarray) -> dict[str, np.ndarray]:
    w = 2 * np.pi / 10
    return {"x": 1.6 * np.sin(w * t), "y": 0.8 * np.sin(2 * w * t), "z": 1.0 + 0.05 * t,
            "vx": 1.6 * w * np.cos(w * t), "vy": 1.6 * w * np.cos(2 * w * t),
            "vz": np.full_like(t, 0.05)}


def _pos_att(t: np.ndarray, body: str, source: str, offset: float = 0.0,
             ) -> tuple[Stream, Stream]:
    p = position(t)
    if offset:
        p = {k: (v + offset if k in "xyz" else v) for k, v in p.items()}
    r, pi, y = euler(t)
    q = quat_from_euler_zyx(r, pi, y)
    pos = Stream(StreamKind.POSITION, body, make_frame(StreamKind.POSITION, t, p), source)
    att = Stream(StreamKind.ATTITUDE, body, make_frame(
        StreamKind.ATTITUDE, t, {"qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3],
                                 "roll": r, "pitch": pi, "yaw": y}), source)
    return pos, att


def events_frame() -> pd.DataFrame:
    """Mode switches (the one at 2 s with its own log row, as the simulator writes), a contact
    and log rows of several levels."""
    return make_frame(StreamKind.EVENTS, [0.0, 2.0, 2.0, 3.0, 3.0, 4.2], {
        "kind": ["mode", "mode", "log", "contact", "log", "log"],
        "level": ["info", "info", "info", "info", "warning", "error"],
        "text": ["quad", "duct", "DuctAM mode: duct", "contact start: cart",
                 "contact force 3.2 N on cart", "ESC 5 over current"],
    })


def synthetic_result(with_rig: str | None = None, gap: bool = True,
                     duration_s: float = DURATION_S) -> SimResult:
    """A mixed-mode run (5 s by default); ``with_rig`` = ``"scale"`` / ``"stand"`` adds a rig
    stream."""
    end = duration_s
    t50, t100, t200, t20 = grid(50, 0, end), grid(100, 0, end), grid(200, 0, end), grid(20, 0, end)
    pos, _ = _pos_att(t50, VEHICLE, "fcu")
    _, att = _pos_att(t100, VEHICLE, "fcu")
    rates = Stream(StreamKind.ANGULAR_VELOCITY, VEHICLE, make_frame(
        StreamKind.ANGULAR_VELOCITY, t100,
        {"wx": 0.1 * np.sin(t100), "wy": -0.2 * np.cos(t100), "wz": 0.3 + 0 * t100}), "fcu")
    acc = Stream(StreamKind.ACCELERATION, VEHICLE, make_frame(
        StreamKind.ACCELERATION, t200,
        {"ax": 0.1 * np.sin(t200), "ay": -0.2 + 0 * t200, "az": 9.81 + 0.05 * np.cos(t200)}),
        "fcu")
    rp = position(t20)
    ref = Stream(StreamKind.REFERENCE, VEHICLE, make_frame(StreamKind.REFERENCE, t20, {
        **rp, "ax": -0.1 * np.sin(t20), "ay": 0.2 + 0 * t20, "az": 0 * t20,
        "yaw": euler(t20)[2], "yaw_rate": 1.2 * np.cos(0.4 * t20)}), "fcu")
    r, p, y = euler(t50)
    qd = quat_from_euler_zyx(r, p, y)
    aref = Stream(StreamKind.ATTITUDE_REFERENCE, VEHICLE, make_frame(
        StreamKind.ATTITUDE_REFERENCE, t50,
        {"qw": qd[:, 0], "qx": qd[:, 1], "qy": qd[:, 2], "qz": qd[:, 3], "roll": r, "pitch": p,
         "yaw": y, "thrust_x": 0.4 * np.sin(t50), "thrust_y": 0 * t50,
         "thrust_z": 0.55 + 0.01 * t50}), "fcu")
    u = {f"u{i}": 0.5 + 0.05 * i * np.sin(t50) for i in range(1, 5)}
    u |= {"u5": 0.6 * np.sin(t50), "u6": 0.6 * np.sin(t50)}
    act = Stream(StreamKind.ACTUATORS, VEHICLE, make_frame(StreamKind.ACTUATORS, t50, u), "fcu")
    rpm = {f"rpm{i}": 20000 + 1000 * i * np.sin(t50) for i in range(1, 5)}
    rpm |= {"rpm5": 30000 * np.sin(t50), "rpm6": 29000 * np.sin(t50)}
    rpms = Stream(StreamKind.RPM, VEHICLE, make_frame(StreamKind.RPM, t50, rpm), "fcu")
    events = Stream(StreamKind.EVENTS, VEHICLE, events_frame(), "fcu")
    fcu = (pos, att, rates, acc, ref, aref, act, rpms, events)

    tm = grid(100, CLOCKS.vicon_frame1_s, end)
    mpos, matt = _pos_att(tm, SUBJECT, "mocap")
    if gap:
        data = mpos.data.copy()
        data.loc[50:59, ["x", "y", "z"]] = np.nan
        mpos = Stream(StreamKind.POSITION, SUBJECT, data, "mocap")
    cpos = Stream(StreamKind.POSITION, OBJECT, make_frame(
        StreamKind.POSITION, tm, {"x": 2.5 + 0.1 * tm, "y": 0 * tm, "z": 0.3 + 0 * tm}), "mocap")
    catt = Stream(StreamKind.ATTITUDE, OBJECT, make_frame(
        StreamKind.ATTITUDE, tm, {"qw": 1 + 0 * tm, "qx": 0 * tm, "qy": 0 * tm, "qz": 0 * tm}),
        "mocap")
    mocap = (mpos, matt, cpos, catt)
    t400 = grid(400, 0, end)
    imu = (
        Stream(StreamKind.ACCELERATION, VEHICLE, make_frame(
            StreamKind.ACCELERATION, t400, {"ax": 0.3 * np.sin(t400), "ay": 0 * t400,
                                            "az": 9.8 + 0 * t400}), "imu"),
        Stream(StreamKind.ANGULAR_VELOCITY, VEHICLE, make_frame(
            StreamKind.ANGULAR_VELOCITY, t400, {"wx": 0.01 * t400, "wy": 0 * t400,
                                                "wz": -0.02 * t400}), "imu"),
    )
    rig: tuple[Stream, ...] = ()
    if with_rig:
        tr = grid(80, CLOCKS.rig_start_s, end)
        rig = (Stream(StreamKind.FORCE, with_rig, make_frame(
            StreamKind.FORCE, tr, {"fx": 13.0 * np.sin(tr), "tx": 0.02 * np.sin(tr)}), "rig"),)
    truth_pos, truth_att = _pos_att(t100, VEHICLE, "truth")
    truth = Trial(TrialMeta(name="synthetic", task=Task.CART, mode=Mode.MIXED,
                            objects=(OBJECT,)), sources=(), streams=(truth_pos, truth_att))
    outcome = Outcome(scenario="cart", mode=Mode.MIXED, success=True, reason="synthetic",
                      contacts=(ContactTruth(OBJECT, 3.0, 4.5, 3.1, 4.0),),
                      object_displacement_m=0.15, max_abs_pitch_rad=0.12)
    return SimResult(scenario="cart", task=Task.CART, mode=Mode.MIXED, seed=7, truth=truth,
                     recording=SimRecording(fcu=fcu, mocap=mocap, imu=imu, rig=rig,
                                            vehicle_subject=SUBJECT),
                     clocks=CLOCKS, outcome=outcome)
