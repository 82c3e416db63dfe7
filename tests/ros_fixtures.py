"""Builders of ROS messages and bags for the rosbag / MCAP parser tests (written in tmp_path)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ductam_logs.parsers.ros.typesys import typestore

NS = 1_000_000_000


@dataclass
class Msgs:
    """Message constructors for one typestore (ROS 1 or ROS 2)."""

    ros_version: int = 2

    def __post_init__(self) -> None:
        self.ts = typestore(self.ros_version)
        self.T = self.ts.types

    # -- basics
    def time(self, ns: int) -> Any:
        return self.T["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)

    def header(self, ns: int, frame: str = "world") -> Any:
        H = self.T["std_msgs/msg/Header"]
        if self.ros_version == 1:
            return H(seq=0, stamp=self.time(ns), frame_id=frame)
        return H(stamp=self.time(ns), frame_id=frame)

    def vec(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def point(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Point"](x=x, y=y, z=z)

    def quat(self, w: float, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def pose(self, p: Sequence[float], q: Sequence[float]) -> Any:
        return self.T["geometry_msgs/msg/Pose"](position=self.point(*p), orientation=self.quat(*q))

    # -- standard types
    def pose_stamped(self, ns: int, p: Sequence[float], q: Sequence[float]) -> Any:
        return self.T["geometry_msgs/msg/PoseStamped"](header=self.header(ns), pose=self.pose(p, q))

    def pose_cov(self, ns: int, p: Sequence[float], q: Sequence[float]) -> Any:
        pc = self.T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(p, q), covariance=np.zeros(36))
        return self.T["geometry_msgs/msg/PoseWithCovarianceStamped"](header=self.header(ns),
                                                                     pose=pc)

    def odometry(self, ns: int, p: Sequence[float], q: Sequence[float], v_body: Sequence[float],
                 w_body: Sequence[float]) -> Any:
        pc = self.T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(p, q), covariance=np.zeros(36))
        tw = self.T["geometry_msgs/msg/Twist"](linear=self.vec(*v_body), angular=self.vec(*w_body))
        twc = self.T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36))
        return self.T["nav_msgs/msg/Odometry"](header=self.header(ns, "odom"),
                                               child_frame_id="base_link", pose=pc, twist=twc)

    def transform(self, ns: int, child: str, p: Sequence[float], q: Sequence[float]) -> Any:
        tf = self.T["geometry_msgs/msg/Transform"](translation=self.vec(*p), rotation=self.quat(*q))
        return self.T["geometry_msgs/msg/TransformStamped"](header=self.header(ns),
                                                            child_frame_id=child, transform=tf)

    def tf_message(self, transforms: list[Any]) -> Any:
        return self.T["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def imu(self, ns: int, acc: Sequence[float], gyro: Sequence[float],
            q: Sequence[float] = (1, 0, 0, 0), q_given: bool = True) -> Any:
        cov = np.zeros(9)
        if not q_given:
            cov[0] = -1.0
        return self.T["sensor_msgs/msg/Imu"](
            header=self.header(ns, "base_link"), orientation=self.quat(*q),
            orientation_covariance=cov, angular_velocity=self.vec(*gyro),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=self.vec(*acc),
            linear_acceleration_covariance=np.zeros(9))

    def twist_stamped(self, ns: int, lin: Sequence[float], ang: Sequence[float],
                      frame: str = "map") -> Any:
        tw = self.T["geometry_msgs/msg/Twist"](linear=self.vec(*lin), angular=self.vec(*ang))
        return self.T["geometry_msgs/msg/TwistStamped"](header=self.header(ns, frame), twist=tw)

    def wrench(self, ns: int, f: Sequence[float], t: Sequence[float]) -> Any:
        w = self.T["geometry_msgs/msg/Wrench"](force=self.vec(*f), torque=self.vec(*t))
        return self.T["geometry_msgs/msg/WrenchStamped"](header=self.header(ns, "rig"), wrench=w)

    # -- mavros
    def esc_status(self, ns: int, rpms: Sequence[int]) -> Any:
        item = self.T["mavros_msgs/msg/ESCStatusItem"]
        items = [item(header=self.header(ns, ""), rpm=int(r), voltage=16.0, current=1.0)
                 for r in rpms]
        return self.T["mavros_msgs/msg/ESCStatus"](header=self.header(ns, ""), esc_status=items)

    def position_target(self, ns: int, p: Sequence[float], v: Sequence[float],
                        a: Sequence[float], yaw: float, yaw_rate: float, mask: int,
                        frame: int = 1) -> Any:
        return self.T["mavros_msgs/msg/PositionTarget"](
            header=self.header(ns, "map"), coordinate_frame=frame, type_mask=mask,
            position=self.point(*p), velocity=self.vec(*v), acceleration_or_force=self.vec(*a),
            yaw=yaw, yaw_rate=yaw_rate)

    def state(self, ns: int, mode: str, armed: bool) -> Any:
        return self.T["mavros_msgs/msg/State"](
            header=self.header(ns, ""), connected=True, armed=armed, guided=True,
            manual_input=False, mode=mode, system_status=4)

    # -- px4
    def vehicle_odometry(self, us: int, p: Sequence[float], q: Sequence[float],
                         v: Sequence[float], w: Sequence[float], vframe: int = 1) -> Any:
        f32 = np.float32
        return self.T["px4_msgs/msg/VehicleOdometry"](
            timestamp=us, timestamp_sample=us, pose_frame=1, position=np.array(p, f32),
            q=np.array(q, f32), velocity_frame=vframe, velocity=np.array(v, f32),
            angular_velocity=np.array(w, f32), position_variance=np.zeros(3, f32),
            orientation_variance=np.zeros(3, f32), velocity_variance=np.zeros(3, f32),
            reset_counter=0, quality=0)

    def vehicle_attitude(self, us: int, q: Sequence[float]) -> Any:
        f32 = np.float32
        return self.T["px4_msgs/msg/VehicleAttitude"](
            timestamp=us, timestamp_sample=us, q=np.array(q, f32),
            delta_q_reset=np.zeros(4, f32), quat_reset_counter=0)

    def trajectory_setpoint(self, us: int, p: Sequence[float], yaw: float,
                            yawspeed: float) -> Any:
        f32 = np.float32
        nan3 = np.full(3, np.nan, f32)
        return self.T["px4_msgs/msg/TrajectorySetpoint"](
            timestamp=us, position=np.array(p, f32), velocity=nan3, acceleration=nan3,
            jerk=nan3, yaw=yaw, yawspeed=yawspeed)

    def actuator_motors(self, us: int, control: Sequence[float]) -> Any:
        c = np.full(12, np.nan, np.float32)
        c[: len(control)] = control
        return self.T["px4_msgs/msg/ActuatorMotors"](
            timestamp=us, timestamp_sample=us, reversible_flags=0b110000, control=c)

    def ser(self, msg: Any) -> bytes:
        """Serialized bytes (CDR for ROS 2, ROS 1 wire format for ROS 1)."""
        name = msg.__msgtype__
        if self.ros_version == 1:
            return bytes(self.ts.serialize_ros1(msg, name))
        return bytes(self.ts.serialize_cdr(msg, name))


#: (topic, message, log time ns) triples
Entry = tuple[str, Any, int]


def write_rosbag2(path: Path, entries: Sequence[Entry], storage: str = "mcap",
                  msgs: Msgs | None = None) -> Path:
    """A ROS 2 bag directory (rosbags writer, version 9) with ``entries``."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    m = msgs or Msgs(2)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns: dict[str, Any] = {}
        for topic, msg, log_ns in entries:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=m.ts)
            w.write(conns[topic], log_ns, m.ser(msg))
    return path


def write_rosbag1(path: Path, entries: Sequence[Entry], chunk_threshold: int = 4096) -> Path:
    """A ROS 1 bag (rosbags writer) with ``entries`` (messages from ``Msgs(1)``)."""
    from rosbags.rosbag1 import Writer

    m = Msgs(1)
    w = Writer(path)
    w.chunk_threshold = chunk_threshold
    with w:
        conns: dict[str, Any] = {}
        for topic, msg, log_ns in entries:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=m.ts)
            w.write(conns[topic], log_ns, m.ser(msg))
    return path


def write_ros2_mcap(path: Path, entries: Sequence[Entry], chunk_size: int = 1024) -> Path:
    """A bare ROS 2 MCAP written with ``mcap_ros2.writer.Writer`` (as the simulator does)."""
    from mcap_ros2.writer import Writer

    from ductam_logs.parsers.ros.typesys import msgdef_text

    m = Msgs(2)
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=chunk_size)
        schemas: dict[str, Any] = {}
        for topic, msg, log_ns in entries:
            name = msg.__msgtype__
            if name not in schemas:
                schemas[name] = w.register_msgdef(name, msgdef_text(name, store=m.ts))
            w.write_message(topic, schemas[name], _as_dict(msg), log_time=log_ns,
                            publish_time=log_ns)
        w.finish()
    return path


def _as_dict(msg: Any) -> Any:
    """A rosbags message as nested dicts / lists (what mcap_ros2's writer takes)."""
    if hasattr(msg, "__msgtype__"):
        return {k: _as_dict(getattr(msg, k)) for k in msg.__dataclass_fields__
                if k != "__msgtype__"}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [_as_dict(x) for x in msg]
    return msg


_NP_TYPES = {"bool": np.bool_, "int8": np.int8, "uint8": np.uint8, "byte": np.uint8,
             "char": np.uint8, "int16": np.int16, "uint16": np.uint16, "int32": np.int32,
             "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64,
             "float32": np.float32, "float64": np.float64}


def make(m: Msgs, typename: str, **fields: Any) -> Any:
    """A message of ``typename`` with every field zero / empty, except ``fields``."""
    values: dict[str, Any] = {}
    for name, desc in m.ts.fielddefs[typename][1]:
        if name in fields:
            values[name] = fields[name]
            continue
        values[name] = _default(m, desc)
    return m.T[typename](**values)


def _default(m: Msgs, desc: Any) -> Any:
    node, arg = desc
    if node == 1:  # base
        base = arg[0]
        return "" if base == "string" else (False if base == "bool" else 0)
    if node == 2:  # named
        return make(m, arg)
    sub, count = arg
    if node == 3 and sub[0] == 1:  # fixed array of base type
        return np.zeros(count, _NP_TYPES[sub[1][0]])
    if node == 3:
        return [make(m, sub[1]) for _ in range(count)]
    if sub[0] == 1:
        return np.zeros(0, _NP_TYPES[sub[1][0]])
    return []
