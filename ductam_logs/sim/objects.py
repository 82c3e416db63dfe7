"""The objects of the interaction experiments (paper Sec. IV-C/D/E), as :class:`Interaction`
implementations vectorized over ``n`` runs.

Each object integrates its own state with the simulator's step (semi-implicit Euler, like the
vehicle), returns the contact wrench on the vehicle and exposes its pose for the mocap. The
numbers of each object (masses, friction, hinge) and why they give the paper's outcomes are
documented in the scenario modules (``scenarios/cart.py`` ...); here are only the mechanics.

* :class:`Cart`: a wheeled cart moving along world x, pushed on its rear face; rolling
  resistance with a breakaway (static) and a rolling (kinetic) force.
* :class:`Door`: a door on a vertical hinge pushed on its face; ``I a'' = tau - c a' - friction``
  with a stop (and latch) at the shut position.
* :class:`Drawer`: a drawer sliding along world x, pulled through a tension-only rope tied to
  the vehicle's head (a slack rope transmits nothing).
* :class:`Crate`: a box on sandpaper pushed on its back face; it does not slide (mu = 0.9) and
  tips about its front bottom edge when the push moment beats the gravity moment
  ``F h > m g w / 2``; past the balance angle it falls onto its front face.
* :class:`RailRig`: the vehicle on a linear rail (motion along body x only) against a digital
  scale (compressive, push only) or on a thrust stand (bidirectional load cell): the rig's
  reading (:meth:`RailRig.force_reading`) is what the instrument logs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ductam_logs.sim import so3
from ductam_logs.sim.contact import (
    FaceContact,
    FrontHead,
    coulomb_step,
    face_contact,
    point_kinematics,
    wrench_on_vehicle,
)
from ductam_logs.sim.interaction import VehicleState, Wrench

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "Cart",
    "CartParams",
    "Crate",
    "CrateParams",
    "Door",
    "DoorParams",
    "Drawer",
    "DrawerParams",
    "RailRig",
    "RailRigParams",
    "RigKind",
    "yaw_quat",
]

#: One gram-force, N (standard gravity, as scales use).
G0 = 9.80665
X_AXIS = so3.sign_table([1.0, 0.0, 0.0])
Y_AXIS = so3.sign_table([0.0, 1.0, 0.0])
Z_AXIS = so3.sign_table([0.0, 0.0, 1.0])


def yaw_quat(yaw: FloatArray) -> FloatArray:
    """(n, 4) wxyz quaternions of rotations by ``yaw`` (n,) rad about world z."""
    q = np.zeros((yaw.shape[0], 4))
    q[:, 0] = np.cos(0.5 * yaw)
    q[:, 3] = np.sin(0.5 * yaw)
    return q


def _tile(v: FloatArray, n: int) -> FloatArray:
    return np.tile(np.asarray(v, dtype=np.float64), (n, 1))


#: A vehicle whose CoM is farther than this from an object's face cannot touch it (the pad's
#: corners are within 0.14 m of the CoM), m: the contact computation is skipped.
REACH_M = 0.3


def _no_contact(n: int) -> Wrench:
    return Wrench(force_w=np.zeros((n, 3)), torque_b=np.zeros((n, 3)),
                  in_contact=np.zeros(n, dtype=bool))


class _Axes:
    """World unit axes tiled for ``n`` runs (built once per object)."""

    def __init__(self, n: int) -> None:
        self.x = _tile(X_AXIS, n)
        self.y = _tile(Y_AXIS, n)
        self.z = _tile(Z_AXIS, n)
        self.minus_x = -self.x


# --------------------------------------------------------------------------------------- cart
@dataclass(frozen=True)
class CartParams:
    """A cart on a foam mat (world x is its track).

    Attributes:
        mass_kg: cart + payload, kg.
        breakaway_n: force needed to start it rolling (wheels sunk into the foam), N.
        rolling_n: rolling resistance while it moves, N.
        rear_x_m: world x of its rear (push) face at rest, m; y_m: its centre line, m.
        face_half_width_m / face_z_m: the push face's half width and (bottom, top) heights.
        length_m: cart length (its pose is the centre of the cart, ``length/2`` ahead of the
            rear face).
        contact: penalty contact of the face.
    """

    mass_kg: float
    breakaway_n: float
    rolling_n: float
    rear_x_m: float
    y_m: float = 0.0
    face_half_width_m: float = 0.25
    face_z_m: tuple[float, float] = (0.2, 1.0)
    length_m: float = 0.6
    contact: FaceContact = field(default_factory=FaceContact)


class Cart:
    """A cart pushed along world +x (see :class:`CartParams`)."""

    name = "cart"

    def __init__(self, n: int, params: CartParams, head: FrontHead | None = None) -> None:
        self.params = params
        self.head = head or FrontHead()
        self._pts = self.head.points_b()
        self._ax = _Axes(n)
        self.x = np.zeros(n)      # displacement from rest, m
        self.v = np.zeros(n)      # m/s

    def face_x(self) -> FloatArray:
        return self.params.rear_x_m + self.x

    def step(self, t: float, dt: float, vehicle: VehicleState) -> Wrench:
        p = self.params
        n = self.x.shape[0]
        if np.all(self.face_x() - vehicle.p[:, 0] > REACH_M):
            self.v = coulomb_step(self.v, np.zeros(n), p.mass_kg, p.breakaway_n, p.rolling_n, dt)
            self.x = self.x + self.v * dt
            return _no_contact(n)
        pk = point_kinematics(vehicle, self._pts)
        z0, z1 = p.face_z_m
        origin = np.stack([self.face_x(), np.full(n, p.y_m), np.full(n, 0.5 * (z0 + z1))], 1)
        surf = np.zeros_like(pk.v)
        surf[:, :, 0] = self.v[:, None]
        f = face_contact(pk.x, pk.v, origin, self._ax.minus_x, self._ax.y, p.face_half_width_m,
                         self._ax.z, 0.5 * (z1 - z0), surf, p.contact)
        wrench = wrench_on_vehicle(vehicle, pk.x, f, np.any(np.abs(f).sum(axis=2) > 0, 1))
        push = -wrench.force_w[:, 0]  # the vehicle pushes the cart with minus its reaction
        self.v = coulomb_step(self.v, push, p.mass_kg, p.breakaway_n, p.rolling_n, dt)
        self.x = self.x + self.v * dt
        return wrench

    def pose(self) -> tuple[FloatArray, FloatArray]:
        p = self.params
        n = self.x.shape[0]
        pos = np.stack([self.face_x() + 0.5 * p.length_m, np.full(n, p.y_m),
                        np.full(n, 0.5 * p.face_z_m[1])], axis=1)
        return pos, yaw_quat(np.zeros(n))


# --------------------------------------------------------------------------------------- door
@dataclass(frozen=True)
class DoorParams:
    """A door on a vertical hinge at ``hinge_xy_m``. At angle 0 it is shut and lies along
    world +y from the hinge; opening by ``angle`` (rad, about +z) swings the free edge toward
    -x, where the vehicle is. Its face toward the vehicle has the normal
    ``(-cos a, -sin a, 0)``.

    Attributes:
        width_m / height_m: *paper* 0.88 x 1.06 m; bottom_z_m: its lower edge height.
        mass_kg: door mass; inertia about the hinge ``m w^2 / 3``.
        open_rad: initial opening angle.
        damping_n_m_s: hinge viscous damping, N m s/rad.
        friction_n_m: hinge Coulomb friction (breakaway = kinetic), N m.
        contact: penalty contact of the face.
    """

    hinge_xy_m: tuple[float, float]
    open_rad: float
    width_m: float = 0.88
    height_m: float = 1.06
    bottom_z_m: float = 0.3
    mass_kg: float = 4.0
    damping_n_m_s: float = 2.0
    friction_n_m: float = 0.6
    contact: FaceContact = field(default_factory=FaceContact)

    @property
    def inertia_kg_m2(self) -> float:
        return self.mass_kg * self.width_m ** 2 / 3.0


class Door:
    """A hinged door pushed shut (see :class:`DoorParams`)."""

    name = "door"

    def __init__(self, n: int, params: DoorParams, head: FrontHead | None = None) -> None:
        self.params = params
        self.head = head or FrontHead()
        self._pts = self.head.points_b()
        self._ax = _Axes(n)
        self.angle = np.full(n, params.open_rad)
        self.rate = np.zeros(n)
        self.shut = np.zeros(n, dtype=bool)

    def _axes(self) -> tuple[FloatArray, FloatArray]:
        """Unit vectors along the door (hinge -> free edge) and its normal toward -x."""
        n = self.angle.shape[0]
        c, s = np.cos(self.angle), np.sin(self.angle)
        along = np.stack([-s, c, np.zeros(n)], axis=1)
        normal = np.stack([-c, -s, np.zeros(n)], axis=1)
        return along, normal

    def step(self, t: float, dt: float, vehicle: VehicleState) -> Wrench:
        p = self.params
        along, normal = self._axes()
        hinge = np.array([p.hinge_xy_m[0], p.hinge_xy_m[1], 0.0])
        origin = hinge + 0.5 * p.width_m * along
        origin[:, 2] = p.bottom_z_m + 0.5 * p.height_m
        if np.all(np.sum((vehicle.p - origin) * normal, axis=1) > REACH_M) \
                and not np.any(self.rate):
            return _no_contact(self.angle.shape[0])
        pk = point_kinematics(vehicle, self._pts)
        r = pk.x - hinge
        surf = np.zeros_like(pk.v)  # face velocity: rate x r (about z)
        surf[:, :, 0] = -self.rate[:, None] * r[:, :, 1]
        surf[:, :, 1] = self.rate[:, None] * r[:, :, 0]
        f = face_contact(pk.x, pk.v, origin, normal, along, 0.5 * p.width_m, self._ax.z,
                         0.5 * p.height_m, surf, p.contact)
        wrench = wrench_on_vehicle(vehicle, pk.x, f, np.any(np.abs(f).sum(axis=2) > 0, 1))
        f_door = -f
        tau = np.sum(r[:, :, 0] * f_door[:, :, 1] - r[:, :, 1] * f_door[:, :, 0], axis=1)
        tau = tau - p.damping_n_m_s * self.rate
        self.rate = coulomb_step(self.rate, tau, p.inertia_kg_m2, p.friction_n_m,
                                 p.friction_n_m, dt)
        self.rate = np.where(self.shut, 0.0, self.rate)
        self.angle = self.angle + self.rate * dt
        hit = self.angle <= 0.0
        self.shut |= hit  # the latch holds it shut
        self.angle = np.where(self.shut, 0.0, self.angle)
        self.rate = np.where(self.shut, 0.0, self.rate)
        return wrench

    def pose(self) -> tuple[FloatArray, FloatArray]:
        p = self.params
        along, _ = self._axes()
        pos = np.array([p.hinge_xy_m[0], p.hinge_xy_m[1], 0.0]) + 0.5 * p.width_m * along
        pos[:, 2] = p.bottom_z_m + 0.5 * p.height_m
        return pos, yaw_quat(self.angle)


# ------------------------------------------------------------------------------------- drawer
@dataclass(frozen=True)
class DrawerParams:
    """A drawer that opens toward world +x, pulled by a rope from its handle to the centre of
    the vehicle's head.

    Attributes:
        mass_kg: drawer + contents, kg.
        static_n / kinetic_n: runner friction at breakaway / sliding, N.
        handle_m: world position of the handle with the drawer shut, m.
        travel_m: how far it can be pulled out before its stop, m.
        open_m: opening at which it counts as open, m.
        rope_length_m: unstretched rope length, m.
        rope_k_n_per_m / rope_c_n_s_per_m: rope stiffness and damping (a braided cord with
            its knots), N/m and N s/m; the rope carries tension only.
    """

    mass_kg: float
    static_n: float
    kinetic_n: float
    handle_m: tuple[float, float, float]
    rope_length_m: float
    travel_m: float = 0.40
    open_m: float = 0.25
    rope_k_n_per_m: float = 400.0
    rope_c_n_s_per_m: float = 4.0


class Drawer:
    """A drawer pulled through a tension-only rope (see :class:`DrawerParams`).

    Attributes:
        tension: (n,) rope tension of the last step, N (0 = slack).
    """

    name = "drawer"

    def __init__(self, n: int, params: DrawerParams, head: FrontHead | None = None) -> None:
        self.params = params
        self.head = head or FrontHead()
        self._att = self.head.center_b()[None, :]
        self.x = np.zeros(n)
        self.v = np.zeros(n)
        self.tension = np.zeros(n)

    def handle(self) -> FloatArray:
        h = np.tile(np.asarray(self.params.handle_m, dtype=np.float64), (self.x.shape[0], 1))
        h[:, 0] += self.x
        return h

    def step(self, t: float, dt: float, vehicle: VehicleState) -> Wrench:
        p = self.params
        pk = point_kinematics(vehicle, self._att)
        handle = self.handle()
        d = handle - pk.x[:, 0, :]
        length = np.sqrt(np.sum(d * d, axis=1))
        u = d / np.maximum(length, 1e-9)[:, None]          # vehicle -> handle
        handle_v = np.zeros_like(handle)
        handle_v[:, 0] = self.v
        rate = np.sum((handle_v - pk.v[:, 0, :]) * u, axis=1)
        stretch = length - p.rope_length_m
        tension = np.where(stretch > 0.0,
                           np.maximum(p.rope_k_n_per_m * stretch + p.rope_c_n_s_per_m * rate,
                                      0.0), 0.0)
        self.tension = tension
        f = (tension[:, None] * u)[:, None, :]
        wrench = wrench_on_vehicle(vehicle, pk.x, f, tension > 0.0)
        pull = -tension * u[:, 0]  # on the drawer, toward the vehicle (+x)
        self.v = coulomb_step(self.v, pull, p.mass_kg, p.static_n, p.kinetic_n, dt)
        self.x = self.x + self.v * dt
        at_stop = (self.x >= p.travel_m) | (self.x <= 0.0)
        self.x = np.clip(self.x, 0.0, p.travel_m)
        self.v = np.where(at_stop, 0.0, self.v)
        return wrench

    def pose(self) -> tuple[FloatArray, FloatArray]:
        return self.handle(), yaw_quat(np.zeros(self.x.shape[0]))


# -------------------------------------------------------------------------------------- crate
@dataclass(frozen=True)
class CrateParams:
    """A box standing on sandpaper, pushed along world +x on its back face.

    Attributes:
        mass_kg: crate mass (its CoM at the box centre), kg.
        width_m: size along the push (x), m; height_m; depth_m (along y).
        front_x_m: world x of its front bottom edge (the tipping pivot), m; y_m: centre line.
        mu: sandpaper friction; the crate tips rather than slides while the push stays below
            mu m g (checked by the scenario's numbers).
        contact: penalty contact of the back face.
    """

    mass_kg: float
    width_m: float
    height_m: float
    front_x_m: float
    depth_m: float = 0.30
    y_m: float = 0.0
    mu: float = 0.9
    contact: FaceContact = field(default_factory=FaceContact)

    @property
    def inertia_edge_kg_m2(self) -> float:
        """Inertia about the front bottom edge, ``m (w^2 + h^2) / 3``."""
        return self.mass_kg * (self.width_m ** 2 + self.height_m ** 2) / 3.0

    @property
    def balance_rad(self) -> float:
        """Tilt at which the CoM is above the pivot: ``atan(w / h)``."""
        return math.atan2(self.width_m, self.height_m)


class Crate:
    """A crate that tips about its front bottom edge (see :class:`CrateParams`).

    Attributes:
        tilt: (n,) rotation about the front edge, rad (0 standing, pi/2 on its front face).
    """

    name = "crate"

    def __init__(self, n: int, params: CrateParams, head: FrontHead | None = None) -> None:
        self.params = params
        self.head = head or FrontHead()
        self._pts = self.head.points_b()
        self._ax = _Axes(n)
        self.tilt = np.zeros(n)
        self.rate = np.zeros(n)

    def _rotate(self, bx: float, bz: float) -> tuple[FloatArray, FloatArray]:
        """World (x, z) offsets from the pivot of the crate point (bx, bz) (at tilt 0)."""
        c, s = np.cos(self.tilt), np.sin(self.tilt)
        return bx * c + bz * s, -bx * s + bz * c

    def step(self, t: float, dt: float, vehicle: VehicleState) -> Wrench:
        p = self.params
        n = self.tilt.shape[0]
        c, s = np.cos(self.tilt), np.sin(self.tilt)
        ox, oz = self._rotate(-p.width_m, 0.5 * p.height_m)
        origin = np.stack([p.front_x_m + ox, np.full(n, p.y_m), oz], axis=1)
        normal = np.stack([-c, np.zeros(n), s], axis=1)
        up = np.stack([s, np.zeros(n), c], axis=1)
        if np.all(np.sum((vehicle.p - origin) * normal, axis=1) > REACH_M) \
                and not np.any(self.tilt) and not np.any(self.rate):
            return _no_contact(n)
        pk = point_kinematics(vehicle, self._pts)
        rx = pk.x[:, :, 0] - p.front_x_m
        rz = pk.x[:, :, 2]
        surf = np.zeros_like(pk.v)  # rotation about the pivot: dx = rz w, dz = -rx w
        surf[:, :, 0] = self.rate[:, None] * rz
        surf[:, :, 2] = -self.rate[:, None] * rx
        f = face_contact(pk.x, pk.v, origin, normal, self._ax.y, 0.5 * p.depth_m, up,
                         0.5 * p.height_m, surf, p.contact)
        wrench = wrench_on_vehicle(vehicle, pk.x, f, np.any(np.abs(f).sum(axis=2) > 0, 1))
        fc = -f
        tau_push = np.sum(fc[:, :, 0] * rz - fc[:, :, 2] * rx, axis=1)
        gx, _ = self._rotate(-0.5 * p.width_m, 0.5 * p.height_m)
        tau_g = p.mass_kg * 9.81 * gx
        tau = tau_push + tau_g
        standing = (self.tilt <= 0.0) & (tau <= 0.0)
        self.rate = np.where(standing, 0.0, self.rate + tau / p.inertia_edge_kg_m2 * dt)
        self.tilt = self.tilt + self.rate * dt
        floor = self.tilt <= 0.0
        self.tilt = np.where(floor, 0.0, self.tilt)
        self.rate = np.where(floor, np.maximum(self.rate, 0.0), self.rate)
        down = self.tilt >= 0.5 * math.pi  # lying on its front face
        self.tilt = np.where(down, 0.5 * math.pi, self.tilt)
        self.rate = np.where(down, 0.0, self.rate)
        return wrench

    def pose(self) -> tuple[FloatArray, FloatArray]:
        p = self.params
        n = self.tilt.shape[0]
        gx, gz = self._rotate(-0.5 * p.width_m, 0.5 * p.height_m)
        pos = np.stack([p.front_x_m + gx, np.full(n, p.y_m), gz], axis=1)
        q = np.zeros((n, 4))  # rotation about +y by the tilt (top moves +x)
        q[:, 0] = np.cos(0.5 * self.tilt)
        q[:, 2] = np.sin(0.5 * self.tilt)
        return pos, q


# ---------------------------------------------------------------------------------------- rig
class RigKind:
    """The two rigs of paper Sec. IV-B (names double as the rig body names)."""

    SCALE = "scale"
    STAND = "thrust_stand"


@dataclass(frozen=True)
class RailRigParams:
    """The vehicle on a linear rail with a force instrument.

    Attributes:
        kind: :attr:`RigKind.SCALE` (head against a digital scale, compressive only) or
            :attr:`RigKind.STAND` (body bolted to a thrust stand's load cell, both ways).
        anchor_m: where the rail holds the CoM (y, z held; x free along the rail), m.
        yaw_rad: the rail's direction (the vehicle's body x), rad.
        rail_k_n_per_m / rail_c_n_s_per_m: stiffness / damping of the rail's lateral and
            vertical hold, N/m, N s/m.
        rail_k_rot_n_m / rail_c_rot_n_m_s: of its hold on the attitude, N m/rad, N m s/rad.
        rail_drag_n_s_per_m: viscous friction of the carriage along the rail, N s/m.
        sensor_k_n_per_m / sensor_c_n_s_per_m: the instrument's compliance (scale pan +
            load cell, or stand load cell), N/m, N s/m.
        gap_m: scale: distance from the head to the pan at the start; stand: unused.
        calibration: reading / true force (the scale reads 0.37 % high, see force_rig.py).
        filter_s: first-order time constant of the instrument's reading, s.
        resolution_n: quantization step of the reading, N.
    """

    kind: str
    anchor_m: tuple[float, float, float] = (0.0, 0.0, 0.3)
    yaw_rad: float = 0.0
    rail_k_n_per_m: float = 3000.0
    rail_c_n_s_per_m: float = 60.0
    rail_k_rot_n_m: float = 60.0
    rail_c_rot_n_m_s: float = 1.0
    rail_drag_n_s_per_m: float = 2.0
    sensor_k_n_per_m: float = 20000.0
    sensor_c_n_s_per_m: float = 80.0
    gap_m: float = 0.002
    calibration: float = 1.0
    filter_s: float = 0.3
    resolution_n: float = G0 * 1e-3


class RailRig:
    """The rail + instrument (see :class:`RailRigParams`); also a ``ForceSensor``.

    Attributes:
        true_force: (n,) force the vehicle exerts on the instrument along the rail (+ push), N.
        filtered: (n,) the instrument's filtered, calibrated force (before quantization), N.
    """

    tracked = False

    def __init__(self, n: int, params: RailRigParams, head: FrontHead | None = None) -> None:
        self.params = params
        self.name = params.kind
        self.head = head or FrontHead()
        self.true_force = np.zeros(n)
        self.filtered = np.zeros(n)
        self._axis = np.array([math.cos(params.yaw_rad), math.sin(params.yaw_rad), 0.0])
        self._rot0 = so3.rot_z(np.full(n, params.yaw_rad))
        self._anchor = np.tile(np.asarray(params.anchor_m, dtype=np.float64), (n, 1))

    def step(self, t: float, dt: float, vehicle: VehicleState) -> Wrench:
        p = self.params
        axis = self._axis
        rel = vehicle.p - self._anchor
        along = rel @ axis
        v_along = vehicle.v @ axis
        lateral = rel - along[:, None] * axis
        v_lat = vehicle.v - v_along[:, None] * axis
        force = -p.rail_k_n_per_m * lateral - p.rail_c_n_s_per_m * v_lat
        force -= (p.rail_drag_n_s_per_m * v_along)[:, None] * axis
        # attitude hold: rotation vector of R0^T R (small angles), body axes
        m = so3.mul_rot_t(self._rot0, vehicle.rot)
        err = 0.5 * np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0],
                              m[:, 1, 0] - m[:, 0, 1]], axis=1)
        torque_b = -p.rail_k_rot_n_m * err - p.rail_c_rot_n_m_s * vehicle.w
        # the instrument along the rail
        if p.kind == RigKind.SCALE:
            head_x = along + self.head.x_m
            pen = head_x - (self.head.x_m + p.gap_m)
            f_inst = np.where(pen > 0.0, np.maximum(p.sensor_k_n_per_m * pen
                                                    + p.sensor_c_n_s_per_m * v_along, 0.0), 0.0)
        else:
            f_inst = p.sensor_k_n_per_m * along + p.sensor_c_n_s_per_m * v_along
        force -= f_inst[:, None] * axis
        self.true_force = f_inst
        alpha = 1.0 - math.exp(-dt / p.filter_s)
        self.filtered = self.filtered + (p.calibration * f_inst - self.filtered) * alpha
        # contact = the instrument is loaded (the stand is always attached: loaded beyond
        # 0.5 N, i.e. the fans are pushing or pulling on it)
        loaded = np.abs(f_inst) > (0.0 if p.kind == RigKind.SCALE else 0.5)
        return Wrench(force_w=force, torque_b=torque_b, in_contact=loaded)

    def pose(self) -> tuple[FloatArray, FloatArray]:
        n = self._anchor.shape[0]
        return self._anchor.copy(), yaw_quat(np.full(n, self.params.yaw_rad))

    def force_reading(self) -> FloatArray:
        """(n, 6): the instrument's reading along the rail in fx (+ = vehicle pushes),
        quantized to its resolution; the other axes are not measured (NaN)."""
        n = self.filtered.shape[0]
        out = np.full((n, 6), np.nan)
        res = self.params.resolution_n
        out[:, 0] = np.round(self.filtered / res) * res
        return out
