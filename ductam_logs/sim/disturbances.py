"""Seeded randomness: per-run noise streams and Gauss-Markov disturbance processes.

Every run owns its own generators, derived from its seed (``SeedSequence([seed, purpose])``),
and draws its numbers in blocks of steps. A run therefore gets the same numbers whether it is
simulated alone or inside a batch (the batch just stacks the rows), and the same seed gives the
same trial bit for bit.

Disturbances (defaults in :class:`ductam_logs.sim.params.DisturbanceParams`): a world-frame gust
force, a body gust torque, and a relative thrust noise per actuator, each a first-order
Gauss-Markov process ``x_{k+1} = a x_k + sigma sqrt(1 - a^2) xi_k``, ``a = exp(-dt / tau)``,
which has the stationary std ``sigma`` and correlation time ``tau``; it starts in its
stationary distribution.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

__all__ = ["GaussMarkov", "NoiseBank", "Purpose"]


class Purpose:
    """Stream ids of the per-run generators (second word of the SeedSequence)."""

    FAST = 1      # per IMU sample: accelerometer and gyro noise
    DISTURBANCE = 7  # per disturbance step (100 Hz): thrust noise, gusts
    SLOW = 2      # per slow step: gyro bias, estimator attitude error
    MOCAP = 3     # per mocap frame: vehicle position noise seen by the estimator
    RECORD = 4    # after the run: recording-only noise (mocap attitude, objects, rig)
    CLOCKS = 5    # the files' clocks
    SCENARIO = 6  # scenario randomization (object parameters, initial offsets)


def run_rng(seed: int, purpose: int) -> np.random.Generator:
    """The generator of one run for one purpose."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(purpose)]))


class NoiseBank:
    """Standard normal numbers (n, width) per call, run i from its own generator.

    Numbers are drawn ``block`` calls at a time (one generator call per run per block), in
    single precision (ample for noise; twice as fast to draw), returned as float64.
    """

    def __init__(self, seeds: Sequence[int], purpose: int, width: int, block: int = 256) -> None:
        self._rngs = [run_rng(s, purpose) for s in seeds]
        self._width = width
        self._block = block
        self._gen = np.empty((len(self._rngs), block, width), dtype=np.float32)
        self._wide = np.empty((len(self._rngs), block, width))
        self._next = block

    def draw(self) -> FloatArray:
        """The next (n, width) standard normals (a read-only view into the current block)."""
        if self._next >= self._block:
            for i, rng in enumerate(self._rngs):  # one contiguous block per run
                rng.standard_normal(out=self._gen[i], dtype=np.float32)
            # widened once per block (a new array: views handed out before stay valid)
            self._wide = self._gen.astype(np.float64)
            self._wide.flags.writeable = False
            self._next = 0
        out = self._wide[:, self._next, :]
        self._next += 1
        return out


class GaussMarkov:
    """First-order Gauss-Markov processes, one per run and column (state (n, k)).

    Args:
        std: stationary std per column (k,) or scalar.
        tau_s: correlation time, s; ``dt`` the update period, s.
        initial: (n, k) standard normals for the stationary start.
    """

    def __init__(self, std: FloatArray | float, tau_s: float, dt: float,
                 initial: FloatArray) -> None:
        self.std = np.asarray(std, dtype=np.float64)
        self.a = math.exp(-dt / tau_s)
        self.b = self.std * math.sqrt(1.0 - self.a * self.a)
        self.x = initial * self.std

    def step(self, xi: FloatArray) -> FloatArray:
        """Advance with standard normals ``xi`` (n, k); returns the new state."""
        self.x = self.a * self.x + self.b * xi
        return self.x
