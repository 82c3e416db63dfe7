"""TUM trajectory files: ``DIR/<trial>.<body>.tum`` per body and ``DIR/<trial>.reference.tum``.

One line per pose, ``timestamp tx ty tz qx qy qz qw``, space separated: the trial clock in s
(17 significant digits, the exact float, so a time window cuts the same samples as the tool's),
the world (z up) position in m and the body-to-world unit quaternion with **w last** (TUM's
order; the trial model stores w first). Lines starting with ``#`` are comments (evo skips
them). Poses as :mod:`ductam_logs.export.poses` builds them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ductam_logs import __version__
from ductam_logs.atomic import write_atomic
from ductam_logs.export.base import ExportFormat, FormatResult, safe_name
from ductam_logs.export.poses import PoseTrack, body_poses, reference_poses
from ductam_logs.export.prepare import PreparedTrial

__all__ = ["write_tum"]

_FMT = "%.17g %.9f %.9f %.9f %.10f %.10f %.10f %.10f"


def _write(path: Path, track: PoseTrack, trial_name: str) -> Path:
    rows = np.column_stack([track.t, track.xyz, track.q_wxyz[:, 1:], track.q_wxyz[:, 0]])
    header = (f"ductam-logs {__version__} TUM export: trial {trial_name}, body {track.body}\n"
              f"position: {track.position_source}; orientation: {track.orientation}\n"
              "world frame z up (m), quaternion body (FLU) to world, w last\n"
              "timestamp tx ty tz qx qy qz qw")

    def write(tmp: Path) -> None:
        np.savetxt(tmp, rows, fmt=_FMT, header=header, comments="# ")

    return write_atomic(path, write)


def write_tum(prepared: PreparedTrial, out_dir: Path, max_gap_s: float) -> FormatResult:
    """Write the TUM files of one trial; a trial without a pose stream gets a warning only."""
    trial = prepared.trial
    name = trial.meta.name
    files: list[Path] = []
    warnings: list[str] = []
    if not prepared.poses:
        warnings.append(f"{name}: no position stream: no TUM trajectory written")
    tracks = [body_poses(trial, s, max_gap_s) for s in prepared.poses]
    if prepared.reference is not None:
        tracks.append(reference_poses(trial, prepared.reference, max_gap_s))
    elif prepared.poses:
        warnings.append(f"{name}: no reference stream: {safe_name(name)}.reference.tum "
                        "not written")
    for i, track in enumerate(tracks):
        is_reference = prepared.reference is not None and i == len(tracks) - 1
        if track.body == "reference" and not is_reference:
            warnings.append(f"{name}: body 'reference' clashes with the reference's file "
                            "name: not written as TUM")
            continue
        if track.dropped:
            warnings.append(f"{name}: TUM {track.body}: {track.dropped} of "
                            f"{track.dropped + track.samples} poses left out (NaN position "
                            f"or no orientation within {max_gap_s} s)")
        if track.orientation.startswith("none"):
            warnings.append(f"{name}: TUM {track.body}: no orientation stream: identity "
                            "quaternions written")
        if track.samples == 0:
            warnings.append(f"{name}: TUM {track.body}: no pose left to write")
            continue
        path = out_dir / f"{safe_name(name)}.{safe_name(track.body)}.tum"
        files.append(_write(path, track, name))
    return FormatResult(ExportFormat.TUM, tuple(files), tuple(warnings))
