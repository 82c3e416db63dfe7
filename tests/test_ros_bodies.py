"""The ROS bodies rule and flight segments on bags written in tmp_path (rosbags writer)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from ros_fixtures import NS, Msgs, make, write_rosbag1, write_rosbag2

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import AbortKind, SegmentKind
from ductam_logs.model.trial import VEHICLE, SourceData
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.ros.bag import RosbagParser
from ductam_logs.parsers.ros.bodies import fc_namespace, other_body_name

PARSER = RosbagParser()
M2 = Msgs(2)
M1 = Msgs(1)
Q = (1.0, 0.0, 0.0, 0.0)


def parse(path: Path, **kw: object) -> SourceData:
    return PARSER.parse(path, ParseOptions(**kw))  # type: ignore[arg-type]


def bodies_of(data: SourceData) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for s in data.streams:
        out.setdefault(s.topic, set()).add(s.body)
    return out


def test_namespace_helpers() -> None:
    assert fc_namespace("/neptune/mavros/vision_pose/pose") == ("neptune", "mavros")
    assert fc_namespace("/fmu/out/vehicle_status_v1") == ("", "PX4 uXRCE-DDS")
    assert fc_namespace("/px4_1/fmu/in/trajectory_setpoint") == ("px4_1", "PX4 uXRCE-DDS")
    assert fc_namespace("/controller/out/error") is None
    assert other_body_name("/controller/out/error") == "controller_error"


def test_twists_outside_a_body_frame_are_other_bodies(tmp_path: Path) -> None:
    entries = [("/controller/out/error", M2.twist_stamped(NS + k, (0.1, 0, 0), (0, 0, 0), ""),
                NS + k) for k in range(3)]
    entries += [("/drone/velocity_body", M2.twist_stamped(NS, (1, 0, 0), (0.1, 0.2, 0.3),
                                                           "base_link"), NS)]
    entries += [("/mavros/local_position/velocity_local",
                 M2.twist_stamped(NS, (1, 2, 3), (0, 0, 0), "map"), NS)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    b = bodies_of(data)
    assert b["/controller/out/error"] == {"controller_error"}
    assert b["/drone/velocity_body"] == {VEHICLE}
    assert b["/mavros/local_position/velocity_local"] == {VEHICLE}  # mavros namespace
    summary = json.loads(data.info.details["bodies_json"])
    assert {o["topic"]: o["class"] for o in summary["others"]} == {
        "/controller/out/error": "other"}


def test_mavros_namespace_vrpn_subject_and_pose_setpoint(tmp_path: Path) -> None:
    entries = []
    for k in range(20):
        t = NS + k * NS // 10
        entries.append(("/uav1/vrpn_client/estimated_odometry",
                        M1.odometry(t, (0.1 * k, 0.0, 1.0), Q, (0, 0, 0), (0, 0, 0)), t))
        entries.append(("/uav1/mavros/vision_pose/pose", M1.pose_stamped(t, (0.1 * k, 0, 1), Q),
                        t))
        entries.append(("/uav1/mavros/setpoint_position/local",
                        M1.pose_stamped(t, (0.1 * k + 0.3, 0.4, 1.0), Q), t))
        entries.append(("/crate/pose", M1.pose_stamped(t, (5, 5, 0), Q), t))
    data = parse(write_rosbag1(tmp_path / "x.bag", entries))
    b = bodies_of(data)
    assert b["/uav1/vrpn_client/estimated_odometry"] == {VEHICLE}
    assert b["/uav1/mavros/vision_pose/pose"] == {VEHICLE}
    assert b["/crate/pose"] == {"crate"}
    ref = [s for s in data.streams if s.kind is StreamKind.REFERENCE]
    assert len(ref) == 1 and ref[0].topic == "/uav1/mavros/setpoint_position/local"
    np.testing.assert_allclose(ref[0].data[["x", "y"]].to_numpy()[:, 1], 0.4)
    np.testing.assert_allclose(ref[0].data["yaw"], 0.0, atol=1e-12)
    assert not [s for s in data.streams if s.kind is StreamKind.POSITION
                and s.topic.endswith("setpoint_position/local")]
    first = next(s for s in data.streams if s.kind is StreamKind.POSITION and s.body == VEHICLE)
    assert first.topic == "/uav1/vrpn_client/estimated_odometry"  # mocap first
    line = data.info.details["bodies"]
    assert "named like the flight controller's namespace uav1" in line


def _status(m: Msgs, nav: int, arming: int, reason: int) -> object:
    return make(m, "px4_msgs/msg/VehicleStatus", nav_state=nav, arming_state=arming,
                latest_disarming_reason=reason)


@pytest.mark.parametrize(("reason", "kind"), [(9, AbortKind.KILL), (10, AbortKind.LOCKDOWN)])
def test_versioned_vehicle_status_arming_and_kill(tmp_path: Path, reason: int,
                                                  kind: AbortKind) -> None:
    states = [(14, 2, 0)] * 5 + [(14, 1, reason)] * 3  # armed OFFBOARD, then disarmed by it
    entries = [("/fmu/out/vehicle_status_v1", _status(M2, *s), NS + k * NS // 2)
               for k, s in enumerate(states)]
    entries += [("/fmu/out/vehicle_land_detected",
                 make(M2, "px4_msgs/msg/VehicleLandDetected", landed=k > 5), NS + k * NS // 2)
                for k in range(8)]
    data = parse(write_rosbag2(tmp_path / "bag", entries, storage="sqlite3"))
    seg = data.segments
    arm = seg.of(SegmentKind.ARMING)
    assert [(i.value, i.t_start_s, i.t_end_s) for i in arm] == [
        ("armed", 0.0, 2.5), ("disarmed", 2.5, 3.5)]
    assert [i.value for i in seg.of(SegmentKind.FLIGHT_MODE)] == ["OFFBOARD"]
    assert [i.value for i in seg.of(SegmentKind.LANDED)] == ["in_air", "landed"]
    ab = seg.first_abort()
    assert ab is not None and ab.kind is kind and ab.t_s == pytest.approx(2.5)
    assert ab.topic == "/fmu/out/vehicle_status_v1.latest_disarming_reason"


def test_mavros_state_before_connection_is_not_a_segment(tmp_path: Path) -> None:
    st = M2.state(NS, "", False)
    st.connected = False
    entries = [("/mavros/state", st, NS)]
    entries += [("/mavros/state", M2.state(NS + k * NS, "OFFBOARD", k >= 2), NS + k * NS)
                for k in range(1, 4)]
    data = parse(write_rosbag2(tmp_path / "bag", entries))
    arm = data.segments.of(SegmentKind.ARMING)
    # t = 0 is the first streamed sample: the first connected message (the one before it
    # carries neither a mode nor an arming change)
    assert [(i.value, i.t_start_s) for i in arm] == [("disarmed", 0.0), ("armed", 1.0)]
    assert [i.value for i in data.segments.of(SegmentKind.FLIGHT_MODE)] == ["OFFBOARD"]
