"""Parquet export benchmark: ``export --to parquet`` against pyarrow writing the same frames.

A 10-minute simulated figure-8 flight (ULog + Vicon CSV; written once and cached) is loaded
once; then, in interleaved runs (so both see the same load),

* ours: :func:`ductam_logs.export.export_trial` with ``formats="parquet"`` and the default
  options (clock alignment, hive directories, atomic renames, per-file metadata, trial.json),
* pyarrow: ``pq.write_table(pa.Table.from_pandas(frame))`` of every stream's frame of the same
  (aligned) trial into one directory,

and the medians, the ratio (goal: within 2x) and the load average are printed. The same with
``align=False`` is printed too, to show what the alignment costs.

Usage::

    /work/main/.venv/bin/python bench/export.py [--runs 5] [--work /tmp/ductam-bench-export]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from _timing import interleaved_medians  # bench/ is the script's directory

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _long_flight(work: Path) -> Path:
    target = work / "figure8-duct-600s-ulog-csv"
    if (target / "trial.toml").is_file():
        return target
    from ductam_logs.sim import simulate
    from ductam_logs.sim.writers import write_trial

    print("simulating a 10-minute figure-8 flight (once; cached) ...", flush=True)
    result = simulate("figure8", "duct", seed=0, duration_s=600.0)
    return write_trial(result, target, formats=("ulog", "csv"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--work", type=Path, default=Path("/tmp/ductam-bench-export"))
    args = parser.parse_args()
    work: Path = args.work
    work.mkdir(parents=True, exist_ok=True)
    print(f"cores: {os.cpu_count()}, load average at start: {os.getloadavg()}")

    import ductam_logs
    from ductam_logs.export import ExportOptions, export_trial
    from ductam_logs.metrics.alignment import align_trial

    trial = ductam_logs.load(_long_flight(work))
    aligned = align_trial(trial).trial
    rows = sum(s.samples for s in trial.streams)
    print(f"trial {trial.meta.name}: {len(trial.streams)} streams, {rows} rows")
    ours_dir, theirs_dir = work / "out-export", work / "out-pyarrow"

    def ours(align: bool = True) -> None:
        export_trial(trial, "parquet", ours_dir, ExportOptions(align=align))

    def theirs() -> None:
        shutil.rmtree(theirs_dir, ignore_errors=True)
        theirs_dir.mkdir(parents=True)
        for i, s in enumerate(aligned.streams):
            pq.write_table(pa.Table.from_pandas(s.data, preserve_index=False),
                           theirs_dir / f"{i:03d}.parquet")

    a, b = interleaved_medians(ours, theirs, args.runs)
    c, d = interleaved_medians(lambda: ours(False), theirs, args.runs)
    mb = sum(p.stat().st_size for p in ours_dir.rglob("*.parquet")) / 1e6
    print(f"export --to parquet ({mb:.1f} MB): {a:.3f} s; pyarrow direct: {b:.3f} s; "
          f"ratio {a / b:.2f}x (goal <= 2x), median of {args.runs}")
    print(f"  without clock alignment: {c:.3f} s vs {d:.3f} s; ratio {c / d:.2f}x")
    print(f"load average at end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
