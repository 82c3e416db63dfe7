"""Unit tests of the PX4 ULog parser on small logs built in code (tmp_path).

The logs are written by the tiny builder below (from PX4's "ULog File Format" spec) and
read back by our parser; where it matters, pyulog reading the same bytes is the reference.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from pyulog import ULog

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import FrameConvention, conversion_for
from ductam_logs.model.schema import StreamKind, column_names, make_frame
from ductam_logs.model.trial import VEHICLE, IssueKind, SourceData, Stream, VehicleParams
from ductam_logs.parsers import PARSERS, detect
from ductam_logs.parsers.base import ParseOptions, file_digest
from ductam_logs.parsers.ulog.parser import ULogParser
from ductam_logs.parsers.ulog.topics import ULogContext

# --------------------------------------------------------------------------- the ULog builder

_CODES = {
    "int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
    "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
    "bool": "?", "char": "c",
}


def _msg(kind: str, body: bytes) -> bytes:
    return struct.pack("<HB", len(body), ord(kind)) + body


@dataclass
class ULogBytes:
    """Header, B flags, F formats, I info, A add-logged, D data, L logging, O dropouts.

    Values not given are written as zeros; array fields take sequences, nested-type arrays
    take sequences of dicts.
    """

    start_us: int = 1_000_000
    incompat_flags: int = 0
    formats: dict[str, list[tuple[str, int, str]]] = field(default_factory=dict)
    defs: list[bytes] = field(default_factory=list)
    body: list[bytes] = field(default_factory=list)
    ids: dict[int, str] = field(default_factory=dict)

    def format(self, name: str, spec: str) -> ULogBytes:
        fields: list[tuple[str, int, str]] = []
        for part in filter(None, (p.strip() for p in spec.split(";"))):
            type_str, fname = part.split(" ")
            if "[" in type_str:
                base, count = type_str[:-1].split("[")
                fields.append((base, int(count), fname))
            else:
                fields.append((type_str, 0, fname))
        self.formats[name] = fields
        text = name + ":" + "".join(f"{t}{f'[{n}]' if n else ''} {f};" for t, n, f in fields)
        self.defs.append(_msg("F", text.encode()))
        return self

    def info(self, key: str, value: str) -> ULogBytes:
        k = f"char[{len(value)}] {key}".encode()
        self.defs.append(_msg("I", bytes([len(k)]) + k + value.encode()))
        return self

    def add(self, name: str, multi_id: int = 0) -> int:
        msg_id = len(self.ids)
        self.ids[msg_id] = name
        self.body.append(_msg("A", struct.pack("<BH", multi_id, msg_id) + name.encode()))
        return msg_id

    def _pack(self, type_name: str, values: Mapping[str, Any]) -> bytes:
        out = b""
        for t, count, fname in self.formats[type_name]:
            value = values.get(fname)
            n = max(count, 1)
            items: Sequence[Any] = ([None] * n if value is None
                                    else (value if count else [value]))
            for i in range(n):
                item = items[i] if i < len(items) else None
                if t in _CODES:
                    out += struct.pack("<" + _CODES[t], 0 if item is None else item)
                else:
                    out += self._pack(t, item or {})
        return out

    def data(self, msg_id: int, **values: Any) -> ULogBytes:
        payload = self._pack(self.ids[msg_id], values)
        self.body.append(_msg("D", struct.pack("<H", msg_id) + payload))
        return self

    def log(self, level: str, timestamp_us: int, text: str) -> ULogBytes:
        self.body.append(_msg("L", struct.pack("<BQ", ord(level), timestamp_us) + text.encode()))
        return self

    def dropout(self, duration_ms: int) -> ULogBytes:
        self.body.append(_msg("O", struct.pack("<H", duration_ms)))
        return self

    def raw(self, blob: bytes) -> ULogBytes:
        self.body.append(blob)
        return self

    def build(self) -> bytes:
        header = b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", self.start_us)
        flags = _msg("B", bytes(8) + bytes([self.incompat_flags]) + bytes(7) + bytes(24))
        return header + flags + b"".join(self.defs) + b"".join(self.body)

    def write(self, path: Path) -> Path:
        path.write_bytes(self.build())
        return path


# --------------------------------------------------------------------------- helpers

FMT = {
    "vehicle_local_position": "uint64_t timestamp;float x;float y;float z;float vx;float vy;"
                              "float vz;float heading",
    "vehicle_attitude": "uint64_t timestamp;float[4] q",
    "vehicle_angular_velocity": "uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz",
    "sensor_combined": "uint64_t timestamp;float[3] gyro_rad;"
                       "int32_t accelerometer_timestamp_relative;float[3] accelerometer_m_s2",
}


def quat_ned(roll: float, pitch: float, yaw: float) -> list[float]:
    """(w, x, y, z) of ZYX Euler angles, written out (independent of the package)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def parse(path: Path, **options: Any) -> SourceData:
    return ULogParser().parse(path, ParseOptions(**options))


def only(data: SourceData, kind: StreamKind, topic: str | None = None) -> Stream:
    found = [s for s in data.streams if s.kind is kind and (topic is None or s.topic == topic)]
    assert len(found) == 1, [(s.kind, s.topic) for s in data.streams]
    return found[0]


def issues_of(data: SourceData, kind: IssueKind) -> list[Any]:
    return [i for i in data.issues if i.kind is kind]


def motion_log(start_us: int = 5_000_000) -> ULogBytes:
    """Position, attitude, body rates and IMU at known NED values."""
    b = ULogBytes(start_us=start_us)
    for name, spec in FMT.items():
        b.format(name, spec)
    b.info("sys_name", "PX4").info("ver_hw", "TEST_HW")
    pos, att = b.add("vehicle_local_position"), b.add("vehicle_attitude")
    rates, imu = b.add("vehicle_angular_velocity"), b.add("sensor_combined")
    for k in range(5):
        t = start_us + 10_000 * (k + 1)
        b.data(pos, timestamp=t, x=1.0 + k, y=2.0, z=-3.0, vx=0.5, vy=-0.25, vz=0.125)
        b.data(att, timestamp=t + 1, q=quat_ned(0.1, 0.2, 0.3))
        b.data(rates, timestamp=t + 2, timestamp_sample=t, xyz=[0.1, 0.2, 0.3])
        b.data(imu, timestamp=t + 3, accelerometer_timestamp_relative=-500,
               accelerometer_m_s2=[1.0, 2.0, -9.81])
    return b


# --------------------------------------------------------------------------- detection, errors

def test_registered_and_sniffs_magic_whatever_the_suffix(tmp_path: Path) -> None:
    assert isinstance(PARSERS["ulog"], ULogParser)
    csv_named = motion_log().write(tmp_path / "flight.csv")
    assert ULogParser().sniff(csv_named)
    assert detect(csv_named).name == "ulog"
    assert only(parse(csv_named), StreamKind.POSITION).samples == 5


@pytest.mark.parametrize("content, reason", [
    (b"", "empty"),
    (b"time,x\n0,1\n", "not a ULog"),
    (bytes(range(256)) * 4, "not a ULog"),
    (b"ULog\x01\x12\x35\x01\x00", "header cut short"),
])
def test_unreadable_files_raise_one_line_parse_error(tmp_path: Path, content: bytes,
                                                     reason: str) -> None:
    path = tmp_path / "bad.ulg"
    path.write_bytes(content)
    assert not ULogParser().sniff(path) or content.startswith(b"ULog")
    with pytest.raises(ParseError) as err:
        parse(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and reason in message and "\n" not in message


def test_unknown_incompatible_flag_is_a_parse_error(tmp_path: Path) -> None:
    from pyulog.exceptions import ULogIncompatibleFlagException

    path = motion_log().write(tmp_path / "x.ulg")
    raw = bytearray(path.read_bytes())
    raw[16 + 3 + 8] = 0x02  # incompat_flags[0] bit 1: unknown to the format's version 1
    path.write_bytes(bytes(raw))
    with pytest.raises(ParseError, match="cannot read it: unknown incompatible flag") as err:
        parse(path)
    assert err.value.__cause__ is not None
    with pytest.raises(ULogIncompatibleFlagException):  # the reference refuses it too
        ULog(str(path))


def test_a_format_that_contains_itself_is_a_parse_error(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_attitude", "uint64_t timestamp;vehicle_attitude inner")
    b.add("vehicle_attitude")
    with pytest.raises(ParseError, match="contains itself"):
        parse(b.write(tmp_path / "rec.ulg"))


# --------------------------------------------------------------------------- clock and frames

def test_default_clock_starts_at_log_start_and_keeps_every_sample(tmp_path: Path) -> None:
    path = motion_log(start_us=5_000_000).write(tmp_path / "m.ulg")
    data = parse(path)
    att = only(data, StreamKind.ATTITUDE)
    ref = ULog(str(path)).get_dataset("vehicle_attitude").data["timestamp"]
    np.testing.assert_allclose(att.data["t"], (ref.astype(float) - 5e6) * 1e-6, atol=1e-12)
    assert att.clock.source_clock == "px4_boot_us"
    assert att.clock.offset_s == pytest.approx(-5.0)
    assert data.info.clock == att.clock
    acc = only(data, StreamKind.ACCELERATION)  # timestamp + accelerometer_timestamp_relative
    np.testing.assert_allclose(acc.data["t"], att.data["t"] + (2 - 500) * 1e-6, atol=1e-12)


def test_clock_offset_option_is_applied_to_boot_seconds(tmp_path: Path) -> None:
    path = motion_log(start_us=5_000_000).write(tmp_path / "m.ulg")
    pos = only(parse(path, clock_offset_s=-2.0), StreamKind.POSITION)
    np.testing.assert_allclose(pos.data["t"], 5.0 + 0.01 * np.arange(1, 6) - 2.0, atol=1e-9)
    assert pos.clock.offset_s == -2.0


def test_ned_flip_default_negates_pitch_and_yaw_and_flips_vectors(tmp_path: Path) -> None:
    data = parse(motion_log().write(tmp_path / "m.ulg"))
    att = only(data, StreamKind.ATTITUDE).data
    np.testing.assert_allclose(att[["roll", "pitch", "yaw"]].to_numpy(),
                               np.tile([0.1, -0.2, -0.3], (5, 1)), atol=1e-6)
    pos = only(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["y", "z", "vx", "vy", "vz"]].iloc[0], [-2, 3, 0.5, 0.25,
                                                                          -0.125], atol=1e-7)
    np.testing.assert_allclose(pos["x"], 1.0 + np.arange(5))
    w = only(data, StreamKind.ANGULAR_VELOCITY).data
    np.testing.assert_allclose(w[["wx", "wy", "wz"]].iloc[0], [0.1, -0.2, -0.3], atol=1e-7)
    a = only(data, StreamKind.ACCELERATION).data
    np.testing.assert_allclose(a[["ax", "ay", "az"]].iloc[0], [1.0, -2.0, 9.81], atol=1e-5)
    assert data.info.details["frame"] == "ned_flip"


def test_ned_to_enu_swaps_axes_and_gives_yaw_pi_half_minus_ned_yaw(tmp_path: Path) -> None:
    data = parse(motion_log().write(tmp_path / "m.ulg"), frame=FrameConvention.NED_TO_ENU)
    att = only(data, StreamKind.ATTITUDE).data
    np.testing.assert_allclose(att[["roll", "pitch", "yaw"]].iloc[0],
                               [0.1, -0.2, math.pi / 2 - 0.3], atol=1e-6)
    pos = only(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["x", "y", "z"]].iloc[0], [2.0, 1.0, 3.0], atol=1e-7)
    w = only(data, StreamKind.ANGULAR_VELOCITY).data
    np.testing.assert_allclose(w[["wx", "wy", "wz"]].iloc[0], [0.1, -0.2, -0.3], atol=1e-7)


def test_position_samples_flagged_invalid_are_kept_and_counted(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_local_position", "uint64_t timestamp;float x;float y;float z;"
             "bool xy_valid;bool z_valid")
    pos = b.add("vehicle_local_position")
    for k, (xy, z) in enumerate([(0, 0), (1, 0), (1, 1), (1, 1)]):
        b.data(pos, timestamp=1_000_000 + k, x=float(k), xy_valid=xy, z_valid=z)
    data = parse(b.write(tmp_path / "v.ulg"))
    assert only(data, StreamKind.POSITION).samples == 4
    flagged = issues_of(data, IssueKind.OTHER)
    assert len(flagged) == 1 and flagged[0].count == 2
    assert "xy_valid false in 1, z_valid false in 2 of 4" in flagged[0].message


def test_backwards_timestamps_are_sorted_and_reported(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_attitude", FMT["vehicle_attitude"])
    att = b.add("vehicle_attitude")
    for k, t in enumerate([1_000_000, 1_000_300, 1_000_100, 1_000_200]):
        b.data(att, timestamp=t, q=quat_ned(0.0, 0.0, 0.1 * k))
    data = parse(b.write(tmp_path / "back.ulg"))
    frame = only(data, StreamKind.ATTITUDE).data
    np.testing.assert_allclose(frame["t"], [0.0, 1e-4, 2e-4, 3e-4], atol=1e-12)
    np.testing.assert_allclose(frame["yaw"], [0.0, -0.2, -0.3, -0.1], atol=1e-6)
    back = issues_of(data, IssueKind.NON_MONOTONIC)
    assert len(back) == 1 and back[0].count == 1


def test_attitude_quaternions_are_unit_and_nan_ones_are_counted(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_attitude", FMT["vehicle_attitude"])
    att = b.add("vehicle_attitude")
    for k in range(6):
        q = [math.nan] * 4 if k in (1, 4) else ([0.0] * 4 if k == 2 else quat_ned(0, 0, k))
        b.data(att, timestamp=1_000_000 + k, q=q)
    data = parse(b.write(tmp_path / "q.ulg"))
    frame = only(data, StreamKind.ATTITUDE).data
    q = frame[["qw", "qx", "qy", "qz"]].to_numpy()
    assert len(frame) == 6
    ok = np.isfinite(q).all(axis=1)
    np.testing.assert_array_equal(ok, [True, False, False, True, False, True])
    np.testing.assert_allclose(np.linalg.norm(q[ok], axis=1), 1.0, atol=1e-12)
    gaps = issues_of(data, IssueKind.GAP)
    assert len(gaps) == 1 and gaps[0].count == 3 and gaps[0].stream == "attitude"


# --------------------------------------------------------------------------- setpoints

NEW_TSP = ("uint64_t timestamp;float[3] position;float[3] velocity;float[3] acceleration;"
           "float[3] jerk;float yaw;float yawspeed")
OLD_TSP = ("uint64_t timestamp;float x;float y;float z;float yaw;float yawspeed;float vx;"
           "float vy;float vz;float acc_x;float acc_y;float acc_z;float[3] thrust")


def _setpoint_log(layout: str, topic: str = "trajectory_setpoint") -> ULogBytes:
    b = ULogBytes()
    b.format(topic, NEW_TSP if layout == "new" else OLD_TSP)
    sp = b.add(topic)
    for k in range(3):
        pos, vel, acc = [1.0 + k, 2.0, -3.0], [0.5, math.nan, 0.25], [0.1, 0.2, 0.3]
        if layout == "new":
            b.data(sp, timestamp=1_000_000 + 1000 * k, position=pos, velocity=vel,
                   acceleration=acc, yaw=0.5, yawspeed=0.1)
        else:
            b.data(sp, timestamp=1_000_000 + 1000 * k, x=pos[0], y=pos[1], z=pos[2], vx=vel[0],
                   vy=vel[1], vz=vel[2], acc_x=acc[0], acc_y=acc[1], acc_z=acc[2], yaw=0.5,
                   yawspeed=0.1)
    return b


@pytest.mark.parametrize("layout", ["new", "old"])
def test_trajectory_setpoint_old_and_new_fields_give_the_same_reference(
        tmp_path: Path, layout: str) -> None:
    ref = only(parse(_setpoint_log(layout).write(tmp_path / f"{layout}.ulg")),
               StreamKind.REFERENCE)
    assert ref.topic == "trajectory_setpoint"
    frame = ref.data
    np.testing.assert_allclose(frame["x"], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(frame[["y", "z", "vx", "vz", "ax", "ay", "az"]].iloc[0],
                               [-2.0, 3.0, 0.5, -0.25, 0.1, -0.2, -0.3], atol=1e-7)
    assert frame["vy"].isna().all()  # not commanded stays NaN
    np.testing.assert_allclose(frame["yaw"], -0.5, atol=1e-7)
    np.testing.assert_allclose(frame["yaw_rate"], -0.1, atol=1e-7)


def test_reference_yaw_with_ned_to_enu_is_pi_half_minus_ned_yaw(tmp_path: Path) -> None:
    path = _setpoint_log("new").write(tmp_path / "enu.ulg")
    frame = only(parse(path, frame=FrameConvention.NED_TO_ENU), StreamKind.REFERENCE).data
    np.testing.assert_allclose(frame["yaw"], math.pi / 2 - 0.5, atol=1e-7)
    np.testing.assert_allclose(frame["yaw_rate"], -0.1, atol=1e-7)
    np.testing.assert_allclose(frame[["x", "y", "z"]].iloc[0], [2.0, 1.0, 3.0], atol=1e-7)


def test_local_position_setpoint_is_the_reference_without_trajectory_setpoint(
        tmp_path: Path) -> None:
    b = _setpoint_log("old", topic="vehicle_local_position_setpoint")
    ref = only(parse(b.write(tmp_path / "lps.ulg")), StreamKind.REFERENCE)
    assert ref.topic == "vehicle_local_position_setpoint"
    np.testing.assert_allclose(ref.data["x"], [1.0, 2.0, 3.0])


def test_attitude_setpoint_quaternion_and_body_thrust(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_attitude_setpoint", "uint64_t timestamp;float roll_body;float pitch_body;"
             "float yaw_body;float[4] q_d;float[3] thrust_body")
    sp = b.add("vehicle_attitude_setpoint")
    b.data(sp, timestamp=1_000_100, q_d=quat_ned(0.0, 0.3, 0.0), thrust_body=[0.2, 0.0, -0.6])
    b.data(sp, timestamp=1_000_200, roll_body=0.1, pitch_body=0.0, yaw_body=0.0,
           q_d=[0.0] * 4, thrust_body=[-0.2, 0.0, -0.5])  # invalid q_d: Euler fallback
    frame = only(parse(b.write(tmp_path / "sp.ulg")), StreamKind.ATTITUDE_REFERENCE).data
    np.testing.assert_allclose(frame["pitch"], [-0.3, 0.0], atol=1e-6)
    np.testing.assert_allclose(frame["roll"], [0.0, 0.1], atol=1e-6)
    np.testing.assert_allclose(frame[["thrust_x", "thrust_z"]].to_numpy(),
                               [[0.2, 0.6], [-0.2, 0.5]], atol=1e-7)


# --------------------------------------------------------------------------- actuators, rpm

def test_pwm_outputs_are_normalized_rotors_0_1_ducts_signed(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("actuator_outputs", "uint64_t timestamp;uint32_t noutputs;float[16] output")
    out = b.add("actuator_outputs")
    b.data(out, timestamp=1_000_010, noutputs=8,
           output=[1000, 1500, 2000, 1250, 1500, 1250, 0, 0])
    b.data(out, timestamp=1_000_020, noutputs=5,
           output=[1100, 1100, 1100, 1100, 1750, 1750, 0, 0])
    frame = only(parse(b.write(tmp_path / "pwm.ulg")), StreamKind.ACTUATORS).data
    np.testing.assert_allclose(frame[["u1", "u2", "u3", "u4", "u5", "u6"]].iloc[0],
                               [0.0, 0.5, 1.0, 0.25, 0.0, -0.5])
    np.testing.assert_allclose(frame[["u1", "u5"]].iloc[1], [0.1, 0.5])
    assert math.isnan(frame["u6"].iloc[1])  # channel 6 beyond noutputs = 5


def test_pwm_channels_and_range_come_from_vehicle_params(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("actuator_outputs", "uint64_t timestamp;uint32_t noutputs;float[8] output")
    out = b.add("actuator_outputs")
    b.data(out, timestamp=1_000_010, noutputs=8,
           output=[1950, 1000, 1500, 1100, 1200, 1300, 1400, 1900])
    vehicle = VehicleParams(rotor_channels=(4, 5, 6, 7), duct_channels=(8, 1),
                            pwm_min_us=1100.0, pwm_max_us=1900.0, duct_pwm_center_us=1500.0)
    frame = only(parse(b.write(tmp_path / "pwm.ulg"), vehicle=vehicle),
                 StreamKind.ACTUATORS).data
    np.testing.assert_allclose(frame[["u1", "u2", "u3", "u4", "u5", "u6"]].iloc[0],
                               [0.0, 0.125, 0.25, 0.375, 1.0, 1.125])


def test_actuator_motors_pass_through_and_multi_instances_are_extra_streams(
        tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("actuator_motors", "uint64_t timestamp;uint16_t reversible_flags;float[12] control")
    b.format("actuator_outputs", "uint64_t timestamp;uint32_t noutputs;float[16] output")
    mot = b.add("actuator_motors")
    out0, out1 = b.add("actuator_outputs", 0), b.add("actuator_outputs", 1)
    nan = math.nan
    b.data(mot, timestamp=1_000_010, control=[0.1, 0.2, 0.3, 0.4, -0.5, 0.6] + [nan] * 6)
    for k in range(3):
        b.data(out0, timestamp=1_000_000 + k, noutputs=6, output=[1500] * 6)
    for k in range(2):
        b.data(out1, timestamp=1_000_000 + k, noutputs=6, output=[2000] * 6)
    data = parse(b.write(tmp_path / "mot.ulg"))
    motors = only(data, StreamKind.ACTUATORS, "actuator_motors").data
    np.testing.assert_allclose(motors[["u1", "u2", "u3", "u4", "u5", "u6"]].iloc[0],
                               [0.1, 0.2, 0.3, 0.4, -0.5, 0.6], atol=1e-7)
    assert only(data, StreamKind.ACTUATORS, "actuator_outputs").samples == 3
    second = only(data, StreamKind.ACTUATORS, "actuator_outputs[1]")
    assert second.samples == 2 and second.body == "vehicle"
    np.testing.assert_allclose(second.data["u1"], 1.0)


def _esc_log(size: int, rows: Sequence[tuple[int, Sequence[int]]]) -> ULogBytes:
    b = ULogBytes()
    b.format("esc_report", "uint64_t timestamp;int32_t esc_rpm;float esc_voltage;"
             "uint8_t[5] _padding0")
    b.format("esc_status", f"uint64_t timestamp;uint8_t esc_count;uint8_t[7] _padding0;"
             f"esc_report[{size}] esc")
    esc = b.add("esc_status")
    for k, (count, rpm) in enumerate(rows):
        b.data(esc, timestamp=1_000_000 + 1000 * k, esc_count=count,
               esc=[{"esc_rpm": r, "esc_voltage": 16.0} for r in rpm])
    return b


@pytest.mark.parametrize("size", [8, 12])
def test_esc_rpm_only_first_esc_count_valid_and_duct_sign_kept(tmp_path: Path,
                                                                size: int) -> None:
    rows = [(6, [3000, 3100, 3200, 3300, -2000, 2500, 777, 888]),
            (4, [3001, 3101, 3201, 3301, 999, 999, 999, 999])]
    data = parse(_esc_log(size, rows).write(tmp_path / "esc.ulg"))
    frame = only(data, StreamKind.RPM).data
    np.testing.assert_allclose(frame[["rpm1", "rpm2", "rpm3", "rpm4", "rpm5", "rpm6"]].iloc[0],
                               [3000, 3100, 3200, 3300, -2000, 2500])
    np.testing.assert_allclose(frame[["rpm1", "rpm4"]].iloc[1], [3001, 3301])
    assert frame[["rpm5", "rpm6"]].iloc[1].isna().all()  # beyond esc_count = 4


def test_esc_channels_beyond_the_logged_array_are_nan_and_reported(tmp_path: Path) -> None:
    rows = [(8, [1, 2, 3, 4, 5, 6, 7, 8])]
    vehicle = VehicleParams(duct_channels=(8, 9))
    data = parse(_esc_log(8, rows).write(tmp_path / "esc.ulg"), vehicle=vehicle)
    frame = only(data, StreamKind.RPM).data
    assert frame["rpm5"].iloc[0] == 8 and math.isnan(frame["rpm6"].iloc[0])
    assert any("[9]" in i.message for i in issues_of(data, IssueKind.MISSING))


@pytest.mark.parametrize("rows, reason", [
    ([(4, [0, 0, 0, 0, 5, 5, 5, 5])] * 3, "is 0"),
    ([(0, [100, 100, 100, 100, 0, 0, 0, 0])] * 3, "esc_count is 0"),
])
def test_all_zero_rpm_or_no_esc_means_no_rpm_stream_and_a_no_data_issue(
        tmp_path: Path, rows: list[tuple[int, list[int]]], reason: str) -> None:
    data = parse(_esc_log(8, rows).write(tmp_path / "esc.ulg"))
    assert not [s for s in data.streams if s.kind is StreamKind.RPM]
    no_data = [i for i in issues_of(data, IssueKind.NO_DATA) if i.stream == "rpm"]
    assert len(no_data) == 1 and reason in no_data[0].message and no_data[0].count == 3


# --------------------------------------------------------------------------- odometry

def test_odometry_new_layout_body_velocity_rotated_into_world(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_mocap_odometry", "uint64_t timestamp;uint64_t timestamp_sample;"
             "uint8_t pose_frame;float[3] position;float[4] q;uint8_t velocity_frame;"
             "float[3] velocity;float[3] angular_velocity")
    odo = b.add("vehicle_mocap_odometry")
    yaw = math.pi / 2  # facing east: body forward = NED y
    b.data(odo, timestamp=1_000_500, pose_frame=1, position=[1.0, 2.0, -1.0],
           q=quat_ned(0, 0, yaw), velocity_frame=3, velocity=[1.0, 0.0, 0.0])
    data = parse(b.write(tmp_path / "odo.ulg"))
    pos = only(data, StreamKind.POSITION, "vehicle_mocap_odometry").data
    np.testing.assert_allclose(pos[["x", "y", "z"]].iloc[0], [1.0, -2.0, 1.0], atol=1e-7)
    np.testing.assert_allclose(pos[["vx", "vy", "vz"]].iloc[0], [0.0, -1.0, 0.0], atol=1e-6)
    att = only(data, StreamKind.ATTITUDE, "vehicle_mocap_odometry").data
    assert att["yaw"].iloc[0] == pytest.approx(-yaw, abs=1e-6)
    assert not issues_of(data, IssueKind.UNITS)


def test_odometry_old_layout_and_unknown_frame_is_reported(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("vehicle_visual_odometry", "uint64_t timestamp;uint8_t local_frame;float x;"
             "float y;float z;float[4] q;float vx;float vy;float vz")
    odo = b.add("vehicle_visual_odometry")
    b.data(odo, timestamp=1_000_500, local_frame=2, x=1.0, y=2.0, z=-1.0,
           q=quat_ned(0, 0, 0), vx=0.0, vy=1.0, vz=0.0)
    data = parse(b.write(tmp_path / "odo.ulg"))
    pos = only(data, StreamKind.POSITION, "vehicle_visual_odometry").data
    np.testing.assert_allclose(pos[["x", "y", "z", "vy"]].iloc[0], [1.0, -2.0, 1.0, -1.0])
    assert any("OTHER" in i.message for i in issues_of(data, IssueKind.UNITS))


# --------------------------------------------------------------------------- events

def test_log_messages_modes_and_status_in_one_sorted_events_stream(tmp_path: Path) -> None:
    b = ULogBytes()
    b.format("ductam_mode", "uint64_t timestamp;uint8_t mode")
    b.format("vehicle_status", "uint64_t timestamp;uint8_t nav_state;uint8_t arming_state")
    mode, status = b.add("ductam_mode"), b.add("vehicle_status")
    for k, m in enumerate([0, 0, 1, 1, 0]):
        b.data(mode, timestamp=1_000_000 + 100_000 * k, mode=m)
    b.data(status, timestamp=1_050_000, nav_state=2, arming_state=1)
    b.data(status, timestamp=1_150_000, nav_state=2, arming_state=2)
    b.log("6", 1_120_000, "\x1b[32mReady for takeoff!\x1b[0m\t")
    b.log("4", 1_010_000, "Preflight: <GPS> fix too low")
    b.log("3", 1_030_000, "crash")
    b.log("7", 1_040_000, "dbg")
    data = parse(b.write(tmp_path / "ev.ulg"))
    ev = only(data, StreamKind.EVENTS)
    assert ev.body == ""
    frame = ev.data
    assert frame["t"].is_monotonic_increasing
    modes = frame[frame["kind"] == "mode"]
    assert list(modes["text"]) == ["quad", "duct", "quad"]
    np.testing.assert_allclose(modes["t"], [0.0, 0.2, 0.4])
    logs = frame[frame["kind"] == "log"]
    assert list(logs["level"]) == ["warning", "error", "debug", "info"]
    assert list(logs["text"]) == ["Preflight: <GPS> fix too low", "crash", "dbg",
                                  "Ready for takeoff!"]
    info = list(frame.loc[frame["kind"] == "info", "text"])
    assert info == ["nav_state 2 (POSCTL)", "disarmed", "armed"]


# --------------------------------------------------------------------------- data quality

def test_dropouts_become_issues_with_their_duration(tmp_path: Path) -> None:
    b = motion_log(start_us=1_000_000)
    b.dropout(26).dropout(31)
    data = parse(b.write(tmp_path / "d.ulg"))
    drops = issues_of(data, IssueKind.DROPOUT)
    assert [d.duration_s for d in drops] == [0.026, 0.031]
    assert all("57 ms in total" in d.message for d in drops)
    assert data.info.details["dropouts"] == "2" and data.info.details["dropout_total_ms"] == "57"


@pytest.mark.parametrize("cut", [1, 5, 20])
def test_truncated_file_keeps_what_precedes_and_warns(tmp_path: Path, cut: int) -> None:
    b = motion_log()
    last = len(b.body[-1])  # the last message: one sensor_combined sample
    path = tmp_path / "cut.ulg"
    path.write_bytes(b.build()[:-cut])
    data = parse(path)
    reference = ULog(str(path)).get_dataset("sensor_combined")
    acc = only(data, StreamKind.ACCELERATION)
    assert acc.samples == len(reference.data["timestamp"]) == 4  # the cut message is lost
    assert only(data, StreamKind.POSITION).samples == 5
    truncated = issues_of(data, IssueKind.TRUNCATED)
    assert len(truncated) == 1 and f"last {last - cut} bytes" in truncated[0].message
    assert data.info.details["truncated_bytes"] == str(last - cut)


def test_complete_file_is_not_reported_truncated(tmp_path: Path) -> None:
    data = parse(motion_log().write(tmp_path / "ok.ulg"))
    assert not issues_of(data, IssueKind.TRUNCATED)
    assert not issues_of(data, IssueKind.CORRUPTION)


def test_junk_inside_the_data_is_corruption_and_the_rest_is_read(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    b = motion_log()
    pos = 0  # msg id of vehicle_local_position in motion_log
    b.raw(b"\x00\x00\x00\xff\xff" * 3)
    b.data(pos, timestamp=9_000_000, x=9.0)
    data = parse(b.write(tmp_path / "junk.ulg"))
    assert issues_of(data, IssueKind.CORRUPTION)
    assert only(data, StreamKind.POSITION).samples >= 5
    assert capsys.readouterr().out == ""  # nothing is printed


def test_parses_in_threads_leave_stdout_alone(tmp_path: Path) -> None:
    import sys
    from concurrent.futures import ThreadPoolExecutor

    b = ULogBytes()
    b.format("sensor_combined", FMT["sensor_combined"])
    imu = b.add("sensor_combined")
    for k in range(20_000):  # long enough (~30 ms) for the parses to overlap in time
        b.data(imu, timestamp=1_000_000 + k)
    b.raw(b"\x00\x00\x00\xff\xff" * 3)  # junk: a corruption issue (pyulog printed here)
    path = b.write(tmp_path / "junk.ulg")
    stdout = sys.stdout
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: parse(path), range(8)))
    assert sys.stdout is stdout
    assert all(issues_of(r, IssueKind.CORRUPTION) for r in results)


def test_topic_logged_without_messages_is_no_data(tmp_path: Path) -> None:
    b = motion_log()
    b.format("esc_status", "uint64_t timestamp;uint8_t esc_count")
    b.add("esc_status")
    data = parse(b.write(tmp_path / "nd.ulg"))
    no_data = [i for i in issues_of(data, IssueKind.NO_DATA) if i.stream == "esc_status"]
    assert len(no_data) == 1 and "no messages" in no_data[0].message


def test_topic_without_timestamp_is_left_out_and_the_rest_is_read(tmp_path: Path) -> None:
    b = motion_log()
    b.format("esc_status", "uint8_t esc_count;float x")
    esc = b.add("esc_status")
    b.data(esc, esc_count=3, x=1.0)
    b.data(0, timestamp=9_000_000, x=9.0)
    path = b.write(tmp_path / "nots.ulg")
    data = parse(path)
    lost = [i for i in issues_of(data, IssueKind.SAMPLES_LOST) if i.stream == "esc_status"]
    assert len(lost) == 1 and lost[0].count == 1
    assert not [i for i in issues_of(data, IssueKind.NO_DATA) if i.stream == "esc_status"]
    assert not issues_of(data, IssueKind.CORRUPTION)
    # Deliberately unlike pyulog, which stops reading the data section at the first message
    # of a wanted topic without a uint64 timestamp (its timestamp read fails): such a topic
    # is malformed, not the bytes after it, so our reader keeps the later position message.
    assert len(ULog(str(path)).get_dataset("vehicle_local_position").data["timestamp"]) == 5
    assert only(data, StreamKind.POSITION).samples == 6


def test_header_only_log_has_no_streams_and_says_so(tmp_path: Path) -> None:
    path = ULogBytes().write(tmp_path / "empty.ulg")
    data = parse(path)
    assert data.streams == ()
    assert issues_of(data, IssueKind.MISSING)


# --------------------------------------------------------------------------- provenance

def test_source_info_defaults_options_and_digest(tmp_path: Path) -> None:
    path = motion_log().write(tmp_path / "fcu.ulg")
    data = parse(path)
    info = data.info
    assert (info.id, info.path, info.format, info.role) == ("fcu.ulg", str(path), "ulog",
                                                            "flight_log")
    assert (info.size_bytes, info.sha256) == file_digest(path)
    assert info.details["sys_name"] == "PX4" and info.details["ver_hw"] == "TEST_HW"
    assert info.details["start_timestamp_us"] == "5000000"
    assert info.details["appended_data"] == "false"
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in info.details.items())
    named = parse(path, source_id="fcu", role="onboard")
    assert (named.info.id, named.info.role) == ("fcu", "onboard")
    assert {s.source for s in named.streams} == {"fcu"}


def test_bodies_option_maps_topics_to_bodies(tmp_path: Path) -> None:
    data = parse(motion_log().write(tmp_path / "m.ulg"),
                 bodies={"vehicle_attitude": "imu_frame"})
    assert {s.kind: s.body for s in data.streams} == {
        StreamKind.POSITION: "vehicle", StreamKind.ATTITUDE: "imu_frame",
        StreamKind.ANGULAR_VELOCITY: "vehicle", StreamKind.ACCELERATION: "vehicle"}


def test_topics_option_limits_what_is_read(tmp_path: Path) -> None:
    data = parse(motion_log().write(tmp_path / "m.ulg"),
                 topics=("vehicle_attitude", "vehicle_attitude_groundtruth"))
    assert {s.kind for s in data.streams} == {StreamKind.ATTITUDE}
    assert [i for i in issues_of(data, IssueKind.OTHER)
            if "vehicle_attitude_groundtruth" in i.message]


# --------------------------------------------------------------------------- the project's writer

def test_reads_what_the_project_ulog_writer_writes(tmp_path: Path) -> None:
    writer = pytest.importorskip("ductam_logs.sim.writers.ulog")
    esc_t = np.dtype([("timestamp", "<u8"), ("esc_rpm", "<i4"), ("esc_voltage", "<f4")])
    esc = np.zeros(3, dtype=[("timestamp", "<u8"), ("esc_count", "u1"), ("esc", esc_t, (8,))])
    esc["timestamp"] = [2_000_000, 2_010_000, 2_020_000]
    esc["esc_count"] = 6
    esc["esc"]["esc_rpm"][:, :6] = [12000, 12100, 12200, 12300, -9000, 9500]
    mode = np.zeros(4, dtype=[("timestamp", "<u8"), ("mode", "u1")])
    mode["timestamp"] = [2_000_000, 2_500_000, 3_000_000, 3_500_000]
    mode["mode"] = [0, 1, 1, 0]
    att = np.zeros(2, dtype=[("timestamp", "<u8"), ("q", "<f4", (4,))])
    att["timestamp"] = [2_000_000, 2_004_000]
    att["q"] = quat_ned(0.0, 0.1, 0.0)
    path = writer.write_ulog_topics(
        tmp_path / "w.ulg", [("esc_status", esc), ("ductam_mode", mode), ("vehicle_attitude", att)],
        messages=[writer.ULogMessage(2_100_000, "contact", writer.LogLevel.WARNING)],
        dropouts=[writer.ULogDropout(2_010_000, 40)], nested_names={"esc": "esc_report"},
        start_us=2_000_000)
    data = parse(path)
    rpm = only(data, StreamKind.RPM).data
    np.testing.assert_array_equal(rpm[["rpm1", "rpm5", "rpm6"]].iloc[0], [12000, -9000, 9500])
    events = only(data, StreamKind.EVENTS).data
    assert list(events.loc[events["kind"] == "mode", "text"]) == ["quad", "duct", "quad"]
    assert list(events.loc[events["kind"] == "log", "level"]) == ["warning"]
    assert only(data, StreamKind.ATTITUDE).data["pitch"].iloc[0] == pytest.approx(-0.1, abs=1e-6)
    assert [i.duration_s for i in issues_of(data, IssueKind.DROPOUT)] == [0.04]


@pytest.mark.parametrize("kind", list(StreamKind))
def test_frames_equal_make_frame(kind: StreamKind) -> None:
    """Every kind: the stream the ULog builders make (one float64 block, or the direct text
    path) equals the constructor's stream of make_frame's frame, field by field."""
    names = column_names(kind)[1:]
    t_us = np.linspace(0.0, 1.0, 7) * 1e6
    text = np.array(["a", "<b>", "", "d", "e", "f", "g"], dtype=object)
    cols = {n: (text if kind in (StreamKind.EVENTS, StreamKind.MARKERS) and n in (
        "kind", "level", "text", "marker") else np.arange(7, dtype=np.float32) * (i + 1))
        for i, n in enumerate(names) if i % 2 == 0}
    ctx = ULogContext("log", conversion_for("ned_flip"), 0, 0.0, VehicleParams())
    built = ctx.stream(kind, "topic", t_us, cols)
    assert built.issues == ()
    (ours,) = built.streams
    t = ctx.trial_time(t_us)
    ref = Stream(kind, VEHICLE, make_frame(kind, t, cols), "log", "topic", ctx.clock)
    pd.testing.assert_frame_equal(ours.data, ref.data)
    for f in dataclasses.fields(Stream):
        if f.name != "data":
            assert getattr(ours, f.name) == getattr(ref, f.name), f.name
