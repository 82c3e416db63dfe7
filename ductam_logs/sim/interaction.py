"""The contract between the vehicle simulator and the objects it touches.

The simulator integrates ``n_runs`` vehicles at once (one row per Monte-Carlo run). Every
object (cart, door, drawer, crate, force rig, ...) implements :class:`Interaction`: at each
physics step it receives the vehicles' states, returns the wrench the object exerts on each
vehicle and advances its own state. Frames: world z up, body FLU; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

__all__ = ["Interaction", "VehicleState", "Wrench"]


@dataclass
class VehicleState:
    """Vehicle states of ``n`` runs (internal, mutable, owned by the simulator loop).

    Attributes:
        p: (n, 3) world position of the CoM, m.
        v: (n, 3) world velocity, m/s.
        rot: (n, 3, 3) body-to-world rotation matrices.
        w: (n, 3) body angular velocity (FLU), rad/s.
    """

    p: FloatArray
    v: FloatArray
    rot: FloatArray
    w: FloatArray

    @property
    def n(self) -> int:
        return int(self.p.shape[0])


@dataclass(frozen=True)
class Wrench:
    """What an object does to each vehicle: ``force_w`` (n, 3) world N on the vehicle;
    ``torque_b`` (n, 3) body N m about the vehicle's CoM; ``in_contact`` (n,) bool."""

    force_w: FloatArray
    torque_b: FloatArray
    in_contact: npt.NDArray[np.bool_]


class Interaction(Protocol):
    """An object in the scene. Implementations are vectorized over runs."""

    @property
    def name(self) -> str:
        """Body name of the object (also its mocap subject)."""
        ...

    def step(self, t: float, dt: float, vehicle: VehicleState) -> Wrench:
        """Contact wrench on the vehicles at time ``t`` (s); advance the object by ``dt``."""
        ...

    def pose(self) -> tuple[FloatArray, FloatArray]:
        """Current object poses: positions (n, 3) m and body-to-world quaternions (n, 4) wxyz."""
        ...
