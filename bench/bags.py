"""Bag / MCAP parser benchmark: ours against the bare reference readers, side by side.

* every shared bag: median time of ``RosbagParser().parse(path)`` against
  ``rosbags.highlevel.AnyReader`` reading and deserializing the same topics (the least any
  reader must do), and their ratio;
* a ROS 2 mcap bag directory written here (30 000 PoseStamped + 15 000 mavros ESCStatus), the
  same comparison;
* a JSON MCAP written here (20 000 ``foxglove.PoseInFrame`` messages): ``McapJsonParser``
  against ``mcap.reader.make_reader(...).iter_messages()`` plus ``json.loads`` per message.

Runs are interleaved (ours, reference, ours, ...) after one untimed warm-up of each.

Usage::

    /work/venv/bin/python bench/bags.py [--runs 5] [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from _timing import interleaved_medians  # bench/ is the script's directory

_ROOT = Path(__file__).resolve().parents[1]
_DEFAULT_DATA = _ROOT.parent / "shared" / "data"


def _rosbags_reference(path: Path) -> Callable[[], object]:
    from rosbags.highlevel import AnyReader

    from ductam_logs.parsers.ros.messages import spec_for
    from ductam_logs.parsers.ros.typesys import typestore

    version = 1 if path.suffix == ".bag" else 2

    def run() -> int:
        n = 0
        with AnyReader([path], default_typestore=typestore(version)) as reader:
            conns = [c for c in reader.connections if spec_for(c.msgtype) is not None]
            for conn, _, raw in reader.messages(connections=conns):
                reader.deserialize(raw, conn.msgtype)
                n += 1
        return n

    return run


def _json_mcap(path: Path, n: int) -> Path:
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="bench")
        sid = w.register_schema(name="foxglove.PoseInFrame", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/mocap/drone", message_encoding="json", schema_id=sid)
        for k in range(n):
            t = 10**9 + k * 10**7
            msg = {"timestamp": {"sec": t // 10**9, "nsec": t % 10**9}, "frame_id": "world",
                   "pose": {"position": {"x": k * 1e-3, "y": 1.0, "z": 2.0},
                            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}
            w.add_message(cid, log_time=t, data=json.dumps(msg).encode(), publish_time=t)
        w.finish()
    return path


def _synthetic_bag(path: Path, n: int) -> Path:
    """A ROS 2 mcap bag directory: ``n`` vrpn poses at 100 Hz and ``n // 2`` ESC statuses."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from ductam_logs.parsers.ros.typesys import typestore

    ts = typestore(2)
    T = ts.types

    def header(ns: int) -> Any:
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id="world")

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        pose_c = w.add_connection("/vrpn_client_node/DuctAM/pose",
                                  "geometry_msgs/msg/PoseStamped", typestore=ts)
        esc_c = w.add_connection("/mavros/esc_status/status", "mavros_msgs/msg/ESCStatus",
                                 typestore=ts)
        for k in range(n):
            ns = 10**9 + k * 10**7
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=k * 1e-3, y=1.0, z=2.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
            msg = T["geometry_msgs/msg/PoseStamped"](header=header(ns), pose=pose)
            w.write(pose_c, ns, ts.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
            if k % 2 == 0:
                items = [T["mavros_msgs/msg/ESCStatusItem"](header=header(ns), rpm=9000 + i,
                                                            voltage=16.0, current=1.0)
                         for i in range(6)]
                esc = T["mavros_msgs/msg/ESCStatus"](header=header(ns), esc_status=items)
                w.write(esc_c, ns, ts.serialize_cdr(esc, "mavros_msgs/msg/ESCStatus"))
    return path


def _mcap_json_reference(path: Path) -> Callable[[], object]:
    from mcap.reader import make_reader

    def run() -> int:
        n = 0
        with path.open("rb") as fh:
            for _, _, msg in make_reader(fh).iter_messages():
                json.loads(msg.data)
                n += 1
        return n

    return run


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--data", type=Path, default=_DEFAULT_DATA)
    args = ap.parse_args()

    from ductam_logs.parsers.base import ParseOptions
    from ductam_logs.parsers.ros.bag import RosbagParser
    from ductam_logs.parsers.ros.mcap_json import McapJsonParser

    print(f"{'file':40s} {'ours s':>8s} {'ref s':>8s} {'ratio':>6s}  reference")
    bags = sorted((args.data / "bags").glob("*")) if (args.data / "bags").is_dir() else []
    for path in bags:
        if path.name.endswith(".md"):
            continue
        ours, ref = interleaved_medians(partial(RosbagParser().parse, path, ParseOptions()),
                                 _rosbags_reference(path), args.runs)
        print(f"{path.name:40s} {ours:8.3f} {ref:8.3f} {ours / ref:6.2f}  rosbags AnyReader "
              "+ deserialize")
    with tempfile.TemporaryDirectory() as tmp:
        bag = _synthetic_bag(Path(tmp) / "synthetic_bag", 30_000)
        ours, ref = interleaved_medians(partial(RosbagParser().parse, bag, ParseOptions()),
                                 _rosbags_reference(bag), args.runs)
        print(f"{'synthetic bag (30k poses + 15k ESC)':40s} {ours:8.3f} {ref:8.3f} "
              f"{ours / ref:6.2f}  rosbags AnyReader + deserialize")
        path = _json_mcap(Path(tmp) / "poses.mcap", 20_000)
        parser_j = McapJsonParser()
        ours, ref = interleaved_medians(lambda: parser_j.parse(path, ParseOptions()),
                                 _mcap_json_reference(path), args.runs)
        print(f"{'poses.mcap (20k foxglove JSON)':40s} {ours:8.3f} {ref:8.3f} {ours / ref:6.2f}"
              "  mcap make_reader + json.loads")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
