"""Bulk CDR decoding (parsers/ros/cdr_bulk.py) against rosbags' and mcap_ros2's deserializers.

Every message of every topic of the simulator's MCAP and of the real ROS 2 files in
../shared/data is decoded by ``decode_topic`` and compared, row for row, with the type's
``MessageSpec.rows`` applied to the same message deserialized by rosbags (and, for MCAP, by
mcap_ros2's own decoder); fixed-width rows, which the decoder gives as one float64 block, are
compared with ``np.asarray(rows, float64)``, what the type's builder reads. Topics with
sequences or strings of varying length exercise the fallback (blocks and single messages
interleaved), and the parser's output is compared with the per-message path.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sim_writer_fixtures import synthetic_result

from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.ros import cdr_bulk, mcap_raw
from ductam_logs.parsers.ros.bag import RosbagParser
from ductam_logs.parsers.ros.cdr_bulk import compile_layout, decode_topic
from ductam_logs.parsers.ros.messages import spec_for
from ductam_logs.parsers.ros.typesys import msgdef_text, typestore
from ductam_logs.sim.writers.mcap_ros2 import write_onboard_mcap


def _same_row(bulk: Any, values: tuple[Any, ...]) -> bool:
    """A bulk row equals the spec's row: exactly (tuples), or as the builder reads it (a row
    of a float64 block against ``np.asarray(values, float64)``, NaN equal to NaN)."""
    if isinstance(bulk, np.ndarray):
        want = np.asarray(values, dtype=np.float64)
        return bulk.dtype == np.float64 and np.array_equal(bulk, want, equal_nan=True)
    return _same(bulk, values)


def _same(a: Any, b: Any) -> bool:
    """Equal values of the same Python type (NaN equal to NaN), tuples element by element."""
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if type(a) is not type(b):
        return False
    return bool(a == b) or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def _topics(path: Path) -> Iterator[tuple[str, str, list[bytes], Any, Any]]:
    """(topic, msgtype, raw messages in log order, bag typestore, rosbags deserialize)."""
    from rosbags.highlevel import AnyReader

    own = typestore(2)
    with AnyReader([path], default_typestore=own) as reader:
        for conn in reader.connections:
            if spec_for(conn.msgtype) is None:
                continue
            raws = [bytes(raw) for _, _, raw in reader.messages(connections=[conn])]
            store = reader.typestore if conn.msgtype in reader.typestore.fielddefs else own
            yield conn.topic, conn.msgtype, raws, store, store.deserialize_cdr


def _check_against_rosbags(path: Path) -> dict[str, int]:
    """Bulk rows == spec.rows(rosbags message) for every bulk-decoded message; counts."""
    decoded: dict[str, int] = {}
    for topic, msgtype, raws, store, deser in _topics(path):
        spec = spec_for(msgtype)
        assert spec is not None
        bulk = decode_topic(raws, msgtype, store.fielddefs)
        if bulk is None:
            continue
        decoded[topic] = len(bulk.index)
        for k, i in enumerate(bulk.index.tolist()):
            ((group, header, values),) = list(spec.rows(deser(raws[i], msgtype)))
            assert bulk.groups[k] == group, (topic, i)
            assert int(bulk.header_ns[k]) == header, (topic, i)
            assert _same_row(bulk.values[k], values), (topic, i, bulk.values[k], values)
    return decoded


@pytest.fixture(scope="module")
def sim_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from sim_cache import simulate_cached

    run = simulate_cached("figure8", "duct", seed=0, duration_s=3.0)
    return write_onboard_mcap(run, tmp_path_factory.mktemp("bulk") / "onboard.mcap").path


def test_simulator_mcap_value_for_value_rosbags(sim_mcap: Path) -> None:
    decoded = _check_against_rosbags(sim_mcap)
    # poses, ESC status (a sequence of 6 items with headers), setpoints and IMU all in bulk
    assert {"/mavros/esc_status/status", "/mavros/setpoint_raw/local",
            "/mavros/imu/data"} <= set(decoded)
    assert any(t.endswith("/pose") for t in decoded)
    assert all(n > 0 for n in decoded.values())


def test_simulator_mcap_value_for_value_mcap_ros2(sim_mcap: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    store = typestore(2)
    by_topic: dict[str, tuple[str, list[bytes], list[Any]]] = {}
    with sim_mcap.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=True):
            assert schema is not None
            entry = by_topic.setdefault(channel.topic, (schema.name, [], []))
            entry[1].append(message.data)
            entry[2].append(decoded)
    checked = 0
    for typename, raws, msgs in by_topic.values():
        spec = spec_for(typename)
        assert spec is not None
        bulk = decode_topic(raws, typename, store.fielddefs)
        if bulk is None:
            continue
        for k, i in enumerate(bulk.index.tolist()):
            ((group, header, values),) = list(spec.rows(msgs[i]))
            assert bulk.groups[k] == group
            assert int(bulk.header_ns[k]) == header
            assert _same_row(bulk.values[k], values), (typename, i)
            checked += 1
    assert checked > 1000


def test_shared_ros2_files_value_for_value(shared_data: Path) -> None:
    evo = _check_against_rosbags(shared_data / "bags" / "evo_nav2_turtlebot.mcap")
    assert evo.get("/odom") == 2639 and evo.get("/amcl_pose") == 135
    px4 = _check_against_rosbags(shared_data / "aerial" / "ats_ros2bag_killed_on_contact")
    assert any("vehicle_attitude" in t for t in px4)
    assert any("vehicle_odometry" in t for t in px4)


def _refuse(*args: Any, **kwargs: Any) -> Any:
    raise mcap_raw.McapRawError("reference run: rosbags reads the file")


def _parse_both(path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, Any]:
    bulk = RosbagParser().parse(path, ParseOptions())
    with monkeypatch.context() as m:
        m.setattr(cdr_bulk, "decode_topic", lambda *a, **k: None)
        m.setattr(mcap_raw, "read_topics", _refuse)
        single = RosbagParser().parse(path, ParseOptions())
    return bulk, single


def _assert_same_source(a: Any, b: Any) -> None:
    assert [(s.kind, s.body, s.topic) for s in a.streams] == \
        [(s.kind, s.body, s.topic) for s in b.streams]
    for x, y in zip(a.streams, b.streams, strict=True):
        assert x.data.equals(y.data), (x.kind, x.topic)
    assert [i.message for i in a.issues] == [i.message for i in b.issues]
    assert dict(a.info.details) == dict(b.info.details)


def test_parser_output_unchanged(sim_mcap: Path, shared_data: Path,
                                 monkeypatch: pytest.MonkeyPatch,
                                 tmp_path: Path) -> None:
    rig = write_onboard_mcap(synthetic_result(with_rig="stand"), tmp_path / "rig.mcap").path
    for path in (sim_mcap, rig, shared_data / "bags" / "evo_nav2_turtlebot.mcap",
                 shared_data / "aerial" / "ats_ros2bag_killed_on_contact"):
        a, b = _parse_both(path, monkeypatch)
        assert a.streams
        _assert_same_source(a, b)


def _header(i: int, frame_id: str = "") -> dict[str, object]:
    """The i-th message's header: 100 messages a second from t = 10 s."""
    return {"stamp": {"sec": 10 + i // 100, "nanosec": (i % 100) * 10_000_000},
            "frame_id": frame_id}


def _mcap_of(path: Path, msgtype: str, topic: str, messages: list[dict[str, object]]) -> Path:
    """``messages`` of ``msgtype`` on ``topic`` (the i-th logged 1 ms after its stamp)."""
    from mcap_ros2.writer import Writer

    store = typestore(2)
    with path.open("wb") as fh:
        writer = Writer(fh)
        schema = writer.register_msgdef(msgtype, msgdef_text(msgtype, 2, store))
        for i, msg in enumerate(messages):
            t = 10_000_000_000 + i * 10_000_000 + 1_000_000
            writer.write_message(topic, schema, msg, log_time=t, publish_time=t)
        writer.finish()
    return path


def _esc_mcap(path: Path, lengths: list[int]) -> Path:
    """ESCStatus messages whose ``esc_status`` sequence has the given lengths."""
    messages = [{"header": _header(i),
                 "esc_status": [{"header": _header(i), "rpm": 1000 + 10 * i + e,
                                 "voltage": 16.0, "current": 0.5 * e} for e in range(n)]}
                for i, n in enumerate(lengths)]
    return _mcap_of(path, "mavros_msgs/msg/ESCStatus", "/mavros/esc_status/status", messages)


def test_sequences_of_other_lengths_fall_back(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    # 6 items mostly; lengths 0..7 sprinkled in: more layouts than MAX_LAYOUTS
    lengths = [6] * 200
    for k, n in enumerate([0, 1, 2, 3, 4, 5, 7, 8]):
        lengths[20 * k + 5] = n
    path = _esc_mcap(tmp_path / "esc.mcap", lengths)
    decoded = _check_against_rosbags(path)
    n_bulk = decoded["/mavros/esc_status/status"]
    assert 200 - len(set(lengths)) + cdr_bulk.MAX_LAYOUTS <= n_bulk < 200
    a, b = _parse_both(path, monkeypatch)
    _assert_same_source(a, b)
    assert a.info.details["messages_read"] == "200"


def test_layout_rejects_a_sample_that_does_not_fit() -> None:
    store = typestore(2)
    raw = store.serialize_cdr(store.types["geometry_msgs/msg/Vector3"](1.0, 2.0, 3.0),
                              "geometry_msgs/msg/Vector3")
    layout = compile_layout(bytes(raw), "geometry_msgs/msg/Vector3", store.fielddefs)
    rec = np.frombuffer(bytes(raw), dtype=layout.dtype)
    assert (float(rec["x"][0]), float(rec["z"][0])) == (1.0, 3.0)
    with pytest.raises(cdr_bulk.LayoutError):
        compile_layout(bytes(raw)[:-4], "geometry_msgs/msg/Vector3", store.fielddefs)
    with pytest.raises(cdr_bulk.LayoutError):
        compile_layout(bytes(raw) + b"\0" * 8, "geometry_msgs/msg/Vector3", store.fielddefs)


def _pose_mcap(path: Path, frames: list[str]) -> Path:
    """PoseStamped messages on one topic whose ``header.frame_id`` is ``frames[i]``."""
    messages = []
    for i, frame in enumerate(frames):
        a = 0.01 * i
        pose = {"position": {"x": np.cos(a), "y": np.sin(a), "z": 1.0 + 0.001 * i},
                "orientation": {"w": np.cos(a / 2), "x": 0.0, "y": 0.0, "z": np.sin(a / 2)}}
        messages.append({"header": _header(i, frame), "pose": pose})
    return _mcap_of(path, "geometry_msgs/msg/PoseStamped", "/vrpn_client_node/DuctAM/pose",
                    messages)


def test_float_blocks_mixed_with_single_messages(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    # frame ids of 9 lengths: MAX_LAYOUTS of them in float64 blocks, the rest one by one,
    # interleaved in the topic's order; the parsed streams equal the per-message path's
    frames = ["world"] * 300
    for k, name in enumerate(["w", "wo", "wor", "worl", "world1", "world12", "world123", "m"]):
        for j in range(3):
            frames[37 * k + 11 * j + 3] = name
    path = _pose_mcap(tmp_path / "poses.mcap", frames)
    decoded = _check_against_rosbags(path)
    n_bulk = decoded["/vrpn_client_node/DuctAM/pose"]
    assert 0 < n_bulk < 300
    bulk = decode_topic([bytes(r) for _, _, r in _topics_raw(path)],
                        "geometry_msgs/msg/PoseStamped", typestore(2).fielddefs)
    assert bulk is not None and isinstance(bulk.values, np.ndarray)
    assert bulk.values.shape == (n_bulk, 7)
    a, b = _parse_both(path, monkeypatch)
    _assert_same_source(a, b)
    assert len(a.streams[0].data) == 300


def _topics_raw(path: Path) -> list[tuple[Any, int, bytes]]:
    from rosbags.highlevel import AnyReader

    with AnyReader([path], default_typestore=typestore(2)) as reader:
        return list(reader.messages())


def test_packed_raw_messages_equal_mcap_readers(tmp_path: Path) -> None:
    # poses written out of log-time order: read_topics sorts them (stable) and packs them;
    # every message's log time and bytes equal the mcap library's, sorted the same way
    from mcap.reader import make_reader

    frames = ["world"] * 120
    frames[7] = "w"                          # one message of another length
    path = _pose_mcap(tmp_path / "poses.mcap", frames)
    with path.open("rb") as fh:
        want = [(m.log_time, bytes(m.data)) for _, _, m in make_reader(fh).iter_messages()]
    shuffled = tmp_path / "shuffled.mcap"
    _rewrite_in_order(path, shuffled, [*range(60, 120), *range(60)])
    got_t, got = mcap_raw.read_topics(shuffled, {"/vrpn_client_node/DuctAM/pose"})[
        "/vrpn_client_node/DuctAM/pose"]
    assert got_t.tolist() == [t for t, _ in want]
    assert [got[i] for i in range(len(got))] == [b for _, b in want]
    same = np.flatnonzero(got.lengths == got.lengths[0])
    block = got.block(same, int(got.lengths[0]))
    assert [bytes(r) for r in block] == [want[i][1] for i in same.tolist()]


def _rewrite_in_order(src: Path, dst: Path, order: list[int]) -> None:
    """``src``'s messages written to ``dst`` in the file order ``order`` (same log times)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with src.open("rb") as fh:
        msgs = [(s, c, m) for s, c, m in make_reader(fh).iter_messages()]
    with dst.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        schema, channel, _ = msgs[0]
        assert schema is not None
        sid = w.register_schema(schema.name, schema.encoding, schema.data)
        cid = w.register_channel(channel.topic, channel.message_encoding, sid)
        for i in order:
            m = msgs[i][2]
            w.add_message(cid, m.log_time, m.data, m.publish_time)
        w.finish()


def test_a_bag_with_its_own_definitions_builds_no_packaged_store(sim_mcap: Path) -> None:
    """The MCAP carries every schema: the parser reads it without building its Humble store
    (``LazyTypestore``), in a fresh interpreter; the streams are those of a parse in this one."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from ductam_logs.parsers.base import ParseOptions\n"
        "from ductam_logs.parsers.ros.bag import RosbagParser\n"
        f"out = RosbagParser().parse(Path({str(sim_mcap)!r}), ParseOptions())\n"
        "assert 'rosbags.typesys.stores.ros2_humble' not in sys.modules\n"
        "print(sorted((s.kind.value, s.body or '', len(s.data)) for s in out.streams))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    here = RosbagParser().parse(sim_mcap, ParseOptions())
    assert done.stdout.strip() == str(sorted((s.kind.value, s.body or '', len(s.data))
                                             for s in here.streams))


def test_lazy_typestore_is_the_packaged_store() -> None:
    from ductam_logs.parsers.ros.typesys import LazyTypestore

    lazy = LazyTypestore(2)
    assert lazy.get() is lazy.get()
    assert set(lazy.fielddefs) == set(typestore(2).fielddefs)
    assert "px4_msgs/msg/VehicleOdometry" in lazy.fielddefs
