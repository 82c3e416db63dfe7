"""Helpers shared by the writers: finding streams of a recording, clocks, pose assembly."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import SimError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream
from ductam_logs.sim.result import SimClocks

__all__ = [
    "Poses",
    "bodies_with_positions",
    "find_stream",
    "nearest_rows",
    "poses_of",
    "ulog_us",
    "wall_ns",
]

FloatArray = npt.NDArray[np.float64]

#: Largest time difference (s) at which two samples of different streams count as the same.
SAME_SAMPLE_S = 1e-6


def find_stream(streams: Iterable[Stream], kind: StreamKind,
                body: str | None = None) -> Stream | None:
    """The first stream of ``kind`` (and ``body`` if given), or None."""
    for s in streams:
        if s.kind is kind and (body is None or s.body == body):
            return s
    return None


def ulog_us(clocks: SimClocks, t_s: npt.ArrayLike, where: str = "ulog") -> npt.NDArray[np.uint64]:
    """Sim times (s) to PX4 time since boot (us, rounded).

    Raises:
        SimError: a time is not finite or falls before boot.
    """
    t = np.asarray(t_s, dtype=np.float64)
    if t.size and not np.all(np.isfinite(t)):
        bad = int(np.count_nonzero(~np.isfinite(t)))
        raise SimError(where, f"{bad} sample times are not finite")
    us = clocks.ulog_boot_us_at_t0 + np.round(t * 1e6)
    if us.size and us.min() < 0:
        raise SimError(where, f"sample at sim t = {t.min():.6f} s is before PX4 boot "
                       f"(ulog_boot_us_at_t0 = {clocks.ulog_boot_us_at_t0})")
    return us.astype(np.uint64)


def wall_ns(clocks: SimClocks, t_s: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Sim times (s) to ROS wall-clock nanoseconds since the Unix epoch (rounded).

    The sim time is rounded to whole ns before adding the (large) epoch offset, so no float64
    precision is lost.
    """
    t = np.asarray(t_s, dtype=np.float64)
    return np.int64(clocks.mcap_wall_ns_at_t0) + np.round(t * 1e9).astype(np.int64)


def nearest_rows(t_from: FloatArray, t_to: FloatArray, tol_s: float) -> npt.NDArray[np.int64]:
    """For each time of ``t_to``, the index of the nearest time of sorted ``t_from`` within
    ``tol_s``, else -1."""
    if t_from.size == 0:
        return np.full(t_to.shape, -1, dtype=np.int64)
    idx = np.clip(np.searchsorted(t_from, t_to), 1, max(t_from.size - 1, 1))
    lo = idx - 1
    hi = np.minimum(idx, t_from.size - 1)
    pick = np.where(np.abs(t_from[hi] - t_to) < np.abs(t_from[lo] - t_to), hi, lo)
    ok = np.abs(t_from[pick] - t_to) <= tol_s
    return np.where(ok, pick, -1).astype(np.int64)


@dataclass(frozen=True, eq=False)
class Poses:
    """Poses of one body on the sim clock: ``t`` (n,) s, ``p`` (n, 3) m, ``q`` (n, 4) wxyz
    body to world (z up, FLU); NaN where the source had no value."""

    body: str
    t: FloatArray
    p: FloatArray
    q: FloatArray

    @property
    def valid(self) -> npt.NDArray[np.bool_]:
        """Rows with a finite position and quaternion."""
        return np.all(np.isfinite(self.p), axis=1) & np.all(np.isfinite(self.q), axis=1)


def poses_of(streams: Iterable[Stream], body: str, tol_s: float = 1e-4) -> Poses | None:
    """Position and attitude of ``body`` joined on the position stream's times.

    The attitude row nearest in time (within ``tol_s``) is used; rows without one get NaN.
    None when the body has no position stream.
    """
    items = tuple(streams)
    pos = find_stream(items, StreamKind.POSITION, body)
    if pos is None:
        return None
    t = pos.data["t"].to_numpy(np.float64)
    p = pos.data[["x", "y", "z"]].to_numpy(np.float64)
    q = np.full((t.size, 4), np.nan)
    att = find_stream(items, StreamKind.ATTITUDE, body)
    if att is not None and att.samples:
        ta = att.data["t"].to_numpy(np.float64)
        order = np.argsort(ta, kind="stable")
        rows = nearest_rows(ta[order], t, tol_s)
        qa = att.data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)[order]
        ok = rows >= 0
        q[ok] = qa[rows[ok]]
    return Poses(body=body, t=t, p=p, q=q)


def bodies_with_positions(streams: Iterable[Stream]) -> tuple[str, ...]:
    """Distinct bodies having a position stream, in stream order."""
    return tuple(dict.fromkeys(s.body for s in streams if s.kind is StreamKind.POSITION))
