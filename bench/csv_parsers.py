"""CSV parser throughput on large synthetic exports, side by side with ``pandas.read_csv``.

The shared sample CSVs are small (35 KB - 0.7 MB), so their timings are dominated by fixed
costs; this benchmark writes larger files of each layout into a temporary directory (a
Tracker ``Objects`` export with 2 bodies, a Nexus ``Trajectories`` export with 51 markers and
CRLF, a Motive 1.23 export with 1 rigid body and 3 markers, a force-scale log) and times the
project's parser on each against plain ``pandas.read_csv`` of the same file from its first
data row (the floor: reading the numbers and nothing else). Runs are interleaved (ours, pandas,
ours, ...); the median of ``--runs`` is reported as MB/s and as a time ratio.

Usage::

    /work/venv/bin/python bench/csv_parsers.py [--runs 5] [--frames 100000]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from _timing import interleaved_medians  # bench/ is the script's directory

from ductam_logs.parsers import PARSERS, ParseOptions


def _write(path: Path, header: list[str], data: np.ndarray, fmt: list[str], eol: str) -> None:
    with path.open("w", newline="") as fh:
        fh.write(eol.join(header) + eol)
        np.savetxt(fh, data, fmt=fmt, delimiter=",", newline=eol)


def make_files(directory: Path, frames: int) -> list[tuple[str, Path, int]]:
    """(parser name, path, number of header lines) of each synthetic file."""
    rng = np.random.default_rng(0)
    out = []
    n = frames
    fr = np.arange(1, n + 1)
    tracker = directory / "tracker_objects.csv"
    scale = np.array([1.0, 1.0, 1.0, 1e3, 1e3, 1e3] * 2)
    _write(tracker, ["Objects", "100",
                     ",,Global Angle DuctAM:DuctAM,,,,,,Global Angle cart:cart,,,,,",
                     "Frame,Sub Frame," + ",".join(["RX,RY,RZ,TX,TY,TZ"] * 2),
                     ",," + ",".join(["rad,rad,rad,mm,mm,mm"] * 2)],
           np.column_stack([fr, np.zeros(n), rng.normal(size=(n, 12)) * scale]),
           ["%d", "%d"] + ["%.6g"] * 12, "\n")
    out.append(("vicon-csv", tracker, 5))
    m = max(n // 5, 1)
    nexus = directory / "nexus_trajectories.csv"
    _write(nexus, ["Trajectories", "100", ",," + ",".join(f"S:m{k},," for k in range(51)),
                   "Frame,Sub Frame," + ",".join(["X,Y,Z"] * 51), ",," + ",".join(["mm"] * 153)],
           np.column_stack([np.arange(1, m + 1), np.zeros(m), rng.normal(size=(m, 153)) * 1e3]),
           ["%d", "%d"] + ["%.6g"] * 153, "\r\n")
    out.append(("vicon-csv", nexus, 5))
    motive = directory / "motive_123.csv"
    types = ["Rigid Body"] * 7 + ["Marker"] * 9
    names = ["DuctAM"] * 7 + [f"DuctAM:M{k // 3}" for k in range(9)]
    _write(motive, [
        "Format Version,1.23,Take Name,bench,Capture Frame Rate,240,Export Frame Rate,240,"
        "Rotation Type,Quaternion,Length Units,Meters,Coordinate Space,Global", "",
        ",Type," + ",".join(types), ",Name," + ",".join(names), ",ID," + ",".join(["1"] * 16),
        ",," + ",".join(["Rotation"] * 4 + ["Position"] * 12),
        "Frame,Time (Seconds)," + ",".join(["X", "Y", "Z", "W"] + ["X", "Y", "Z"] * 4)],
        np.column_stack([fr - 1, (fr - 1) / 240, rng.normal(size=(n, 16))]),
        ["%d", "%.6f"] + ["%.6f"] * 16, "\r\n")
    out.append(("motive-csv", motive, 7))
    force = directory / "scale.csv"
    _write(force, ["time_s,force_g"], np.column_stack([(fr - 1) / 80, rng.normal(size=n) * 500]),
           ["%.4f", "%.2f"], "\n")
    out.append(("force-csv", force, 1))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="timed runs per file (median)")
    ap.add_argument("--frames", type=int, default=100_000, help="rows of the Tracker file")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        files = make_files(Path(tmp), args.frames)
        print(f"runs per file: {args.runs} (median), interleaved with pandas.read_csv\n")
        print("| file | parser | MB | ours MB/s | pandas.read_csv MB/s | ratio (time) |")
        print("|---|---|---:|---:|---:|---:|")
        for name, path, skip in files:
            parser = PARSERS[name]
            mb = path.stat().st_size / 1e6
            ours, theirs = interleaved_medians(lambda p=parser, f=path: p.parse(f, ParseOptions()),
                                   lambda f=path, s=skip: pd.read_csv(f, skiprows=s, header=None),
                                   args.runs)
            print(f"| {path.name} | {name} | {mb:.1f} | {mb / ours:.1f} | {mb / theirs:.1f} "
                  f"| {ours / theirs:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
