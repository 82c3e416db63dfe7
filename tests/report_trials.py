"""Synthetic trials built in code for the report tests (analytic signals, no files)."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import numpy as np

from ductam_logs.model.frames import quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import (
    Clock,
    DataQualityIssue,
    IssueKind,
    Mode,
    SourceInfo,
    Stream,
    Task,
    Trial,
    TrialMeta,
)

#: Figure-8 (Bernoulli-free Lissajous) 3.2 x 1.6 m, period 10 s, two laps.
FIG8_A, FIG8_B, FIG8_PERIOD = 1.6, 0.8, 10.0


def _pose_streams(t: np.ndarray, xyz: np.ndarray, rpy: np.ndarray, source: str,
                  body: str = "vehicle", topic: str = "") -> tuple[Stream, Stream]:
    q = quat_from_euler_zyx(rpy[:, 0], rpy[:, 1], rpy[:, 2])
    pos = make_frame(StreamKind.POSITION, t, {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    att = make_frame(StreamKind.ATTITUDE, t, {
        "qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3],
        "roll": rpy[:, 0], "pitch": rpy[:, 1], "yaw": rpy[:, 2]})
    clock = Clock("csv_seconds", 0.0)
    return (Stream(StreamKind.POSITION, body, pos, source, topic or f"{body}/position", clock),
            Stream(StreamKind.ATTITUDE, body, att, source, topic or f"{body}/attitude", clock))


def _sources(*ids: str) -> tuple[SourceInfo, ...]:
    return tuple(SourceInfo(id=i, path=f"/data/{i}", format=i.split(".")[-1], role="flight_log",
                            clock=Clock("px4_boot_us", -12.5)) for i in ids)


def figure8(mode: Mode = Mode.DUCT, rate_hz: float = 100.0, laps: int = 2,
            name: str = "fig8", offset_m: float = 0.05, pitch_amp_rad: float = 0.02) -> Trial:
    """A figure-8 flown with a constant ``offset_m`` x error and a sinusoidal pitch."""
    t = np.arange(0.0, laps * FIG8_PERIOD, 1.0 / rate_hz)
    w = 2 * np.pi / FIG8_PERIOD
    ref_xyz = np.c_[FIG8_A * np.sin(w * t), FIG8_B * np.sin(2 * w * t), np.ones_like(t)]
    xyz = ref_xyz + np.array([offset_m, 0.0, 0.0])
    rpy = np.c_[0.01 * np.sin(w * t), pitch_amp_rad * np.sin(2 * w * t), np.zeros_like(t)]
    pos, att = _pose_streams(t, xyz, rpy, "flight.ulg")
    ref = Stream(StreamKind.REFERENCE, "vehicle", make_frame(StreamKind.REFERENCE, t, {
        "x": ref_xyz[:, 0], "y": ref_xyz[:, 1], "z": ref_xyz[:, 2]}), "flight.ulg",
        "trajectory_setpoint", Clock("px4_boot_us", -12.5))
    rpm = Stream(StreamKind.RPM, "vehicle", make_frame(StreamKind.RPM, t, {
        **{f"rpm{i}": np.full_like(t, 18000.0) for i in range(1, 5)},
        "rpm5": 5000 * np.sin(w * t), "rpm6": 5000 * np.sin(w * t)}), "flight.ulg", "esc_status")
    meta = TrialMeta(name=name, task=Task.FIGURE8, mode=mode)
    return Trial(meta, _sources("flight.ulg"), (pos, att, ref, rpm))


def rig(mode: Mode = Mode.DUCT, name: str = "rig-stand") -> Trial:
    """A thrust-stand trial: push ramp to 1367 g-f, then pull to 439 g-f."""
    t = np.arange(0.0, 12.0, 0.01)
    grams = np.interp(t, [0, 1, 4, 5, 6, 7, 10, 11, 12], [0, 0, 1367, 1367, 0, 0, -439, -439, 0])
    fx = grams * 9.80665 / 1000.0
    force = Stream(StreamKind.FORCE, "stand", make_frame(StreamKind.FORCE, t, {"fx": fx}),
                   "stand.csv", "force", Clock("csv_seconds", 0.0))
    rpy = np.c_[np.zeros_like(t), 0.002 * np.sin(t), np.zeros_like(t)]
    pos, att = _pose_streams(t, np.zeros((t.size, 3)), rpy, "flight.ulg")
    meta = TrialMeta(name=name, task=Task.FORCE_RIG, mode=mode, objects=("stand",))
    return Trial(meta, _sources("flight.ulg", "stand.csv"), (force, pos, att))


def cart(mode: Mode = Mode.DUCT, name: str = "cart-duct", contact: tuple[float, float] = (3.0, 9.2),
         subject: str = "cart", message: str = "contact detected") -> Trial:
    """A cart push: approach, contact ``contact`` (s), cart carried 2 m, ducts at 20k rpm."""
    t = np.arange(0.0, 12.0, 0.01)
    c0, c1 = contact
    x = np.interp(t, [0, c0, c1, 12], [0.0, 0.5, 2.5, 2.5])
    xyz = np.c_[x, np.zeros_like(t), np.ones_like(t)]
    rpy = np.c_[np.zeros_like(t), np.where((t > c0) & (t < c1), 0.017, 0.0), np.zeros_like(t)]
    pos, att = _pose_streams(t, xyz, rpy, "flight.ulg")
    duct = np.where((t > c0) & (t < c1), 20000.0, 2000.0)
    rpm = Stream(StreamKind.RPM, "vehicle", make_frame(StreamKind.RPM, t, {
        **{f"rpm{i}": np.full_like(t, 18000.0) for i in range(1, 5)},
        "rpm5": duct, "rpm6": duct}), "flight.ulg", "esc_status")
    cx = np.interp(t, [0, c0, c1, 12], [0.6, 0.6, 2.6, 2.6])
    obj_pos, obj_att = _pose_streams(t, np.c_[cx, np.zeros_like(t), np.full_like(t, 0.5)],
                                     np.zeros((t.size, 3)), "vicon.csv", body=subject,
                                     topic=subject)
    events = Stream(StreamKind.EVENTS, "vehicle", make_frame(StreamKind.EVENTS, [1.0, c0], {
        "kind": ["mode", "log"], "level": ["info", "warning"], "text": ["duct", message]}),
        "flight.ulg", "logged_messages")
    issue = DataQualityIssue(IssueKind.GAP, "vicon.csv", f"subject {subject} occluded", "position",
                             count=12, t_start_s=5.0, duration_s=0.12)
    meta = TrialMeta(name=name, task=Task.CART, mode=mode, objects=(subject,),
                     extra=MappingProxyType({"operator": "lab <b>A</b>"}))
    return Trial(meta, _sources("flight.ulg", "vicon.csv"),
                 (pos, att, rpm, obj_pos, obj_att, events), (issue,))


def write_trial_dir(trial: Trial, directory: Path, formats: tuple[str, ...] = ("ulog", "csv"),
                    scenario: str | None = None) -> Path:
    """Write a synthetic trial as real-format files (ULog + Vicon CSV) with the sim writers.

    Streams of source ``flight.ulg`` go to the flight log, those of ``vicon.csv`` to the mocap.
    """
    from ductam_logs.sim.result import Outcome, SimClocks, SimRecording, SimResult
    from ductam_logs.sim.writers import write_trial

    fcu = tuple(s for s in trial.streams if s.source == "flight.ulg")
    mocap = tuple(s for s in trial.streams if s.source == "vicon.csv")
    rig_streams = tuple(s for s in trial.streams if s.source == "stand.csv")
    subject = "DuctAM"
    result = SimResult(
        scenario or trial.meta.task.value, trial.meta.task, trial.meta.mode, 0, trial,
        SimRecording(fcu=fcu, mocap=mocap, imu=(), rig=rig_streams, vehicle_subject=subject),
        SimClocks(ulog_boot_us_at_t0=12_000_000, vicon_frame1_s=0.0,
                  mcap_wall_ns_at_t0=1_765_000_000_000_000_000),
        Outcome(scenario or trial.meta.task.value, trial.meta.mode, True, "synthetic"))
    return write_trial(result, directory, formats=formats)
