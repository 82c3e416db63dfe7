"""Reference trajectories: position, velocity, acceleration and yaw as analytic functions of time.

A trajectory is evaluated once for all physics steps (``sample(t)`` with the vector of step
times), so the loop only indexes a table. World frame z up, m, m/s, m/s^2, rad.

* :class:`FigureEight`: the paper's 3.2 x 1.6 m figure-8 (x = A sin(phi), y = B sin(2 phi)),
  two laps, with smooth (cosine) speed ramps at the start and the end.
* :class:`Hover`: a fixed point.
* :class:`Segments`: straight segments between waypoints with minimum-jerk timing (rest to
  rest), e.g. "approach the cart, then hold".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

__all__ = ["FigureEight", "Hover", "RefTable", "Segments", "Trajectory"]


@dataclass(frozen=True, eq=False)
class RefTable:
    """Reference samples at times ``t`` (T,): ``p``, ``v``, ``a`` (T, 3); ``yaw``,
    ``yaw_rate`` (T,)."""

    t: FloatArray
    p: FloatArray
    v: FloatArray
    a: FloatArray
    yaw: FloatArray
    yaw_rate: FloatArray


class Trajectory(Protocol):
    """Anything with ``sample(t) -> RefTable`` (vectorized over the times ``t``, s)."""

    def sample(self, t: FloatArray) -> RefTable: ...


def _const_yaw(t: FloatArray, yaw: float) -> tuple[FloatArray, FloatArray]:
    return np.full(t.shape, yaw), np.zeros(t.shape)


@dataclass(frozen=True)
class Hover:
    """Hold ``position_m`` with ``yaw_rad``."""

    position_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw_rad: float = 0.0

    def sample(self, t: FloatArray) -> RefTable:
        p = np.broadcast_to(np.asarray(self.position_m, float), (t.size, 3)).copy()
        z = np.zeros((t.size, 3))
        yaw, yr = _const_yaw(t, self.yaw_rad)
        return RefTable(t, p, z, z.copy(), yaw, yr)


@dataclass(frozen=True)
class FigureEight:
    """x = cx + A sin(phi), y = cy + B sin(2 phi), z = height, phi from 0 to 2 pi laps.

    The phase rate ramps from 0 to ``omega`` over ``ramp_s`` with a raised cosine (so velocity
    and acceleration start at zero), stays at ``omega``, and ramps down symmetrically so the
    figure ends at rest at its start point after ``laps`` laps. Starts after ``start_s``.

    Attributes:
        size_m: full extent (2A, 2B) = *paper* 3.2 x 1.6 m.
        lap_s: period of one lap at full speed, s (the figure8 scenario uses 12.5 s: peak
            speed 1.1 m/s, mean |a_x| 0.26 m/s^2, quad-mode pitch ~1.6 deg from the path alone).
    """

    size_m: tuple[float, float] = (3.2, 1.6)
    height_m: float = 1.0
    center_m: tuple[float, float] = (0.0, 0.0)
    lap_s: float = 12.0
    laps: float = 2.0
    ramp_s: float = 3.0
    start_s: float = 1.0
    yaw_rad: float = 0.0

    @property
    def omega(self) -> float:
        return 2.0 * math.pi / self.lap_s

    @property
    def duration_s(self) -> float:
        """Time from ``start_s`` to the end of the last lap, s."""
        total_phase = 2.0 * math.pi * self.laps
        # each ramp covers omega * ramp / 2 of phase
        cruise = (total_phase - self.omega * self.ramp_s) / self.omega
        return cruise + 2.0 * self.ramp_s

    def _phase(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        w, tr = self.omega, self.ramp_s
        end = self.duration_s
        tau = np.clip(t - self.start_s, 0.0, end)
        # phase rate s(tau) * w with s a raised-cosine ramp up, 1, ramp down
        up = tau < tr
        down = tau > end - tr
        phi = np.empty_like(tau)
        rate = np.empty_like(tau)
        acc = np.empty_like(tau)
        k = math.pi / tr
        # ramp up
        tu = tau[up]
        phi[up] = 0.5 * w * (tu - np.sin(k * tu) / k)
        rate[up] = 0.5 * w * (1.0 - np.cos(k * tu))
        acc[up] = 0.5 * w * k * np.sin(k * tu)
        # cruise
        mid = ~up & ~down
        tm = tau[mid]
        phi[mid] = 0.5 * w * tr + w * (tm - tr)
        rate[mid] = w
        acc[mid] = 0.0
        # ramp down (mirror image of the ramp up)
        td = end - tau[down]
        total = 2.0 * math.pi * self.laps
        phi[down] = total - 0.5 * w * (td - np.sin(k * td) / k)
        rate[down] = 0.5 * w * (1.0 - np.cos(k * td))
        acc[down] = -0.5 * w * k * np.sin(k * td)
        outside = (t - self.start_s < 0.0) | (t - self.start_s > end)
        rate[outside] = 0.0
        acc[outside] = 0.0
        return phi, rate, acc

    def sample(self, t: FloatArray) -> RefTable:
        t = np.asarray(t, dtype=np.float64)
        phi, dphi, ddphi = self._phase(t)
        amp_x, amp_y = self.size_m[0] / 2.0, self.size_m[1] / 2.0
        s1, c1 = np.sin(phi), np.cos(phi)
        s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
        p = np.stack([self.center_m[0] + amp_x * s1, self.center_m[1] + amp_y * s2,
                      np.full(t.shape, self.height_m)], axis=1)
        v = np.stack([amp_x * c1 * dphi, 2 * amp_y * c2 * dphi, np.zeros(t.shape)], axis=1)
        a = np.stack([amp_x * (c1 * ddphi - s1 * dphi ** 2),
                      2 * amp_y * (c2 * ddphi - 2 * s2 * dphi ** 2), np.zeros(t.shape)], axis=1)
        yaw, yr = _const_yaw(t, self.yaw_rad)
        return RefTable(t, p, v, a, yaw, yr)


@dataclass(frozen=True)
class Segments:
    """Rest-to-rest straight segments through ``waypoints`` (x, y, z, yaw), one per
    ``durations_s`` entry, each with minimum-jerk timing (10 s^3 - 15 s^4 + 6 s^5).

    Before ``start_s`` and after the last segment the reference holds the nearest waypoint.
    """

    waypoints: Sequence[tuple[float, float, float, float]]
    durations_s: Sequence[float]
    start_s: float = 0.0

    def __post_init__(self) -> None:
        if len(self.waypoints) != len(self.durations_s) + 1:
            raise ValueError("Segments needs one more waypoint than durations")

    def sample(self, t: FloatArray) -> RefTable:
        t = np.asarray(t, dtype=np.float64)
        wp = np.asarray(self.waypoints, dtype=np.float64)
        p = np.broadcast_to(wp[0, :3], (t.size, 3)).copy()
        yaw = np.full(t.shape, wp[0, 3])
        v = np.zeros((t.size, 3))
        a = np.zeros((t.size, 3))
        yr = np.zeros(t.shape)
        t0 = self.start_s
        for i, dur in enumerate(self.durations_s):
            t1 = t0 + dur
            sel = t >= t0
            s = np.clip((t[sel] - t0) / dur, 0.0, 1.0)
            inside = (t[sel] < t1)
            pos = 10 * s**3 - 15 * s**4 + 6 * s**5
            vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / dur * inside
            acc = (60 * s - 180 * s**2 + 120 * s**3) / dur**2 * inside
            d = wp[i + 1] - wp[i]
            p[sel] = wp[i, :3] + pos[:, None] * d[:3]
            v[sel] = vel[:, None] * d[:3]
            a[sel] = acc[:, None] * d[:3]
            yaw[sel] = wp[i, 3] + pos * d[3]
            yr[sel] = vel * d[3]
            t0 = t1
        return RefTable(t, p, v, a, yaw, yr)
