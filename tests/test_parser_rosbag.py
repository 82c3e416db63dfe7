"""RosbagParser on bags written in tmp_path with the rosbags / mcap_ros2 writers."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_fixtures import NS, Msgs, make, write_ros2_mcap, write_rosbag1, write_rosbag2
from scipy.spatial.transform import Rotation

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind, SourceData, Stream, VehicleParams
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.registry import detect
from ductam_logs.parsers.ros.bag import RosbagParser
from ductam_logs.parsers.ros.typesys import msgdef_text, typestore

PARSER = RosbagParser()
M2 = Msgs(2)
VRPN = "/vrpn_client_node/DuctAM/pose"
CART = "/vrpn_client_node/cart/pose"
# a non-trivial unit quaternion (w, x, y, z): 30 deg yaw, 10 deg pitch
Q = tuple(Rotation.from_euler("ZYX", [30, 10, 0], degrees=True).as_quat(scalar_first=True))


def parse(path: Path, **kw: Any) -> SourceData:
    return PARSER.parse(path, ParseOptions(**kw))


def one(data: SourceData, kind: StreamKind, body: str | None = None,
        topic: str | None = None) -> Stream:
    found = [s for s in data.streams if s.kind is kind and (body is None or s.body == body)
             and (topic is None or s.topic == topic)]
    assert len(found) == 1, [(s.kind, s.body, s.topic) for s in data.streams]
    return found[0]


def issues(data: SourceData, kind: IssueKind) -> list[str]:
    return [i.message for i in data.issues if i.kind is kind]


def mocap_entries(m: Msgs, n: int = 20) -> list[tuple[str, Any, int]]:
    """DuctAM and cart poses at 100 Hz; header stamps 5 s + k/100, log times 2 ms later."""
    out = []
    for k in range(n):
        stamp = 5 * NS + k * NS // 100
        out.append((VRPN, m.pose_stamped(stamp, (1.0 + k, 2.0, 3.0), Q), stamp + 2_000_000))
        out.append((CART, m.pose_stamped(stamp, (4.0, 5.0, 0.5), (1, 0, 0, 0)),
                    stamp + 3_000_000))
    return out


# ------------------------------------------------------------------------ types
def test_typestore_registers_px4_and_mavros_types_for_both_ros_versions() -> None:
    for version in (1, 2):
        ts = typestore(version)
        for name in ("px4_msgs/msg/VehicleOdometry", "px4_msgs/msg/EscStatus",
                     "mavros_msgs/msg/ESCStatus", "mavros_msgs/msg/PositionTarget",
                     "mavros_msgs/msg/State", "mavros_msgs/msg/AttitudeTarget"):
            assert name in ts.fielddefs, (version, name)
    text = msgdef_text("mavros_msgs/msg/ESCStatus")
    assert "MSG: mavros_msgs/ESCStatusItem" in text and "int32 rpm" in text
    consts = dict((n, v) for n, _, v in typestore(2).fielddefs["mavros_msgs/msg/PositionTarget"][0])
    assert consts["IGNORE_YAW_RATE"] == 2048 and consts["FORCE"] == 512


def test_msgdef_text_is_readable_by_rosbags_from_an_mcap_ros2_file(tmp_path: Path) -> None:
    """What the simulator writer does: mcap_ros2 + our msgdef text; rosbags reads it back."""
    from rosbags.highlevel import AnyReader

    path = write_ros2_mcap(tmp_path / "sim.mcap", [
        ("/mavros/esc_status/status", M2.esc_status(k * NS, [100 * k, -5 * k]), k * NS)
        for k in range(1, 4)])
    with AnyReader([path]) as reader:
        rpms = [[e.rpm for e in reader.deserialize(raw, c.msgtype).esc_status]
                for c, _, raw in reader.messages()]
    assert rpms == [[100, -5], [200, -10], [300, -15]]


# ------------------------------------------------------------------------ sniff
def test_sniff_accepts_every_ros_storage_and_refuses_others(tmp_path: Path) -> None:
    entries = mocap_entries(M2, 2)
    d_mcap = write_rosbag2(tmp_path / "bag_mcap", entries, "mcap")
    d_sql = write_rosbag2(tmp_path / "bag_sql", entries, "sqlite3")
    bare = write_ros2_mcap(tmp_path / "bare.mcap", entries)
    ros1 = write_rosbag1(tmp_path / "one.bag", mocap_entries(Msgs(1), 2))
    for p in (d_mcap, d_sql, next(d_sql.glob("*.db3")), bare, ros1):
        assert PARSER.sniff(p), p
        assert detect(p) is not None and detect(p).name == "rosbag"
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"\x00garbage" * 10)
    (tmp_path / "plain").mkdir()
    assert not PARSER.sniff(junk) and not PARSER.sniff(tmp_path / "plain")
    assert not PARSER.sniff(tmp_path / "missing.bag")


# ------------------------------------------------------------------------ poses
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_vrpn_pose_stamped_to_position_and_attitude(tmp_path: Path, storage: str) -> None:
    data = parse(write_rosbag2(tmp_path / "bag", mocap_entries(M2), storage))
    pos = one(data, StreamKind.POSITION, "vehicle").data  # DuctAM is the project's vehicle
    att = one(data, StreamKind.ATTITUDE, "vehicle").data
    cart = one(data, StreamKind.POSITION, "cart").data
    assert len(pos) == len(att) == len(cart) == 20
    np.testing.assert_allclose(pos["x"], 1.0 + np.arange(20))
    np.testing.assert_allclose(pos[["y", "z"]].to_numpy(), [[2.0, 3.0]] * 20)
    assert pos[["vx", "vy", "vz"]].isna().all().all()
    q = att[["qw", "qx", "qy", "qz"]].to_numpy()
    np.testing.assert_allclose(q, np.tile(Q, (20, 1)), atol=1e-12)
    np.testing.assert_allclose(np.degrees(att[["yaw", "pitch", "roll"]].to_numpy()),
                               [[30.0, 10.0, 0.0]] * 20, atol=1e-9)
    # header stamps by default: 10 ms steps from the first stamp, which is t = 0
    np.testing.assert_allclose(pos["t"], np.arange(20) * 0.01, atol=1e-12)
    assert one(data, StreamKind.POSITION, "vehicle").clock.source_clock == "ros_header_stamp_ns"
    assert data.info.clock.offset_s == pytest.approx(-5.0)
    assert "PoseStamped 20" in data.info.details["topics"]


def test_log_time_option_and_explicit_offset_and_bodies(tmp_path: Path) -> None:
    bag = write_rosbag2(tmp_path / "bag", mocap_entries(M2), "mcap")
    data = parse(bag, use_header_stamp=False, clock_offset_s=-4.0,
                 bodies={"cart": "trolley", VRPN: "drone"})
    pos = one(data, StreamKind.POSITION, "drone").data
    np.testing.assert_allclose(pos["t"], 1.002 + np.arange(20) * 0.01, atol=1e-9)
    assert one(data, StreamKind.POSITION, "trolley").clock.source_clock == "ros_log_time_ns"
    assert {s.body for s in data.streams} == {"drone", "trolley"}


def test_single_pose_body_becomes_the_vehicle(tmp_path: Path) -> None:
    entries = [e for e in mocap_entries(M2) if e[0] == CART]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    assert {s.body for s in data.streams} == {"vehicle"}


def test_pose_with_covariance_and_odometry_twist_rotated_into_world(tmp_path: Path) -> None:
    yaw90 = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    entries = [("/amcl_pose", M2.pose_cov(NS, (1, 1, 0), yaw90), NS)]
    entries += [("/odom", M2.odometry(NS + k * NS // 10, (k, 0, 0), yaw90, (2.0, 0.0, 0.0),
                                      (0.0, 0.0, 0.5)), NS + k * NS // 10) for k in range(5)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    odom = one(data, StreamKind.POSITION, "odom").data
    # body x velocity 2 m/s with the body yawed +90 deg is world +y
    np.testing.assert_allclose(odom[["vx", "vy", "vz"]].to_numpy(), [[0.0, 2.0, 0.0]] * 5,
                               atol=1e-12)
    rates = one(data, StreamKind.ANGULAR_VELOCITY, "odom").data
    np.testing.assert_allclose(rates["wz"], 0.5)
    amcl = one(data, StreamKind.ATTITUDE, "amcl_pose").data
    assert amcl["yaw"].iloc[0] == pytest.approx(math.pi / 2)
    by_child = parse(tmp_path / "bag", bodies={"base_link": "robot"})  # odometry child frame
    assert {s.body for s in by_child.streams if s.topic == "/odom"} == {"robot"}


def test_tf_child_frames_become_bodies_and_bodies_option_restricts(tmp_path: Path) -> None:
    entries = []
    for k in range(4):
        ns = NS + k * NS // 10
        entries.append(("/tf", M2.tf_message([
            M2.transform(ns, "DuctAM_link", (k, 0, 1), (1, 0, 0, 0)),
            M2.transform(ns, "cart", (0, k, 0), Q)]), ns))
    entries.append(("/tf_static", M2.tf_message([M2.transform(0, "camera", (0, 0, 2),
                                                              (1, 0, 0, 0))]), NS))
    bag = write_rosbag2(tmp_path / "bag", entries)
    data = parse(bag)
    assert {s.body for s in data.streams} == {"DuctAM_link", "cart", "camera"}
    cart = one(data, StreamKind.ATTITUDE, "cart").data
    np.testing.assert_allclose(cart[["qw", "qx", "qy", "qz"]].to_numpy(), np.tile(Q, (4, 1)),
                               atol=1e-12)
    # the zero stamp of /tf_static falls back to its log time (on the header clock) + CLOCK
    cam = one(data, StreamKind.POSITION, "camera").data
    assert cam["t"].iloc[0] == pytest.approx(0.0)
    assert any("/tf_static: 1 with a zero stamp" in m for m in issues(data, IssueKind.CLOCK))
    only = parse(bag, bodies={"DuctAM_link": "vehicle"})
    assert {s.body for s in only.streams} == {"vehicle"}
    assert len(one(only, StreamKind.POSITION, "vehicle").data) == 4
    # bodies naming no child frame (e.g. a mocap subject) restrict nothing
    other = parse(bag, bodies={"SomeSubject": "vehicle"})
    assert {s.body for s in other.streams} == {"DuctAM_link", "cart", "camera"}
    frames = parse(bag, topics=("cart", "/tf"))
    assert {s.body for s in frames.streams} == {"cart"}


# ------------------------------------------------------------------------ sensors
def test_imu_twist_and_wrench(tmp_path: Path) -> None:
    entries = [("/mavros/imu/data", M2.imu(NS + k * NS // 100, (0.1, -0.2, 9.81),
                                          (0.01, 0.02, -0.03), Q), NS + k * NS // 100)
               for k in range(3)]
    entries += [("/mavros/local_position/velocity_local",
                 M2.twist_stamped(NS, (1.0, 2.0, -0.5), (0, 0, 0.3)), NS)]
    entries += [("/mavros/local_position/velocity_body",
                 M2.twist_stamped(NS, (1.0, 0.0, 0.0), (0.1, 0.2, 0.3), "base_link"), NS)]
    entries += [("/rig/wrench", M2.wrench(NS + k, (1.5, -2.0, 3.0), (0.1, 0.2, 0.3)), NS + k)
                for k in range(2)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    acc = one(data, StreamKind.ACCELERATION, "vehicle").data
    np.testing.assert_allclose(acc[["ax", "ay", "az"]].to_numpy(), [[0.1, -0.2, 9.81]] * 3)
    gyro = one(data, StreamKind.ANGULAR_VELOCITY, "vehicle", "/mavros/imu/data").data
    np.testing.assert_allclose(gyro[["wx", "wy", "wz"]].to_numpy(), [[0.01, 0.02, -0.03]] * 3)
    imu_att = one(data, StreamKind.ATTITUDE, "vehicle").data
    np.testing.assert_allclose(imu_att[["qw", "qx", "qy", "qz"]].to_numpy()[0], Q, atol=1e-12)
    vel = one(data, StreamKind.POSITION, "vehicle").data
    assert vel[["x", "y", "z"]].isna().all().all()
    np.testing.assert_allclose(vel[["vx", "vy", "vz"]].to_numpy(), [[1.0, 2.0, -0.5]])
    body_rates = one(data, StreamKind.ANGULAR_VELOCITY, "vehicle",
                     "/mavros/local_position/velocity_body").data
    np.testing.assert_allclose(body_rates[["wx", "wy", "wz"]].to_numpy(), [[0.1, 0.2, 0.3]])
    force = one(data, StreamKind.FORCE, "rig").data
    np.testing.assert_allclose(force[["fx", "fy", "fz", "tx", "ty", "tz"]].to_numpy(),
                               [[1.5, -2.0, 3.0, 0.1, 0.2, 0.3]] * 2)
    notes = " ".join(issues(data, IssueKind.OTHER))
    assert "not converted" in notes


# ------------------------------------------------------------------------ mavros
def test_esc_status_rpm_channels_and_signs(tmp_path: Path) -> None:
    entries = [("/mavros/esc_status/status",
                M2.esc_status(NS + k * NS, [11000, -12000, 13000, 14000, -9000 - k, 8000]),
                NS + k * NS) for k in range(3)]
    bag = write_rosbag2(tmp_path / "bag", entries)
    rpm = one(parse(bag), StreamKind.RPM, "vehicle").data
    np.testing.assert_allclose(rpm["rpm2"], 12000.0)            # rotors: magnitude
    np.testing.assert_allclose(rpm["rpm5"], [-9000, -9001, -9002])  # ducts keep their sign
    np.testing.assert_allclose(rpm["rpm6"], 8000.0)
    swapped = VehicleParams(rotor_channels=(3, 4, 5, 6), duct_channels=(1, 2))
    rpm2 = one(parse(bag, vehicle=swapped), StreamKind.RPM).data
    np.testing.assert_allclose(rpm2[["rpm5", "rpm6"]].to_numpy()[0], [11000, -12000])
    np.testing.assert_allclose(rpm2["rpm3"], [9000, 9001, 9002])


def test_position_target_type_mask_ignored_fields_are_nan(tmp_path: Path) -> None:
    # velocity-only setpoint with yaw rate: ignore position, acceleration and yaw
    vel_mask = 1 | 2 | 4 | 64 | 128 | 256 | 1024
    pos_mask = 8 | 16 | 32 | 64 | 128 | 256 | 2048  # position + yaw
    entries = [
        ("/mavros/setpoint_raw/local", M2.position_target(
            NS, (9, 9, 9), (0.5, -0.5, 0.1), (7, 7, 7), 1.0, 0.2, vel_mask), NS),
        ("/mavros/setpoint_raw/local", M2.position_target(
            2 * NS, (1.0, 2.0, 1.5), (9, 9, 9), (7, 7, 7), 0.3, 5.0, pos_mask), 2 * NS),
        ("/mavros/setpoint_raw/local", M2.position_target(
            3 * NS, (1.0, 2.0, 1.5), (0, 0, 0), (1, 1, 1), 0.3, 0.0, 0b0000_1100_0000_0000 | 512,
            frame=8), 3 * NS),
    ]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    ref = one(data, StreamKind.REFERENCE, "vehicle").data
    r0, r1, r2 = (ref.iloc[i] for i in range(3))
    assert np.isnan([r0.x, r0.y, r0.z, r0.ax, r0.ay, r0.az, r0.yaw]).all()
    assert (r0.vx, r0.vy, r0.yaw_rate) == pytest.approx((0.5, -0.5, 0.2))
    assert np.isnan([r1.vx, r1.vy, r1.vz, r1.ax, r1.yaw_rate]).all()
    assert (r1.x, r1.y, r1.z, r1.yaw) == pytest.approx((1.0, 2.0, 1.5, 0.3))
    assert np.isnan([r2.ax, r2.ay, r2.az]).all()  # FORCE bit: not an acceleration
    notes = " ".join(issues(data, IssueKind.OTHER))
    assert "FORCE bit" in notes and "coordinate_frame [8]" in notes


def test_state_mode_changes_and_arming_to_events(tmp_path: Path) -> None:
    seq = [("POSCTL", False), ("POSCTL", True), ("OFFBOARD", True), ("OFFBOARD", True),
           ("AUTO.LAND", False)]
    entries = [("/mavros/state", M2.state(NS + k * NS, mode, armed), NS + k * NS)
               for k, (mode, armed) in enumerate(seq)]
    ev = one(parse(write_rosbag2(tmp_path / "bag", entries)), StreamKind.EVENTS).data
    got = list(zip(ev["t"].round(6), ev["kind"], ev["text"], strict=True))
    assert got == [(0.0, "flight_mode", "POSCTL"), (1.0, "info", "armed"),
                   (2.0, "flight_mode", "OFFBOARD"), (4.0, "flight_mode", "AUTO.LAND"),
                   (4.0, "info", "disarmed")]


# ------------------------------------------------------------------------ px4_msgs
def test_px4_msgs_ned_frd_are_converted_and_versioned_topics_read(tmp_path: Path) -> None:
    q_ned = tuple(Rotation.from_euler("ZYX", [40, 5, -3], degrees=True).as_quat(scalar_first=True))
    entries = [
        ("/fmu/out/vehicle_odometry_v1", M2.vehicle_odometry(
            k * 10_000, (1.0, 2.0, -3.0), q_ned, (1.0, 0.5, -0.2), (0.1, 0.2, 0.3)),
         NS + k * NS // 100)
        for k in range(3)]
    entries += [("/fmu/out/vehicle_attitude", M2.vehicle_attitude(0, q_ned), NS)]
    entries += [("/fmu/in/trajectory_setpoint",
                 M2.trajectory_setpoint(0, (1.0, -2.0, -1.5), 0.5, 0.1), NS)]
    entries += [("/fmu/out/actuator_motors",
                 M2.actuator_motors(0, (0.4, 0.5, 0.6, 0.7, -0.8, 0.9)), NS)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    pos = one(data, StreamKind.POSITION, "vehicle").data
    np.testing.assert_allclose(pos[["x", "y", "z"]].to_numpy()[0], (1.0, -2.0, 3.0), rtol=1e-6)
    np.testing.assert_allclose(pos[["vx", "vy", "vz"]].to_numpy()[0], (1.0, -0.5, 0.2),
                               rtol=1e-6)
    rates = one(data, StreamKind.ANGULAR_VELOCITY, "vehicle").data
    np.testing.assert_allclose(rates[["wx", "wy", "wz"]].to_numpy()[0], (0.1, -0.2, -0.3),
                               rtol=1e-6)
    # NED_FLIP: yaw and pitch change sign, roll (about the common x axis) stays
    atts = [s.data for s in data.streams if s.kind is StreamKind.ATTITUDE]
    assert len(atts) == 2
    for att in atts:
        np.testing.assert_allclose(np.degrees(att[["yaw", "pitch", "roll"]].to_numpy()[0]),
                                   (-40.0, -5.0, -3.0), atol=1e-4)
    ref = one(data, StreamKind.REFERENCE).data.iloc[0]
    assert (ref.x, ref.y, ref.z, ref.yaw, ref.yaw_rate) == pytest.approx(
        (1.0, 2.0, 1.5, -0.5, -0.1), rel=1e-6)
    act = one(data, StreamKind.ACTUATORS).data.iloc[0]
    assert (act.u1, act.u4, act.u5, act.u6) == pytest.approx((0.4, 0.7, -0.8, 0.9), rel=1e-6)
    clock = " ".join(issues(data, IssueKind.CLOCK))
    assert "/fmu/out/vehicle_odometry_v1: 3 without a header" in clock
    enu = parse(write_rosbag2(tmp_path / "bag2", entries[:1]), frame=FrameConvention.NED_TO_ENU)
    p2 = one(enu, StreamKind.POSITION).data
    np.testing.assert_allclose(p2[["x", "y", "z"]].to_numpy()[0], (2.0, 1.0, 3.0), rtol=1e-6)


def test_more_px4_and_mavros_types(tmp_path: Path) -> None:
    f32 = np.float32
    lp = [make(M2, "px4_msgs/msg/VehicleLocalPosition", x=1.0, y=2.0, z=-3.0, vx=0.5, vy=0.25,
               vz=-1.0, xy_valid=True, z_valid=ok, v_xy_valid=True, v_z_valid=True)
          for ok in (True, False)]
    reports = [make(M2, "px4_msgs/msg/EscReport", esc_rpm=r) for r in
               (3300, 3400, 3500, 3600, -2000, 2100, 99, 99, 99, 99, 99, 99)]
    esc = make(M2, "px4_msgs/msg/EscStatus", esc_count=6, esc=reports)
    out = np.full(16, 0.0, f32)
    out[:6] = (1000, 1500, 2000, 1250, 1500, 1000)
    outputs = make(M2, "px4_msgs/msg/ActuatorOutputs", noutputs=6, output=out)
    q_ned = Rotation.from_euler("ZYX", [20, 30, 0], degrees=True).as_quat(scalar_first=True)
    att_sp = make(M2, "px4_msgs/msg/VehicleAttitudeSetpoint", q_d=q_ned.astype(f32),
                  thrust_body=np.array([0.3, 0.1, -0.6], f32))
    target = make(M2, "mavros_msgs/msg/AttitudeTarget", header=M2.header(NS), type_mask=64,
                  orientation=M2.quat(*Q), thrust=0.7)
    telem = make(M2, "mavros_msgs/msg/ESCTelemetry", header=M2.header(NS), esc_telemetry=[
        make(M2, "mavros_msgs/msg/ESCTelemetryItem", rpm=r) for r in (1, 2, 3, 4, -5, 6)])
    entries = [("/fmu/out/vehicle_local_position", lp[0], NS),
               ("/fmu/out/vehicle_local_position", lp[1], 2 * NS),
               ("/fmu/out/esc_status", esc, NS), ("/fmu/out/actuator_outputs", outputs, NS),
               ("/fmu/out/vehicle_attitude_setpoint", att_sp, NS),
               ("/mavros/setpoint_raw/target_attitude", target, NS),
               ("/mavros/esc_telemetry", telem, NS)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    pos = one(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["x", "y", "z", "vx", "vy", "vz"]].to_numpy(),
                               [[1.0, -2.0, 3.0, 0.5, -0.25, 1.0],
                                [1.0, -2.0, np.nan, 0.5, -0.25, 1.0]])
    rpm = one(data, StreamKind.RPM, topic="/fmu/out/esc_status").data.iloc[0]
    assert (rpm.rpm1, rpm.rpm4, rpm.rpm5, rpm.rpm6) == (3300, 3600, -2000, 2100)
    tel = one(data, StreamKind.RPM, topic="/mavros/esc_telemetry").data.iloc[0]
    assert (tel.rpm1, tel.rpm5) == (1, -5)
    act = one(data, StreamKind.ACTUATORS).data.iloc[0]
    np.testing.assert_allclose([act.u1, act.u2, act.u3, act.u4, act.u5, act.u6],
                               [0.0, 0.5, 1.0, 0.25, 0.0, -1.0])
    refs = {s.topic: s.data.iloc[0] for s in data.streams
            if s.kind is StreamKind.ATTITUDE_REFERENCE}
    sp = refs["/fmu/out/vehicle_attitude_setpoint"]
    assert (sp.thrust_x, sp.thrust_y, sp.thrust_z) == pytest.approx((0.3, -0.1, 0.6), rel=1e-6)
    assert np.degrees([sp.yaw, sp.pitch]) == pytest.approx([-20.0, -30.0], abs=1e-4)
    tgt = refs["/mavros/setpoint_raw/target_attitude"]
    assert np.isnan(tgt.thrust_z) and tgt.qw == pytest.approx(Q[0])  # IGNORE_THRUST


def test_topics_option_and_time_going_backwards(tmp_path: Path) -> None:
    entries = mocap_entries(M2, 10)
    # one late stamp: header time goes backwards once on the DuctAM topic
    entries.append((VRPN, M2.pose_stamped(5 * NS + 5 * NS // 1000, (0, 0, 0), (1, 0, 0, 0)),
                    6 * NS))
    bag = write_rosbag2(tmp_path / "bag", entries)
    data = parse(bag, topics=(VRPN, "/not/there"))
    assert {s.topic for s in data.streams} == {VRPN}
    assert any("/not/there" in m for m in issues(data, IssueKind.MISSING))
    t = one(data, StreamKind.POSITION).data["t"].to_numpy()
    assert len(t) == 11 and np.all(np.diff(t) >= 0)
    (back,) = [i for i in data.issues if i.kind is IssueKind.NON_MONOTONIC
               and i.stream == "position"]
    assert back.count == 1


# ------------------------------------------------------------------------ ROS 1 and bare MCAP
def test_ros1_bag_and_bare_ros2_mcap_match_the_ros2_directory(tmp_path: Path) -> None:
    ref = parse(write_rosbag2(tmp_path / "bag", mocap_entries(M2)))
    ros1 = parse(write_rosbag1(tmp_path / "one.bag", mocap_entries(Msgs(1))))
    bare = parse(write_ros2_mcap(tmp_path / "bare.mcap", mocap_entries(M2)))
    sql = write_rosbag2(tmp_path / "sql", mocap_entries(M2), "sqlite3")
    db3 = parse(next(sql.glob("*.db3")))
    assert db3.info.details["storage"] == "ros2 sqlite3"
    for other in (ros1, bare, db3):
        for kind in (StreamKind.POSITION, StreamKind.ATTITUDE):
            a = one(ref, kind, "vehicle").data
            b = one(other, kind, "vehicle").data
            np.testing.assert_allclose(a.to_numpy(float), b.to_numpy(float), atol=1e-12)
    assert ros1.info.details["ros_version"] == "1"
    assert bare.info.details["storage"] == "ros2 mcap"


# ------------------------------------------------------------------------ never lose messages
def test_unknown_types_are_counted_and_listed(tmp_path: Path) -> None:
    entries = mocap_entries(M2, 3)
    entries += [("/chatter", M2.T["std_msgs/msg/String"](data=f"hi {k}"), NS + k) for k in range(4)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    (msg,) = issues(data, IssueKind.OTHER)
    assert msg.startswith("4 messages on 1 topics of types nobody reads") and "/chatter" in msg


def test_bag_with_nothing_to_normalize_warns_instead_of_raising(tmp_path: Path) -> None:
    entries = [("/chatter", M2.T["std_msgs/msg/String"](data="x"), NS)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    assert data.streams == ()
    assert any("nothing to normalize" in m for m in issues(data, IssueKind.NO_DATA))


def test_undecodable_messages_are_counted(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(VRPN, "geometry_msgs/msg/PoseStamped", typestore=M2.ts)
        for _, msg, t in mocap_entries(M2, 5)[::2]:
            w.write(conn, t, M2.ser(msg))
        w.write(conn, 9 * NS, b"\x00\x01\x00\x00\x05")
    data = parse(tmp_path / "bag")
    assert len(one(data, StreamKind.POSITION).data) == 5
    lost = [i for i in data.issues if i.kind is IssueKind.SAMPLES_LOST]
    assert len(lost) == 1 and lost[0].count == 1 and "1 of 6 messages" in lost[0].message


QOS_TEXT = ('"- history: 1\\n  depth: 7\\n  reliability: 1\\n  durability: 2\\n  deadline:\\n'
            '    sec: 0\\n    nsec: 0\\n  lifespan:\\n    sec: 0\\n    nsec: 0\\n  liveliness: 1\\n'
            '  liveliness_lease_duration:\\n    sec: 0\\n    nsec: 0\\n'
            '  avoid_ros_namespace_conventions: false"')


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_qos_mismatch_loss_is_detected_and_recovered(tmp_path: Path, storage: str) -> None:
    from rosbags.highlevel import AnyReader

    bag = write_rosbag2(tmp_path / "bag", mocap_entries(M2), storage)
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    assert text.count("offered_qos_profiles: []") == 2
    meta.write_text(text.replace("offered_qos_profiles: []", f"offered_qos_profiles: {QOS_TEXT}",
                                 1))
    with AnyReader([bag], default_typestore=M2.ts) as reader:  # the silent loss, as in NOTES.md
        assert sum(1 for _ in reader.messages()) == 20
        assert reader.message_count == 40
    data = parse(bag)
    assert len(one(data, StreamKind.POSITION, "vehicle").data) == 20
    assert len(one(data, StreamKind.POSITION, "cart").data) == 20
    (note,) = [i for i in data.issues if "metadata.yaml" in i.message]
    assert note.kind is IssueKind.OTHER and "20 fewer messages" in note.message
    assert "none lost" in note.message


# ------------------------------------------------------------------------ damaged files
def test_truncated_bare_mcap_keeps_the_prefix(tmp_path: Path) -> None:
    full = write_ros2_mcap(tmp_path / "full.mcap", mocap_entries(M2, 100), chunk_size=2048)
    ref = one(parse(full), StreamKind.POSITION, "vehicle").data
    raw = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: len(raw) // 2])
    data = parse(cut)
    pos = one(data, StreamKind.POSITION, "vehicle").data
    assert 10 < len(pos) < 100
    np.testing.assert_allclose(pos.to_numpy(float), ref.iloc[: len(pos)].to_numpy(float))
    (trunc,) = [i for i in data.issues if i.kind is IssueKind.TRUNCATED]
    assert "truncated: the record at byte" in trunc.message and "readable messages" in trunc.message


def test_truncated_mcap_bag_directory_keeps_the_prefix(tmp_path: Path) -> None:
    bag = write_rosbag2(tmp_path / "bag", mocap_entries(M2, 100), "mcap")
    storage = next(bag.glob("*.mcap"))
    raw = storage.read_bytes()
    storage.write_bytes(raw[: int(len(raw) * 0.6)])
    data = parse(bag)
    n = len(one(data, StreamKind.POSITION, "vehicle").data)
    assert 0 < n < 100
    kinds = {i.kind for i in data.issues}
    assert IssueKind.TRUNCATED in kinds and IssueKind.SAMPLES_LOST in kinds


def test_truncated_ros1_bag_keeps_the_prefix(tmp_path: Path) -> None:
    full = write_rosbag1(tmp_path / "full.bag", mocap_entries(Msgs(1), 100), chunk_threshold=2000)
    ref = one(parse(full), StreamKind.POSITION, "vehicle").data
    raw = full.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(raw[: len(raw) // 2])
    data = parse(cut)
    pos = one(data, StreamKind.POSITION, "vehicle").data
    assert 10 < len(pos) < 100
    np.testing.assert_allclose(pos.to_numpy(float), ref.iloc[: len(pos)].to_numpy(float))
    assert any(i.kind is IssueKind.TRUNCATED for i in data.issues)


def test_empty_and_junk_files_raise_parse_error(tmp_path: Path) -> None:
    empty = tmp_path / "empty.bag"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    fake = tmp_path / "fake.bag"
    fake.write_bytes(b"#ROSBAG V2.0\n" + b"\xff" * 100)
    text = tmp_path / "notes.bag"
    text.write_text("hello")
    for p in (empty, junk, fake, text):
        with pytest.raises(ParseError) as info:
            parse(p)
        assert str(p) in str(info.value) and "\n" not in str(info.value)
    shutil.rmtree(tmp_path / "nothing", ignore_errors=True)
    with pytest.raises(ParseError):
        parse(tmp_path / "nothing")


@pytest.mark.parametrize("md5", ["real", "*"])
def test_ros1_bag_without_stored_definitions_uses_the_packaged_types(tmp_path: Path,
                                                                     md5: str) -> None:
    """rosbags 0.11.9 refuses empty definitions (hash mismatch); the record reader and the
    packaged mavros_msgs types read the bag, and an OTHER issue says so."""
    from rosbags.rosbag1 import Writer

    m1 = Msgs(1)
    digest = m1.ts.generate_msgdef("mavros_msgs/msg/State")[1] if md5 == "real" else md5
    path = tmp_path / "nodef.bag"
    with Writer(path) as w:
        conn = w.add_connection("/mavros/state", "mavros_msgs/msg/State", msgdef="",
                                md5sum=digest)
        for k, mode in enumerate(("POSCTL", "OFFBOARD", "OFFBOARD")):
            w.write(conn, (k + 1) * NS, m1.ser(m1.state((k + 1) * NS, mode, True)))
    data = parse(path)
    ev = one(data, StreamKind.EVENTS).data
    assert list(ev["text"]) == ["POSCTL", "armed", "OFFBOARD"]
    (refused,) = [i for i in data.issues if "rosbags could not open" in i.message]
    assert refused.kind is IssueKind.OTHER and "3 messages" in refused.message
    assert not any(i.kind in (IssueKind.CORRUPTION, IssueKind.TRUNCATED) for i in data.issues)


def test_ros2_bag_version8_without_definitions_reads_mavros(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(tmp_path / "bag", version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection("/mavros/esc_status/status", "mavros_msgs/msg/ESCStatus",
                                typestore=M2.ts)
        for k in range(1, 4):
            w.write(conn, k * NS, M2.ser(M2.esc_status(k * NS, [1, 2, 3, 4, -5 * k, 6])))
    rpm = one(parse(tmp_path / "bag"), StreamKind.RPM).data
    np.testing.assert_allclose(rpm["rpm5"], [-5, -10, -15])


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_corrupted_storage_in_a_bag_directory_keeps_what_is_readable(tmp_path: Path,
                                                                     storage: str) -> None:
    bag = write_rosbag2(tmp_path / "bag", mocap_entries(M2, 300), storage)
    f = next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
    raw = bytearray(f.read_bytes())
    mid = len(raw) // 2
    raw[mid: mid + 200] = b"\xff" * 200
    f.write_bytes(bytes(raw))
    data = parse(bag, clock_offset_s=0.0)
    pos = one(data, StreamKind.POSITION, "vehicle").data
    assert 50 < len(pos) < 300
    # what is kept are exact rows as written: sample k has stamp 5 + k/100 s and x = 1 + k
    k = np.round((pos["t"].to_numpy() - 5.0) * 100)
    np.testing.assert_allclose(pos["x"], 1.0 + k)
    np.testing.assert_allclose(pos["t"], 5.0 + k / 100, atol=1e-9)
    assert any(i.kind is IssueKind.CORRUPTION for i in data.issues)
    (lost,) = [i for i in data.issues if "metadata.yaml announces 600" in i.message]
    kept = sum(s.samples for s in data.streams if s.kind is StreamKind.POSITION)
    assert lost.kind is IssueKind.SAMPLES_LOST and lost.count == 600 - kept


def test_rows_of_unexpected_shape_are_reported_not_raised(tmp_path: Path) -> None:
    """ActuatorOutputs whose output array changes length mid-topic (ragged rows)."""
    f32 = np.float32
    entries = [("/fmu/out/actuator_outputs",
                make(M2, "px4_msgs/msg/ActuatorOutputs", noutputs=16,
                     output=np.full(16, 1500.0, f32)), NS)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    assert len(one(data, StreamKind.ACTUATORS).data) == 1
    from ductam_logs.parsers.ros.messages import SPECS
    from ductam_logs.parsers.ros.streams import TopicCollector, context_for

    spec = SPECS["px4_msgs/msg/ActuatorOutputs"]
    collector = TopicCollector("src", ParseOptions(), context_for(ParseOptions()))
    for n in (16, 8):
        msg = make(M2, "px4_msgs/msg/ActuatorOutputs", noutputs=n,
                   output=np.full(n, 1500.0, f32))
        collector.add("/fmu/out/actuator_outputs", spec.typename, spec, msg, NS)
    done = collector.finish()
    assert done.streams == ()
    (lost,) = done.issues
    assert lost.kind is IssueKind.SAMPLES_LOST and lost.count == 2


def test_pwm_rule_and_channel_map_agree_with_the_ulog_parser(tmp_path: Path) -> None:
    """The ULog test ``test_pwm_channels_and_range_come_from_vehicle_params`` with the same
    outputs, channel map and PWM range: the same u1..u6 (one rule, VehicleParams')."""
    out = np.full(16, 0.0, np.float32)
    out[:8] = (1950, 1000, 1500, 1100, 1200, 1300, 1400, 1900)
    msg = make(M2, "px4_msgs/msg/ActuatorOutputs", noutputs=8, output=out)
    bag = write_rosbag2(tmp_path / "bag", [("/fmu/out/actuator_outputs", msg, NS)])
    vehicle = VehicleParams(rotor_channels=(4, 5, 6, 7), duct_channels=(8, 1),
                            pwm_min_us=1100.0, pwm_max_us=1900.0, duct_pwm_center_us=1500.0)
    act = one(parse(bag, vehicle=vehicle), StreamKind.ACTUATORS).data
    np.testing.assert_allclose(act[["u1", "u2", "u3", "u4", "u5", "u6"]].iloc[0],
                               [0.0, 0.125, 0.25, 0.375, 1.0, 1.125])
