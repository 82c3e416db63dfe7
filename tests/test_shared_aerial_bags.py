"""The bodies rule, versioned px4_msgs and flight segments on the real aerial-manipulation bags
of ../shared/data/aerial (SOURCES.md), checked against rosbags / sqlite3 reads of the same bytes.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from ductam_logs.metrics.summary import compute_metrics
from ductam_logs.metrics.tracking import TrackingResult
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import SegmentKind
from ductam_logs.model.trial import VEHICLE, Trial
from ductam_logs.parsers.loader import load

pytestmark = pytest.mark.shared_data

KILLED = "aerial/ats_ros2bag_killed_on_contact"
FRONTAL = "aerial/frontal_am_exp_1_2_1_W0_1.bag"
CONTROLLER = ("/controller/out/error", "/controller/out/forward_kinematics",
              "/controller/out/corrected_sensor_pose", "/controller/out/ik_check")


@pytest.fixture(scope="module")
def killed(shared_data: Path) -> Trial:
    return load(shared_data / KILLED)


@pytest.fixture(scope="module")
def frontal(shared_data: Path) -> Trial:
    return load(shared_data / FRONTAL)


def _bodies(trial: Trial) -> dict[str, object]:
    out: dict[str, object] = json.loads(trial.sources[0].details["bodies_json"])
    return out


# ------------------------------------------------------------------ killed-on-contact (ROS 2)
def test_killed_controller_topics_are_not_the_vehicle(killed: Trial) -> None:
    by_topic: dict[str, set[str]] = {}
    for s in killed.streams:
        by_topic.setdefault(s.topic, set()).add(s.body)
    for topic in CONTROLLER:
        assert by_topic[topic] == {"controller_" + topic.rsplit("/", 1)[1]}, topic
    fmu = [t for t in by_topic if t.startswith("/fmu/")]
    assert {"/fmu/out/vehicle_attitude", "/fmu/out/vehicle_odometry",
            "/fmu/out/vehicle_local_position", "/fmu/in/vehicle_visual_odometry"} <= set(fmu)
    assert all(by_topic[t] == {VEHICLE} for t in fmu)
    summary = _bodies(killed)
    others = {o["topic"]: o["class"] for o in summary["others"]}  # type: ignore[attr-defined]
    assert all(others[t] == "other" for t in CONTROLLER)
    # the mocap pose PX4 is fed comes first among the vehicle's positions
    assert summary["preferred"]["position"] == "/fmu/in/vehicle_visual_odometry"  # type: ignore[index]
    pos = killed.stream(StreamKind.POSITION)
    assert pos is not None and pos.topic == "/fmu/in/vehicle_visual_odometry"
    line = killed.sources[0].details["bodies"]
    assert "not the vehicle: /controller/out/error" in line and "[sources.bodies]" in line


def _raw_status(shared_data: Path) -> list[tuple[int, bytes]]:
    """vehicle_status_v1 messages straight from the sqlite3 storage: (log time ns, CDR)."""
    db = next((shared_data / KILLED).glob("*.db3"))
    with sqlite3.connect(db) as con:
        (tid,) = con.execute("select id from topics where name = ?",
                             ("/fmu/out/vehicle_status_v1",)).fetchone()
        return [(int(t), bytes(d)) for t, d in con.execute(
            "select timestamp, data from messages where topic_id = ? order by timestamp",
            (tid,))]


def test_killed_vehicle_status_v1_is_read(shared_data: Path, killed: Trial) -> None:
    raw = _raw_status(shared_data)
    # CDR: 4-byte encapsulation, then uint64 timestamp, armed_time, takeoff_time, then
    # uint8 arming_state (data offset 24), latest_arming_reason, latest_disarming_reason (26)
    arming = [d[4 + 24] for _, d in raw]
    disarm_reason = {d[4 + 26] for _, d in raw}
    assert len(raw) == 27 and set(arming) == {1}  # DISARMED in every message
    seg = killed.segments
    arm = seg.of(SegmentKind.ARMING)
    assert [i.value for i in arm] == ["disarmed"]
    assert arm[0].topic == "/fmu/out/vehicle_status_v1.arming_state"
    span_s = (raw[-1][0] - raw[0][0]) / 1e9
    assert arm[0].duration_s == pytest.approx(span_s, abs=1e-6)
    assert seg.armed() == () and seg.aborts == ()
    assert [i.value for i in seg.of(SegmentKind.FLIGHT_MODE)] == ["POSCTL"]
    assert [i.value for i in seg.of(SegmentKind.LANDED)] == ["landed"]
    fact = killed.sources[0].details["arming"]
    assert disarm_reason == {2}  # ARM_DISARM_REASON_RC_SWITCH
    assert "disarmed in all 27 messages" in fact and "RC switch" in fact


def test_killed_bag_has_no_kill_inside_the_recording(shared_data: Path, killed: Trial) -> None:
    """What the bag shows: disarmed (by the RC switch, before the recording) and landed from
    the first status message to the last; the vehicle does not move (mocap span < 2 cm)."""
    assert killed.segments.first_abort() is None
    pos = killed.frame(StreamKind.POSITION)
    assert pos is not None
    span = pos[["x", "y", "z"]].max() - pos[["x", "y", "z"]].min()
    assert float(span.max()) < 0.02


# ------------------------------------------------------------------ frontal (ROS 1, Vicon)
def test_frontal_vehicle_and_reference(frontal: Trial) -> None:
    pos = frontal.stream(StreamKind.POSITION)
    ref = frontal.stream(StreamKind.REFERENCE)
    assert pos is not None and pos.body == VEHICLE
    assert pos.topic == "/neptune/neptune/vrpn_client/estimated_odometry"
    assert ref is not None and ref.body == VEHICLE
    assert ref.topic == "/neptune/mavros/setpoint_position/local" and ref.samples == 84
    vision = frontal.find(StreamKind.POSITION, VEHICLE)
    assert "/neptune/mavros/vision_pose/pose" in {s.topic for s in vision}
    # the latched /tf_static (stamped 778 s before the recording) does not stretch the span
    t0, t1 = frontal.time_span()
    assert t1 - t0 < 16.5
    assert "arming: unknown" in frontal.sources[0].details["arming"]


def _independent_xy_rmse(path: Path) -> float:
    """xy RMSE of the vrpn odometry against the mavros pose setpoints, read with rosbags:
    odometry at header.stamp; setpoints (zero stamps) at log time + the median (stamp - log
    time) over the stamped messages of the read topics (docs/ros_bags.md); setpoint xy
    interpolated at the odometry times inside the setpoints' span."""
    from rosbags.highlevel import AnyReader

    stamped = {"nav_msgs/msg/Odometry", "geometry_msgs/msg/TransformStamped",
               "geometry_msgs/msg/PoseStamped", "tf2_msgs/msg/TFMessage"}
    diffs: list[int] = []
    odo_t, odo_xy, sp_log, sp_xy = [], [], [], []
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.msgtype in stamped]
        for con, log_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, con.msgtype)
            stamps = [tf.header.stamp for tf in msg.transforms] \
                if con.msgtype == "tf2_msgs/msg/TFMessage" else [msg.header.stamp]
            for st in stamps:
                ns = st.sec * 1_000_000_000 + st.nanosec
                if ns > 0:
                    diffs.append(ns - log_ns)
            if con.topic == "/neptune/neptune/vrpn_client/estimated_odometry":
                odo_t.append(stamps[0].sec * 1_000_000_000 + stamps[0].nanosec)
                odo_xy.append((msg.pose.pose.position.x, msg.pose.pose.position.y))
            elif con.topic == "/neptune/mavros/setpoint_position/local":
                sp_log.append(log_ns)
                sp_xy.append((msg.pose.position.x, msg.pose.position.y))
    shift = int(np.median(np.asarray(diffs, dtype=np.int64)))
    t = np.asarray(odo_t, dtype=np.float64) / 1e9
    ts = (np.asarray(sp_log, dtype=np.int64) + shift).astype(np.float64) / 1e9
    xy, ref = np.asarray(odo_xy), np.asarray(sp_xy)
    inside = (t >= ts[0]) & (t <= ts[-1])
    rx = np.interp(t[inside], ts, ref[:, 0])
    ry = np.interp(t[inside], ts, ref[:, 1])
    e2 = (xy[inside, 0] - rx) ** 2 + (xy[inside, 1] - ry) ** 2
    return float(np.sqrt(np.mean(e2)))


def test_frontal_tracking_rmse_against_rosbags(shared_data: Path, frontal: Trial) -> None:
    m = compute_metrics(frontal)
    assert isinstance(m.tracking, TrackingResult), m.tracking
    rmse = m.tracking.xy.rmse_m
    assert np.isfinite(rmse) and 0.0 < rmse < 0.5
    assert rmse == pytest.approx(_independent_xy_rmse(shared_data / FRONTAL), rel=1e-6)


def test_frontal_manifest_can_name_another_vehicle(shared_data: Path, tmp_path: Path) -> None:
    """The line's advice works: [sources.bodies] names the vehicle; the vrpn subject is then
    a mocap body of its own."""
    toml = tmp_path / "trial.toml"
    toml.write_text(
        'name = "frontal"\n[[sources]]\npath = "' + str(shared_data / FRONTAL) + '"\n'
        '[sources.bodies]\n"/neptune/mavros/vision_pose/pose" = "vehicle"\n'
        '"/neptune/neptune/vrpn_client/estimated_odometry" = "neptune"\n')
    trial = load(toml, allow_roots=(shared_data,))  # the sample lies outside the trial dir
    pos = trial.stream(StreamKind.POSITION)
    assert pos is not None and pos.topic == "/neptune/mavros/vision_pose/pose"
    assert {s.body for s in trial.streams
            if s.topic == "/neptune/neptune/vrpn_client/estimated_odometry"} == {"neptune"}
