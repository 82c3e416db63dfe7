"""Rigid-body model of DuctAM (paper Sec. II), vectorized over ``n`` runs.

* Eq. 1: body force ``F_b = [T5 + T6, 0, T1 + T2 + T3 + T4]``.
* Eq. 3: quadrotor torque, ``s = sqrt(2)/2``:
  ``tau_q = [s l_q (-T1 + T2 + T3 - T4), s l_q (-T1 - T2 + T3 + T4), c_tau (-T1 + T2 - T3 + T4)]``.
* Eq. 4: duct torque ``tau_d = [0, h_d F_x,d, 0]`` (ducts h_d above the CoM).
* Eq. 5: ``m p'' = m g + R F_b`` (+ external force and airframe drag, world frame).
* Eq. 6: ``J w' = tau_b - w x (J w)`` (+ external torque), J diagonal.

State arrays: ``p``, ``v`` (n, 3) world; ``rot`` (n, 3, 3) body to world; ``w`` (n, 3) body.
Integration: semi-implicit Euler (velocity first, then position with the new velocity), the
attitude by the exact exponential of the body rate over the step (Rodrigues), re-orthonormalized
every 20 steps by one polar Newton step. At 500 Hz the error of this scheme is far below the
disturbances; it is the standard choice of fixed-step multirotor simulators.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.sim import so3
from ductam_logs.sim.interaction import VehicleState
from ductam_logs.sim.params import BodyParams

FloatArray = npt.NDArray[np.float64]

__all__ = ["BodyWrench", "RigidBodyStepper", "body_wrench", "hover_state", "specific_force_world",
           "step_rigid_body", "torque_scale"]

SQRT_HALF = math.sqrt(0.5)


@dataclass(frozen=True, eq=False)
class BodyWrench:
    """Propulsion force ``force_b`` (n, 3) N and torque ``torque_b`` (n, 3) N m, body FLU."""

    force_b: FloatArray
    torque_b: FloatArray


#: Signs of T1..T4 in the sums of Eq. 1/3, rows: F_z, tau_x, tau_y, tau_z.
_ROTOR_SIGNS = so3.sign_table([[1.0, 1.0, 1.0, 1.0],
                         [-1.0, 1.0, 1.0, -1.0],
                         [-1.0, -1.0, 1.0, 1.0],
                         [-1.0, 1.0, -1.0, 1.0]])


def torque_scale(body: BodyParams) -> FloatArray:
    """(3,) the factors of Eq. 3's three rotor sums: ``[s l_q, s l_q, c_tau]`` (m, m)."""
    sl = SQRT_HALF * body.arm_length_m
    return np.array([sl, sl, body.drag_torque_m])


def body_wrench(thrust: FloatArray, body: BodyParams,
                scale: FloatArray | None = None) -> BodyWrench:
    """Eq. 1, 3, 4 from actuator thrusts ``thrust`` (n, 6) N = [T1..T4, T5, T6] (ducts signed).

    Each sum is taken left to right, ``((+-T1 +- T2) +- T3) +- T4`` (a signed term is added,
    which is the same IEEE operation as subtracting its magnitude). ``scale``: the loop's
    :func:`torque_scale` of ``body``, made once (the same values).
    """
    n = thrust.shape[0]
    if n > so3.WIDE:
        return _body_wrench_wide(thrust, body)
    signed = thrust[:, None, 0:4] * _ROTOR_SIGNS  # (n, 4 sums, 4 rotors)
    sums = ((signed[:, :, 0] + signed[:, :, 1]) + signed[:, :, 2]) + signed[:, :, 3]
    fx_d = thrust[:, 4] + thrust[:, 5]
    force = np.zeros((n, 3))
    force[:, 0] = fx_d
    force[:, 2] = sums[:, 0]
    torque = sums[:, 1:4] * (torque_scale(body) if scale is None else scale)
    torque[:, 1] += body.duct_height_m * fx_d
    return BodyWrench(force, torque)


def _body_wrench_wide(thrust: FloatArray, body: BodyParams) -> BodyWrench:
    """:func:`body_wrench` column by column (the same sums; for many rows)."""
    t1, t2, t3, t4 = thrust[:, 0], thrust[:, 1], thrust[:, 2], thrust[:, 3]
    fx_d = thrust[:, 4] + thrust[:, 5]
    sl = SQRT_HALF * body.arm_length_m
    n = thrust.shape[0]
    force = np.zeros((n, 3))
    force[:, 0] = fx_d
    force[:, 2] = ((t1 + t2) + t3) + t4
    torque = np.empty((n, 3))
    torque[:, 0] = sl * (((-t1 + t2) + t3) - t4)
    torque[:, 1] = sl * (((-t1 - t2) + t3) + t4) + body.duct_height_m * fx_d
    torque[:, 2] = body.drag_torque_m * (((-t1 + t2) - t3) + t4)
    return BodyWrench(force, torque)


def specific_force_world(state: VehicleState, force_b: FloatArray, external_w: FloatArray,
                         body: BodyParams) -> FloatArray:
    """Non-gravitational acceleration (n, 3) m/s^2 in the world frame: what an IMU measures
    (rotated to the world): ``(R F_b + F_ext - c_d v) / m``."""
    total = so3.matvec(state.rot, force_b) + external_w - body.linear_drag_n_per_m_s * state.v
    return total / body.mass_kg


def step_rigid_body(state: VehicleState, specific_w: FloatArray, torque_b: FloatArray,
                    dt: float, body: BodyParams, renormalize: bool = True) -> None:
    """Advance ``state`` in place by ``dt`` s (Eq. 5-6).

    Args:
        specific_w: from :func:`specific_force_world` (gravity is added here).
        torque_b: total body torque (propulsion + external), N m.
        renormalize: apply the polar step to ``rot`` (the loop does it every 20 steps).
    """
    RigidBodyStepper(state.p.shape[0], dt, body).step(state, specific_w, torque_b, renormalize)


class RigidBodyStepper:
    """:func:`step_rigid_body` for ``n`` runs with its constants laid out as (n, 3) arrays once
    (numpy's same-shape loops are the cheap ones for small n; the arithmetic is the same)."""

    def __init__(self, n: int, dt: float, body: BodyParams) -> None:
        jx, jy, jz = body.inertia_kg_m2

        def rows(values: tuple[float, float, float]) -> FloatArray:
            return np.tile(np.asarray(values, dtype=np.float64), (n, 1))

        self._gravity = rows((0.0, 0.0, body.gravity_m_s2))
        self._dt = rows((dt, dt, dt))
        self._half = rows((0.5, 0.5, 0.5))
        self._gyro = rows((jz - jy, jx - jz, jy - jx))
        self._inertia = rows((jx, jy, jz))

    def step(self, state: VehicleState, specific_w: FloatArray, torque_b: FloatArray,
             renormalize: bool = True) -> None:
        """Advance ``state`` in place by one step (see :func:`step_rigid_body`)."""
        dt = self._dt
        state.v += (specific_w - self._gravity) * dt
        state.p += state.v * dt
        w = state.w
        # Euler: wdot_i = (tau_i - (J_k - J_j) w_j w_k) / J_i for (i, j, k) = (0, 1, 2) cyclic
        gyro = (self._gyro * w.take(_NEXT1, axis=1)) * w.take(_NEXT2, axis=1)
        wdot = (torque_b - gyro) / self._inertia
        w_mid = w + (self._half * wdot) * dt
        rot = so3.mul_rot(state.rot, so3.expm_so3(w_mid * dt))
        state.rot = so3.orthonormalize(rot) if renormalize else rot
        state.w = w + wdot * dt


_NEXT1 = so3.index_table([1, 2, 0])
_NEXT2 = so3.index_table([2, 0, 1])


def hover_state(n: int, position_m: tuple[float, float, float], yaw_rad: float) -> VehicleState:
    """``n`` vehicles at rest at ``position_m`` with ``yaw_rad`` (level)."""
    p = np.tile(np.asarray(position_m, dtype=np.float64), (n, 1))
    rot = so3.rot_z(np.full(n, float(yaw_rad)))
    return VehicleState(p=p, v=np.zeros((n, 3)), rot=rot, w=np.zeros((n, 3)))
