"""The motion capture of a simulated run as a Vicon Tracker ``Objects`` CSV (``mocap.csv``).

Layout, as Tracker exports it (compare ``../shared/data/mocap/vicon_tracker_objects.csv``)::

    Objects
    100
    ,,Global Angle DuctAM:DuctAM,,,,,,Global Angle cart:cart,,,,,,
    Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ
    ,,rad,rad,rad,mm,mm,mm,rad,rad,rad,mm,mm,mm
    1,0,-0.00376106,-0.329445,...
    (blank line)

One column group per tracked subject (the vehicle's subject first, then the objects in stream
order): RX, RY, RZ the helical rotation vector (axis * angle, rad) of the body-to-world rotation,
TX, TY, TZ the position in mm, both in the mocap's z-up world. Numbers have 6 significant
digits (``%g``), as Tracker writes them. Frame ``n`` is sim time
``SimClocks.vicon_frame1_s + (n - 1) / 100``; every frame from 1 to the last is a row, and a
subject that is occluded (NaN in the recording) or has no sample in a frame has empty cells.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import SimError
from ductam_logs.model import rotations
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers._files import write_text_atomic
from ductam_logs.sim.writers._streams import Poses, bodies_with_positions, poses_of

__all__ = ["VICON_RATE_HZ", "mocap_subjects", "vicon_csv_text", "vicon_frames",
           "write_vicon_csv"]

#: Vicon frame rate of the written CSV (Hz).
VICON_RATE_HZ: Final = 100
#: A mocap sample must lie within this fraction of a frame period of its frame's time.
_FRAME_TOL = 0.05


def mocap_subjects(result: SimResult) -> tuple[str, ...]:
    """Subjects of the recording's mocap: the vehicle's subject first, then the others."""
    found = bodies_with_positions(result.recording.mocap)
    first = result.recording.vehicle_subject
    return ((first,) if first in found else ()) + tuple(b for b in found if b != first)


def vicon_frames(t_s: npt.ArrayLike, frame1_s: float, where: str = "mocap",
                 ) -> npt.NDArray[np.int64]:
    """Vicon frame numbers (1-based) of sim times on the 100 Hz grid starting at ``frame1_s``.

    Raises:
        SimError: a time before frame 1 or off the frame grid (more than 5 % of a period).
    """
    t = np.asarray(t_s, dtype=np.float64)
    x = (t - frame1_s) * VICON_RATE_HZ
    n = np.round(x)
    off = np.abs(x - n) > _FRAME_TOL
    if off.any() or (n.size and n.min() < 0):
        i = int(np.argmax(off | (n < 0)))
        raise SimError(where, f"sample at sim t = {t[i]:.6f} s is not on the {VICON_RATE_HZ} Hz "
                       f"frame grid from vicon_frame1_s = {frame1_s} s")
    return (n + 1).astype(np.int64)


def _fmt(values: npt.NDArray[np.float64]) -> npt.NDArray[np.str_]:
    """``%g`` strings (6 significant digits), empty for NaN."""
    out = np.char.mod("%g", np.where(np.isfinite(values), values, 0.0))
    return np.where(np.isfinite(values), out, "")


def _columns(p: Poses, frames: npt.NDArray[np.int64], n_frames: int,
             ) -> npt.NDArray[np.float64]:
    """(n_frames, 6) RX RY RZ (rad) TX TY TZ (mm) of one subject, NaN where missing."""
    out = np.full((n_frames, 6), np.nan)
    ok = p.valid
    if ok.any():
        rv = rotations.as_rotvec(rotations.from_quat_wxyz(p.q[ok]))  # scipy's, bit for bit
        out[frames[ok] - 1, :3] = rv
        out[frames[ok] - 1, 3:] = p.p[ok] * 1000.0
    return out


def vicon_csv_text(result: SimResult) -> str:
    """The CSV text (``\\n`` line ends).

    Raises:
        SimError: the recording has no mocap position stream, or samples off the frame grid.
    """
    subjects = mocap_subjects(result)
    if not subjects:
        raise SimError("mocap", "the recording has no mocap position stream to write")
    poses = []
    for s in subjects:
        p = poses_of(result.recording.mocap, s)
        assert p is not None
        poses.append(p)
    frames = [vicon_frames(p.t, result.clocks.vicon_frame1_s, f"mocap {p.body}") for p in poses]
    n_frames = max(int(f.max()) if f.size else 0 for f in frames)
    blocks = [_columns(p, f, n_frames) for p, f in zip(poses, frames, strict=True)]
    values = np.concatenate(blocks, axis=1) if blocks else np.zeros((n_frames, 0))
    names = ",," + "".join(f"Global Angle {s}:{s},,,,,," for s in subjects)
    header = ",".join(["Frame", "Sub Frame"] + ["RX", "RY", "RZ", "TX", "TY", "TZ"] * len(subjects))
    units = ",," + ",".join(["rad", "rad", "rad", "mm", "mm", "mm"] * len(subjects))
    cells = _fmt(values)
    frame_col = np.arange(1, n_frames + 1).astype(str)
    rows = [",".join((frame_col[i], "0", *cells[i])) for i in range(n_frames)]
    lines = ["Objects", str(VICON_RATE_HZ), names, header, units, *rows, ""]
    return "\n".join(lines) + "\n"


def write_vicon_csv(result: SimResult, path: Path) -> Path:
    """Write :func:`vicon_csv_text` to ``path`` atomically; returns ``path``."""
    return write_text_atomic(Path(path), vicon_csv_text(result))
