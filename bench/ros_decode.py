"""ROS 2 MCAP decoding benchmark: the bag parser (bulk CDR) against rosbags and mcap_ros2.

On one ROS 2 MCAP (default: the onboard MCAP of the 10-minute simulated figure-8 flight that
``bench/report.py`` caches in its work directory), interleaved runs of

* ours: ``RosbagParser().parse(path, ParseOptions())`` (whole parse: streams built, sha256);
* rosbags: ``AnyReader`` reading and deserializing every message (``reader.deserialize``);
* mcap_ros2: ``mcap`` reader with mcap_ros2's ``DecoderFactory`` decoding every message;
* (``--per-message``) ours with the bulk decoder switched off (the previous path: rosbags
  reading and deserializing, then rows per message).

Medians of ``--runs`` runs and the load average are printed.

Usage::

    PYTHONPATH=$PWD /work/main/.venv/bin/python bench/ros_decode.py [--runs 5] [--mcap PATH]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

DEFAULT = Path("/tmp/ductam-bench-report/figure8-duct-600s/onboard.mcap")


def main() -> int:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    from ductam_logs.parsers.base import ParseOptions
    from ductam_logs.parsers.ros import cdr_bulk, mcap_raw
    from ductam_logs.parsers.ros.bag import RosbagParser
    from ductam_logs.parsers.ros.typesys import typestore

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--mcap", type=Path, default=DEFAULT)
    ap.add_argument("--per-message", action="store_true")
    args = ap.parse_args()
    path: Path = args.mcap
    print(f"{path} ({path.stat().st_size / 1e6:.1f} MB); cores {os.cpu_count()}, "
          f"load average at start {os.getloadavg()}")

    def ours() -> None:
        RosbagParser().parse(path, ParseOptions())

    def rosbags() -> None:
        with AnyReader([path], default_typestore=typestore(2)) as reader:
            for conn, _t, raw in reader.messages():
                reader.deserialize(raw, conn.msgtype)

    def mcap_ros2() -> None:
        with path.open("rb") as fh:
            for _ in make_reader(fh, decoder_factories=[DecoderFactory()]) \
                    .iter_decoded_messages(log_time_order=False):
                pass

    def per_message() -> None:
        saved = cdr_bulk.decode_topic, mcap_raw.read_topics

        def refuse(*a: object, **k: object) -> mcap_raw.TopicMessages:
            raise mcap_raw.McapRawError("off")

        cdr_bulk.decode_topic = lambda *a, **k: None  # type: ignore[assignment]
        mcap_raw.read_topics = refuse  # type: ignore[assignment]
        try:
            ours()
        finally:
            cdr_bulk.decode_topic, mcap_raw.read_topics = saved

    cases: list[tuple[str, Callable[[], None]]] = [
        ("ours (RosbagParser.parse, bulk CDR)", ours), ("rosbags AnyReader + deserialize",
                                                        rosbags),
        ("mcap + mcap_ros2 DecoderFactory", mcap_ros2)]
    if args.per_message:
        cases.append(("ours, bulk off (per-message path)", per_message))
    for _, fn in cases:
        fn()                                     # warm-up: imports, page cache
    times: dict[str, list[float]] = {name: [] for name, _ in cases}
    for _ in range(args.runs):
        for name, fn in cases:
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    base = statistics.median(times[cases[0][0]])
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"{name:38s} median {med:6.2f} s  ({med / base:4.1f}x ours)  runs "
              f"{', '.join(f'{t:.2f}' for t in ts)}")
    print(f"load average at end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
