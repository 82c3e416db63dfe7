"""ULog writer benchmark: our writer against pyulog's re-serialiser, side by side.

The real PX4 sample log is parsed once with pyulog (topics without nested types); then, in
interleaved runs, the same topic data are written

* by ours: :func:`ductam_logs.sim.writers.ulog.write_ulog_topics` from the numpy data, and
* by pyulog: ``ULog.write_ulog`` of the parsed object (the only writer pyulog has),

and the median wall time of each, the MB/s and the ratio (ours / pyulog) are printed. A check
that pyulog reads our file back to the same sample counts comes first.

Usage::

    /work/venv/bin/python bench/sim_writers.py [--runs 5] [--log PATH.ulg]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pandas as pd
from _timing import interleaved_medians  # bench/ is the script's directory

_ROOT = Path(__file__).resolve().parents[1]
_DEFAULT_LOG = _ROOT.parent / "shared" / "data" / "ulog" / "pyulog_sample.ulg"


def main() -> int:
    from pyulog import ULog

    from ductam_logs.sim.writers.ulog import write_ulog_topics

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--log", type=Path, default=_DEFAULT_LOG)
    args = ap.parse_args()

    full = ULog(str(args.log))
    flat = sorted({d.name for d in full.data_list if not any("." in k for k in d.data)})
    parsed = ULog(str(args.log), message_name_filter_list=flat)
    topics = [(d.name, pd.DataFrame(d.data)) for d in parsed.data_list]
    samples = sum(len(f) for _, f in topics)

    with tempfile.TemporaryDirectory() as tmp:
        ours_path, theirs_path = Path(tmp) / "ours.ulg", Path(tmp) / "pyulog.ulg"

        def ours() -> None:
            write_ulog_topics(ours_path, topics)

        def theirs() -> None:
            parsed.write_ulog(str(theirs_path))

        ours()
        back = ULog(str(ours_path))
        counts = {d.name: len(d.data["timestamp"]) for d in back.data_list}
        expected = {d.name: len(d.data["timestamp"]) for d in parsed.data_list}
        if counts != expected:
            print(f"MISMATCH: our file reads back {counts}, expected {expected}")
            return 1
        t_ours, t_theirs = interleaved_medians(ours, theirs, args.runs)
        mb_ours = ours_path.stat().st_size / 1e6
        mb_theirs = theirs_path.stat().st_size / 1e6
    print(f"log: {args.log.name}: {len(topics)} topics without nested types, {samples} samples")
    print(f"ours   (write_ulog_topics): {t_ours * 1e3:8.1f} ms  {mb_ours / t_ours:7.1f} MB/s"
          f"  ({mb_ours:.2f} MB)")
    print(f"pyulog (ULog.write_ulog)  : {t_theirs * 1e3:8.1f} ms  {mb_theirs / t_theirs:7.1f} MB/s"
          f"  ({mb_theirs:.2f} MB)")
    print(f"ratio ours / pyulog: {t_ours / t_theirs:.2f} (median of {args.runs} runs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
