"""Poses (position + orientation at one time) of a body, as TUM and MCAP write them.

The position stream sets the times (its own samples, never resampled). The orientation is the
body's attitude stream from the same source when there is one (else the first other source's),
slerped at the position times under the rule of :mod:`ductam_logs.export.resample`. Positions
with a NaN and positions whose orientation would need a gap to be bridged are left out and
counted. A body without any attitude gets the identity orientation, and a warning says so.

The reference's orientation: the attitude setpoint of the reference's source when there is one,
else its yaw setpoint (roll = pitch = 0), else identity (said in a warning).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.export.resample import slerp_gapped
from ductam_logs.model.frames import quat_from_euler_zyx
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = ["PoseTrack", "body_poses", "reference_poses"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class PoseTrack:
    """Poses of one body: world (z up) positions in m, body-to-world (w, x, y, z) quaternions.

    Attributes:
        t: trial clock, s (N,). xyz: (N, 3) m. q_wxyz: (N, 4), Hamilton, scalar first.
        position_source / orientation: where positions and orientations came from (text).
        dropped: position samples left out (NaN position, or no orientation under the rule).
    """

    body: str
    t: FloatArray
    xyz: FloatArray
    q_wxyz: FloatArray
    position_source: str
    orientation: str
    dropped: int

    @property
    def samples(self) -> int:
        return int(self.t.size)


def _identity(n: int) -> FloatArray:
    q = np.zeros((n, 4))
    q[:, 0] = 1.0
    return q


def _track(body: str, position: Stream, q: FloatArray | None, orientation: str) -> PoseTrack:
    t = position.data["t"].to_numpy(np.float64)
    xyz = position.data[["x", "y", "z"]].to_numpy(np.float64)
    if q is None:
        q = _identity(t.size)
    ok = np.isfinite(xyz).all(axis=1) & np.isfinite(q).all(axis=1)
    return PoseTrack(body, t[ok], xyz[ok], q[ok], position.source, orientation,
                     int(ok.size - np.count_nonzero(ok)))


def body_poses(trial: Trial, position: Stream, max_gap_s: float) -> PoseTrack:
    """The poses of ``position.body`` at the times of ``position`` (see module doc)."""
    candidates = [s for s in trial.find(StreamKind.ATTITUDE, position.body) if s.samples]
    candidates.sort(key=lambda s: s.source != position.source)
    if not candidates:
        return _track(position.body, position, None, "none (identity written)")
    att = candidates[0]
    t = position.data["t"].to_numpy(np.float64)
    q = slerp_gapped(t, att.data["t"].to_numpy(np.float64),
                     att.data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64), max_gap_s)
    return _track(position.body, position, q, f"{att.source}:{att.topic or 'attitude'}")


def reference_poses(trial: Trial, reference: Stream, max_gap_s: float) -> PoseTrack:
    """The reference's poses at its own times (see module doc)."""
    t = reference.data["t"].to_numpy(np.float64)
    att = next((s for s in trial.find(StreamKind.ATTITUDE_REFERENCE, reference.body,
                                      reference.source) if s.samples), None)
    if att is not None:
        q = slerp_gapped(t, att.data["t"].to_numpy(np.float64),
                         att.data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64), max_gap_s)
        return _track("reference", reference, q, f"{att.source}:{att.topic or 'setpoint'}")
    yaw = reference.data["yaw"].to_numpy(np.float64)
    if np.isfinite(yaw).any():
        zeros = np.zeros_like(yaw)
        q = np.full((t.size, 4), np.nan)
        ok = np.isfinite(yaw)
        q[ok] = quat_from_euler_zyx(zeros[ok], zeros[ok], yaw[ok])
        return _track("reference", reference, q, "yaw setpoint (roll = pitch = 0)")
    return _track("reference", reference, None, "none (identity written)")
