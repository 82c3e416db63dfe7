"""Contact mechanics shared by the interaction objects: the vehicle's front head, penalty contact
against a flat face, Coulomb friction with stiction, and the wrench of point forces.

Frames: world z up, body FLU, SI units; arrays are vectorized over ``n`` runs.

The front head (:class:`FrontHead`) is a flat pad across the nose of the 230 x 220 x 130 mm
frame, centred on the ducts' thrust line (z_b = h_d = 0.01 m) so that, pressed flush against an
object, the reaction of a pure duct push acts on the line of the duct thrust and cancels its
h_d F_x moment (duct mode stays level, paper: pitch about 1 deg). It touches objects at its four
corners plus its centre (5 points), so a pad pressed flush against a face resists rotation
(pitch and yaw) and a pad at an angle to a face touches at one edge first: that is what turns
the vehicle with a door.

Contact is a penalty spring-damper per point (``k`` N/m, ``c`` N s/m, the pad's foam and the
object's compliance), compressive only, with regularized Coulomb friction tangential to the
face (viscous below ``slip_m_s``, capped at mu N).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.sim import so3
from ductam_logs.sim.interaction import VehicleState, Wrench

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "FaceContact",
    "FrontHead",
    "PointForces",
    "coulomb_step",
    "face_contact",
    "point_kinematics",
    "wrench_on_vehicle",
]


@dataclass(frozen=True)
class FrontHead:
    """The vehicle's front pad in body FLU (m).

    Attributes:
        x_m: distance of the pad's face ahead of the CoM: half the 230 mm frame + a 10 mm
            foam pad = 0.125 m.
        half_width_m: half its width along y_b, 0.06 m (a 120 mm pad between the ducts).
        z_center_m: height of its centre above the CoM = h_d = 0.01 m (the ducts' line).
        half_height_m: half its height along z_b, 0.03 m.
    """

    x_m: float = 0.125
    half_width_m: float = 0.06
    z_center_m: float = 0.01
    half_height_m: float = 0.03

    def points_b(self) -> FloatArray:
        """(5, 3) contact points in body FLU: the four corners, then the centre."""
        x, w, zc, h = self.x_m, self.half_width_m, self.z_center_m, self.half_height_m
        return np.array([[x, w, zc + h], [x, -w, zc + h], [x, w, zc - h], [x, -w, zc - h],
                         [x, 0.0, zc]], dtype=np.float64)

    def center_b(self) -> FloatArray:
        """(3,) the pad's centre in body FLU (where a rope is tied)."""
        return np.array([self.x_m, 0.0, self.z_center_m], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class PointForces:
    """Positions ``x`` (n, P, 3) and velocities ``v`` (n, P, 3) of body points in the world."""

    x: FloatArray
    v: FloatArray


def _dot3(a: FloatArray, b: FloatArray) -> FloatArray:
    """Dot products over the last axis (length 3), written out (faster than einsum here)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross products over the last axis (broadcasting), written out."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def point_kinematics(vehicle: VehicleState, points_b: FloatArray) -> PointForces:
    """World positions and velocities of body points ``points_b`` (P, 3) for every run."""
    rot = vehicle.rot  # written out (no BLAS): a run's rows are the same alone or in a batch
    r_w = ((rot[:, None, :, 0] * points_b[None, :, 0, None]
            + rot[:, None, :, 1] * points_b[None, :, 1, None])
           + rot[:, None, :, 2] * points_b[None, :, 2, None])  # (n, P, 3)
    w_w = so3.matvec(vehicle.rot, vehicle.w)
    x = vehicle.p[:, None, :] + r_w
    v = vehicle.v[:, None, :] + _cross3(w_w[:, None, :], r_w)
    return PointForces(x=x, v=v)


def wrench_on_vehicle(vehicle: VehicleState, x: FloatArray, f: FloatArray,
                      in_contact: BoolArray) -> Wrench:
    """Total wrench on the vehicle from point forces ``f`` (n, P, 3) N at world points ``x``:
    force (world) and torque about the CoM in body axes."""
    r = x - vehicle.p[:, None, :]
    tau_w = _cross3(r, f).sum(axis=1)
    return Wrench(force_w=f.sum(axis=1), torque_b=so3.mat_t_vec(vehicle.rot, tau_w),
                  in_contact=in_contact)


@dataclass(frozen=True)
class FaceContact:
    """Penalty parameters of one face: ``k_n_per_m`` per point, ``c_n_s_per_m`` per point,
    friction ``mu``, regularization speed ``slip_m_s``, and the depth beyond which a point is
    taken to be behind the face rather than in it (``max_depth_m``)."""

    k_n_per_m: float = 800.0
    c_n_s_per_m: float = 8.0
    mu: float = 0.3
    slip_m_s: float = 0.02
    max_depth_m: float = 0.06


def face_contact(x: FloatArray, v: FloatArray, origin: FloatArray, normal: FloatArray,
                 u_axis: FloatArray, half_u: float, v_axis: FloatArray, half_v: float,
                 surface_v: FloatArray, params: FaceContact) -> FloatArray:
    """Forces (n, P, 3) N on points ``x`` (n, P, 3) pressing into a rectangular face.

    Args:
        x, v: world positions / velocities of the points.
        origin: (n, 3) the face's centre; normal: (n, 3) its unit outward normal (toward the
            vehicle); u_axis / v_axis: (n, 3) unit in-plane axes with half extents (m).
        surface_v: (n, P, 3) velocity of the face material at the points (moving objects).
    """
    rel = x - origin[:, None, :]
    nrm = normal[:, None, :]
    depth = -_dot3(rel, nrm)
    inside = ((np.abs(_dot3(rel, u_axis[:, None, :])) <= half_u)
              & (np.abs(_dot3(rel, v_axis[:, None, :])) <= half_v)
              & (depth > 0.0) & (depth < params.max_depth_m))
    if not inside.any():
        return np.zeros_like(x)
    dv = v - surface_v
    depth_rate = -_dot3(dv, nrm)
    fn = np.where(inside, np.maximum(params.k_n_per_m * depth
                                     + params.c_n_s_per_m * depth_rate, 0.0), 0.0)
    vt = dv + depth_rate[:, :, None] * nrm
    speed = np.sqrt(_dot3(vt, vt))
    ft_scale = params.mu * fn / np.maximum(speed, params.slip_m_s)
    return fn[:, :, None] * nrm - ft_scale[:, :, None] * vt


def coulomb_step(v: FloatArray, force: FloatArray, mass: FloatArray | float,
                 static_n: FloatArray | float, kinetic_n: FloatArray | float,
                 dt: float) -> FloatArray:
    """New velocity (n,) of a 1-D body with Coulomb friction and stiction after ``dt``.

    At rest it stays at rest while ``|force| <= static_n`` (breakaway); moving, kinetic
    friction ``kinetic_n`` opposes the motion, and a velocity that would change sign within the
    step stops at zero (friction cannot reverse a motion).
    """
    moving = np.abs(v) > 1e-9
    breakaway = ~moving & (np.abs(force) > static_n)
    direction = np.where(moving, np.sign(v), np.sign(force))
    acc = (force - kinetic_n * direction) / mass
    v_new = np.where(moving | breakaway, v + acc * dt, 0.0)
    reversed_ = (moving | breakaway) & (np.sign(v_new) != direction)
    return np.where(reversed_, 0.0, v_new)
