"""McapJsonParser on MCAP files written in tmp_path with ``mcap.writer.Writer`` (JSON channels)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer
from ros_fixtures import NS, Msgs, write_ros2_mcap

from ductam_logs.errors import ParseError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind, SourceData, Stream
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.registry import detect
from ductam_logs.parsers.ros.bag import RosbagParser
from ductam_logs.parsers.ros.mcap_json import McapJsonParser

PARSER = McapJsonParser()
S = math.sqrt(0.5)


def ts(ns: int) -> dict[str, int]:
    return {"sec": ns // NS, "nsec": ns % NS}


def pose(x: float, y: float, z: float, q: tuple[float, float, float, float]) -> dict[str, Any]:
    w, qx, qy, qz = q
    return {"position": {"x": x, "y": y, "z": z},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": w}}


def write_json_mcap(path: Path, messages: list[tuple[str, str, Any, int]],
                    encoding: str = "json", chunk_size: int = 1024,
                    compression: CompressionType = CompressionType.ZSTD) -> Path:
    """``messages``: (topic, schema name, payload object or raw bytes, log time ns)."""
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=compression)
        w.start(profile="", library="ductam-tests")
        channels: dict[str, int] = {}
        for topic, schema, payload, log_ns in messages:
            if topic not in channels:
                sid = w.register_schema(name=schema, encoding="jsonschema", data=b"{}")
                channels[topic] = w.register_channel(topic=topic, message_encoding=encoding,
                                                     schema_id=sid)
            data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
            w.add_message(channels[topic], log_time=log_ns, data=data, publish_time=log_ns)
        w.finish()
    return path


def poses(n: int = 50, topic: str = "/mocap/drone") -> list[tuple[str, str, Any, int]]:
    yaw90 = (S, 0.0, 0.0, S)
    return [(topic, "foxglove.PoseInFrame",
             {"timestamp": ts(2 * NS + k * NS // 100), "frame_id": "world",
              "pose": pose(0.1 * k, 1.0, 2.0, yaw90)}, 2 * NS + k * NS // 100 + 5_000_000)
            for k in range(n)]


def parse(path: Path, **kw: Any) -> SourceData:
    return PARSER.parse(path, ParseOptions(**kw))


def one(data: SourceData, kind: StreamKind, body: str | None = None) -> Stream:
    found = [s for s in data.streams if s.kind is kind and (body is None or s.body == body)]
    assert len(found) == 1, [(s.kind, s.body, s.topic) for s in data.streams]
    return found[0]


def test_sniff_splits_json_mcap_from_ros2_mcap(tmp_path: Path) -> None:
    js = write_json_mcap(tmp_path / "fox.mcap", poses(3))
    ros = write_ros2_mcap(tmp_path / "ros.mcap", [
        ("/p", Msgs(2).pose_stamped(NS, (0, 0, 0), (1, 0, 0, 0)), NS)])
    assert PARSER.sniff(js) and not RosbagParser().sniff(js)
    assert RosbagParser().sniff(ros) and not PARSER.sniff(ros)
    assert detect(js).name == "mcap" and detect(ros).name == "rosbag"
    assert not PARSER.sniff(tmp_path) and not PARSER.sniff(tmp_path / "none.mcap")


def test_pose_in_frame_to_position_and_attitude_on_timestamp_clock(tmp_path: Path) -> None:
    path = write_json_mcap(tmp_path / "fox.mcap", poses(50))
    data = parse(path)
    pos = one(data, StreamKind.POSITION, "vehicle").data  # the only body is the vehicle
    att = one(data, StreamKind.ATTITUDE, "vehicle").data
    np.testing.assert_allclose(pos["x"], 0.1 * np.arange(50), atol=1e-12)
    np.testing.assert_allclose(pos["t"], 0.01 * np.arange(50), atol=1e-12)
    np.testing.assert_allclose(att["yaw"], math.pi / 2)
    np.testing.assert_allclose(att[["qw", "qz"]].to_numpy(), [[S, S]] * 50)
    assert data.info.clock.source_clock == "ros_header_stamp_ns"
    # independent reader: the mcap package sees the same number of messages
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        assert sum(1 for _ in make_reader(fh).iter_messages()) == len(pos)
    logt = parse(path, use_header_stamp=False)
    assert one(logt, StreamKind.POSITION).data["t"].iloc[0] == pytest.approx(0.0)
    assert logt.info.clock.offset_s == pytest.approx(-2.005)


def test_frame_transforms_and_poses_in_frame_name_bodies(tmp_path: Path) -> None:
    msgs: list[tuple[str, str, Any, int]] = []
    for k in range(3):
        t = NS + k * NS // 10
        tf = [{"timestamp": ts(t), "parent_frame_id": "world", "child_frame_id": name,
               "translation": {"x": k, "y": off, "z": 0.0},
               "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
              for name, off in (("DuctAM", 0.0), ("door", 3.0))]
        msgs.append(("/tf", "foxglove.FrameTransforms", {"transforms": tf}, t))
        msgs.append(("/tf_single", "foxglove.FrameTransform", {**tf[1], "child_frame_id": "lid"},
                     t))
        msgs.append(("/markers/boxes", "foxglove.PosesInFrame",
                     {"timestamp": ts(t), "frame_id": "world",
                      "poses": [pose(1, 1, 1, (1, 0, 0, 0)), pose(2, 2, 2, (1, 0, 0, 0))]}, t))
    data = parse(write_json_mcap(tmp_path / "tf.mcap", msgs))
    bodies = {s.body for s in data.streams}
    assert bodies == {"vehicle", "door", "lid", "boxes_0", "boxes_1"}
    np.testing.assert_allclose(one(data, StreamKind.POSITION, "door").data["y"], 3.0)
    np.testing.assert_allclose(one(data, StreamKind.POSITION, "boxes_1").data["x"], 2.0)
    only = parse(tmp_path / "tf.mcap", topics=("door",))
    assert {s.body for s in only.streams} == {"door"}
    boxes = parse(tmp_path / "tf.mcap", topics=("/markers/boxes",))
    assert {s.body for s in boxes.streams} == {"boxes_0", "boxes_1"}


def test_ros_types_as_json_use_the_bag_conversions(tmp_path: Path) -> None:
    msgs = [("/vrpn_client_node/DuctAM/pose", "geometry_msgs/msg/PoseStamped",
             {"header": {"stamp": {"sec": 3, "nanosec": 250_000_000}, "frame_id": "world"},
              "pose": pose(1.0, 2.0, 3.0, (1.0, 0.0, 0.0, 0.0))}, 4 * NS),
            ("/mavros/esc_status/status", "mavros_msgs/msg/ESCStatus",
             {"header": {"stamp": {"sec": 3, "nanosec": 500_000_000}, "frame_id": ""},
              "esc_status": [{"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                              "rpm": r, "voltage": 16.0, "current": 1.0}
                             for r in (9000, 9100, 9200, 9300, -4000, 4100)]}, 4 * NS)]
    data = parse(write_json_mcap(tmp_path / "bridge.mcap", msgs))
    assert one(data, StreamKind.POSITION, "vehicle").data["z"].iloc[0] == 3.0
    rpm = one(data, StreamKind.RPM).data
    assert rpm["t"].iloc[0] == pytest.approx(0.25)
    assert (rpm["rpm1"].iloc[0], rpm["rpm5"].iloc[0]) == (9000.0, -4000.0)


def test_unknown_schemas_encodings_and_bad_json_are_reported(tmp_path: Path) -> None:
    path = tmp_path / "mixed.mcap"
    msgs = poses(5) + [("/log", "foxglove.Log", {"message": "hi"}, 3 * NS + k) for k in range(3)]
    msgs.append(("/mocap/drone", "foxglove.PoseInFrame", b"{not json", 3 * NS))
    write_json_mcap(path, msgs)
    data = parse(path)
    assert len(one(data, StreamKind.POSITION).data) == 5
    other = [i for i in data.issues if i.kind is IssueKind.OTHER]
    assert len(other) == 1 and other[0].count == 3
    assert "/log (foxglove.Log, json) x3" in other[0].message
    lost = [i for i in data.issues if i.kind is IssueKind.SAMPLES_LOST]
    assert len(lost) == 1 and lost[0].count == 1
    proto = write_json_mcap(tmp_path / "proto.mcap", poses(4), encoding="protobuf")
    pdata = parse(proto)
    assert pdata.streams == ()
    kinds = {i.kind for i in pdata.issues}
    assert IssueKind.NO_DATA in kinds and IssueKind.OTHER in kinds


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4,
                                         CompressionType.NONE])
def test_truncated_file_keeps_the_prefix(tmp_path: Path, compression: CompressionType) -> None:
    full = write_json_mcap(tmp_path / "full.mcap", poses(400), chunk_size=4096,
                           compression=compression)
    ref = one(parse(full), StreamKind.POSITION).data
    raw = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: int(len(raw) * 0.55)])
    data = parse(cut)
    pos = one(data, StreamKind.POSITION).data
    assert 50 < len(pos) < 400
    np.testing.assert_allclose(pos.to_numpy(float), ref.iloc[: len(pos)].to_numpy(float))
    (trunc,) = [i for i in data.issues if i.kind is IssueKind.TRUNCATED]
    assert f"kept {len(pos)} readable messages" in trunc.message


def test_corrupted_chunk_in_the_middle_is_skipped_and_counted(tmp_path: Path) -> None:
    def damaged(compression: CompressionType) -> SourceData:
        full = write_json_mcap(tmp_path / f"full_{compression.name}.mcap", poses(400),
                               chunk_size=4096, compression=compression)
        raw = bytearray(full.read_bytes())
        mid = len(raw) // 2
        raw[mid: mid + 64] = b"\xff" * 64
        bad = tmp_path / f"bad_{compression.name}.mcap"
        bad.write_bytes(bytes(raw))
        return parse(bad)

    # a compressed chunk that no longer decompresses: the chunks after it are read through
    # the summary's chunk index, the lost ones counted against the summary statistics
    data = damaged(CompressionType.ZSTD)
    n = len(one(data, StreamKind.POSITION).data)
    assert 300 < n < 400
    (cor,) = [i for i in data.issues if i.kind is IssueKind.CORRUPTION]
    assert cor.count == 400 - n and f"{400 - n} of 400 announced are lost" in cor.message
    assert "through the chunk index" in cor.message
    # an uncompressed chunk: only the message whose bytes were hit is lost
    plain = damaged(CompressionType.NONE)
    assert len(one(plain, StreamKind.POSITION).data) == 399
    (lost,) = [i for i in plain.issues if i.kind is IssueKind.SAMPLES_LOST]
    assert lost.count == 1


def test_empty_and_junk_raise_parse_error(tmp_path: Path) -> None:
    empty = tmp_path / "e.mcap"
    empty.write_bytes(b"")
    junk = tmp_path / "j.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x01" + b"\xff" * 40)
    notmcap = tmp_path / "n.mcap"
    notmcap.write_bytes(b"hello world" * 3)
    for p in (empty, junk, notmcap):
        with pytest.raises(ParseError) as info:
            parse(p)
        assert str(p) in str(info.value)


def test_cdr_channels_in_a_non_ros2_profile_are_decoded(tmp_path: Path) -> None:
    from ductam_logs.parsers.ros.typesys import msgdef_text

    m = Msgs(2)
    path = tmp_path / "cdr.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="ductam-tests")
        sid = w.register_schema(name="geometry_msgs/msg/WrenchStamped", encoding="ros2msg",
                                data=msgdef_text("geometry_msgs/msg/WrenchStamped").encode())
        cid = w.register_channel(topic="/rig/wrench", message_encoding="cdr", schema_id=sid)
        for k in range(4):
            raw = m.ser(m.wrench(NS + k * NS // 10, (1.0 * k, 0.0, -2.0), (0.0, 0.1, 0.0)))
            w.add_message(cid, log_time=NS + k * NS // 10, data=raw, publish_time=NS)
        w.finish()
    assert PARSER.sniff(path)
    force = one(parse(path), StreamKind.FORCE, "rig").data
    np.testing.assert_allclose(force["fx"], [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(force["t"], [0.0, 0.1, 0.2, 0.3], atol=1e-12)
