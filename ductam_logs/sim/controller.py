"""The paper's controller (Sec. III), vectorized over runs, switchable quad/duct per run.

Pipeline per step (all arrays (n, ...), world z up, body FLU); steps 1-4 and 9 form the outer
loop, run at ``position_rate_hz`` (100 Hz) and held in between, the rest at every physics step:

1. Eq. 7, position PD cascade: ``a_d = a_r + K_v (v_r + K_p (p_r - p) - v)`` (the PD part is
   limited to ``max_accel_xy_m_s2`` horizontally).
2. ``a_c = a_d - g`` (g = [0, 0, -9.81]), the total desired acceleration of Eq. 11.
3. Eq. 11-13, duct mode only: in the yaw-aligned frame D (``R_z(psi_r)``),
   ``a_duct = e1^T R_z^T a_c`` and ``a_c^D = R_z e1 a_duct``; the residual
   ``a_c^Q = a_c - a_c^D`` goes to the quadrotor. In quad mode ``a_duct = 0`` and ``a_c^Q = a_c``.
4. Differential flatness: ``z_r = a_c^Q / |a_c^Q|`` (tilt limited to ``max_tilt_rad``),
   ``y_r = z_r x x_c / |.|`` with ``x_c = [cos psi_r, sin psi_r, 0]``, ``x_r = y_r x z_r``,
   ``R_r = [x_r y_r z_r]``. Because a_c^Q has no x_d component in duct mode, ``x_r = x_d``:
   the reference pitch is exactly zero and roll alone handles y_d.
5. Eq. 8 (quad) / its duct-mode counterpart: collective thrust
   ``T = m a_c^Q . z_B`` with the measured body z axis (Eq. 8 when a_c^Q = a_c).
   Eq. 9 (:func:`body_force_setpoint`) gives ``f_b,d = R^T m a_c``; at zero pitch its x
   component equals ``m a_duct`` (tested), which is what the duct mixer receives.
6. Eq. 10, attitude error ``R_e = 1/2 (R_r^T R - R^T R_r)^vee``. Eq. 13 writes
   ``w_d = K_R R_e``; with R_e defined this way (Lee et al.) the restoring rate is
   ``w_d = -K_R R_e`` (R_e is +delta when R = R_r exp(delta^)): we apply the minus sign.
   A yaw-rate feed-forward ``yaw_rate_r`` is added about z.
7. Eq. 14-15, rate PID: ``w_e = w_d - w``, ``tau = J (K_P w_e + K_I int w_e + K_D dw_e/dt)``
   (gains as angular accelerations, so the torque is J times them; D term low-passed; the
   integral clamped). The duct moment h_d F_x,d is not fed forward: the integral rejects it.
8. Quadrotor mixer: the inverse of Eq. 1/3 for [T, tau_x, tau_y, tau_z] -> T1..T4, then each
   rotor saturated to [idle, max] speed.
9. Eq. 16, duct mixer: ``[u5, u6] = K_duct a_duct`` with ``k5 = k6`` (normalized thrust
   commands; ``duct_gain_push`` for a_duct >= 0, ``duct_gain_pull`` below, since the reversed
   fans are weaker), then the output stage's sqrt thrust curve (actuators.duct_command).

Limits (documented in ControllerParams): PD acceleration 13.6 m/s^2 horizontal (the ducts'
full push over the mass), tilt 45 deg,
collective thrust 5-90 % of 4 x 9.0 N, rate setpoints 220 / 200 deg/s, rate integral 0.3 rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.sim import so3
from ductam_logs.sim.actuators import duct_command
from ductam_logs.sim.dynamics import torque_scale
from ductam_logs.sim.params import ActuatorParams, BodyParams, ControllerParams

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "ControlOutput",
    "Controller",
    "Decomposition",
    "Setpoint",
    "attitude_error",
    "attitude_from_acceleration",
    "body_force_setpoint",
    "collective_thrust",
    "decompose_acceleration",
    "duct_mixer",
    "position_pd",
    "quad_mixer",
]

SQRT_HALF = math.sqrt(0.5)


@dataclass
class Setpoint:
    """The reference of each run at one step (mutable: a scenario's guidance may edit it).

    Attributes:
        p, v, a: (n, 3) world position m, velocity m/s, acceleration (feed-forward) m/s^2.
        yaw, yaw_rate: (n,) rad, rad/s.
        duct_force_n: (n,) longitudinal force setpoint along x_d, N, that replaces the
            position controller's ``m a_duct`` where finite (a force-rig test asks the flight
            controller for a force); it still goes through the duct mixer (Eq. 16) and the
            ESC output stage, so a broken duct path shows on the rig. NaN = the position
            controller's own a_duct.
    """

    p: FloatArray
    v: FloatArray
    a: FloatArray
    yaw: FloatArray
    yaw_rate: FloatArray
    duct_force_n: FloatArray


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Eq. 11-13: ``a_duct`` (n,) m/s^2 along x_d; ``a_quad`` (n, 3) the residual a_c^Q."""

    a_duct: FloatArray
    a_quad: FloatArray


def position_pd(sp: Setpoint, p: FloatArray, v: FloatArray, ctl: ControllerParams) -> FloatArray:
    """Eq. 7: desired world acceleration a_d (n, 3), m/s^2."""
    kp = (ctl.kp_xy, ctl.kp_xy, ctl.kp_z)
    kv = (ctl.kv_xy, ctl.kv_xy, ctl.kv_z)
    fb = np.multiply(kv, sp.v + np.multiply(kp, sp.p - p) - v)
    lim = ctl.max_accel_xy_m_s2
    h = np.sqrt(fb[:, 0] ** 2 + fb[:, 1] ** 2)
    scale = np.minimum(1.0, lim / np.maximum(h, 1e-9))
    fb[:, 0] *= scale
    fb[:, 1] *= scale
    return sp.a + fb


def decompose_acceleration(a_c: FloatArray, yaw_r: FloatArray, duct: BoolArray) -> Decomposition:
    """Eq. 11-13 for runs in duct mode (``duct`` True); quad-mode rows get a_duct = 0."""
    c, s = np.cos(yaw_r), np.sin(yaw_r)
    proj = c * a_c[:, 0] + s * a_c[:, 1]  # e1^T R_z(psi)^T a_c
    a_duct = np.where(duct, proj, 0.0)
    a_quad = a_c.copy()
    a_quad[:, 0] -= c * a_duct
    a_quad[:, 1] -= s * a_duct
    return Decomposition(a_duct=a_duct, a_quad=a_quad)


def attitude_from_acceleration(a_quad: FloatArray, yaw_r: FloatArray,
                               max_tilt_rad: float) -> FloatArray:
    """Differential flatness: R_r (n, 3, 3) whose z axis is along ``a_quad`` (tilt limited)
    and whose x axis lies in the vertical plane of yaw ``yaw_r``."""
    a = a_quad.copy()
    a[:, 2] = np.maximum(a[:, 2], 0.1)  # never ask for thrust pointing down
    h = np.sqrt(a[:, 0] ** 2 + a[:, 1] ** 2)
    h_max = a[:, 2] * math.tan(max_tilt_rad)
    scale = np.minimum(1.0, h_max / np.maximum(h, 1e-12))
    a[:, 0] *= scale
    a[:, 1] *= scale
    z_r = so3.normalize(a)
    c, s = np.cos(yaw_r), np.sin(yaw_r)
    y_r = np.empty_like(z_r)  # z_r x x_c with x_c = [c, s, 0]
    y_r[:, 0] = -z_r[:, 2] * s
    y_r[:, 1] = z_r[:, 2] * c
    y_r[:, 2] = z_r[:, 0] * s - z_r[:, 1] * c
    y_r = so3.normalize(y_r)
    x_r = so3.cross(y_r, z_r)
    out = np.empty((a.shape[0], 3, 3))
    out[:, :, 0] = x_r
    out[:, :, 1] = y_r
    out[:, :, 2] = z_r
    return out


def collective_thrust(a_quad: FloatArray, rot: FloatArray, mass_kg: float) -> FloatArray:
    """Eq. 8: ``T = m a . z_B`` (n,) N with the measured body z axis ``rot[:, :, 2]``."""
    return mass_kg * so3.dot(a_quad, rot[:, :, 2])


def body_force_setpoint(a_c: FloatArray, rot: FloatArray, mass_kg: float) -> FloatArray:
    """Eq. 9: ``f_b,d = R^T (m a_d - m g) = R^T m a_c`` (n, 3) N, body frame."""
    return so3.mat_t_vec(rot, mass_kg * a_c)


def attitude_error(rot_r: FloatArray, rot: FloatArray) -> FloatArray:
    """Eq. 10: ``R_e = 1/2 (R_r^T R - R^T R_r)^vee`` (n, 3), rad (small-angle: the rotation
    vector from R_r to R)."""
    return so3.vee(so3.mul_rot_t(rot_r, rot))


#: Signs of tau_x / l, tau_y / l, tau_z / c_tau in T1..T4 (the inverse of Eq. 1/3).
_MIX_SIGNS = so3.sign_table([[-1.0, 1.0, 1.0, -1.0],
                       [-1.0, -1.0, 1.0, 1.0],
                       [-1.0, 1.0, -1.0, 1.0]])


def quad_mixer(thrust_n: FloatArray, torque_b: FloatArray, body: BodyParams,
               scale: FloatArray | None = None) -> FloatArray:
    """Inverse of Eq. 1/3: rotor thrusts (n, 4) N for collective ``thrust_n`` (n,) and
    torque (n, 3) N m (unsaturated): ``T_i = (((T +- tx) +- ty) +- tz) / 4``. ``scale``: the
    controller's :func:`~ductam_logs.sim.dynamics.torque_scale` of ``body``, made once."""
    sl = SQRT_HALF * body.arm_length_m
    if thrust_n.shape[0] > so3.WIDE:  # column by column (the same sums; for many rows)
        tx = torque_b[:, 0] / sl
        ty = torque_b[:, 1] / sl
        tz = torque_b[:, 2] / body.drag_torque_m
        out = np.empty((thrust_n.shape[0], 4))
        out[:, 0] = (((thrust_n - tx) - ty) - tz) * 0.25
        out[:, 1] = (((thrust_n + tx) - ty) + tz) * 0.25
        out[:, 2] = (((thrust_n + tx) + ty) - tz) * 0.25
        out[:, 3] = (((thrust_n - tx) + ty) + tz) * 0.25
        return out
    scaled = torque_b / (torque_scale(body) if scale is None else scale)  # tx, ty, tz
    signed = scaled[:, :, None] * _MIX_SIGNS  # (n, 3, 4); adding -x is subtracting x
    return (((thrust_n[:, None] + signed[:, 0]) + signed[:, 1]) + signed[:, 2]) * 0.25


def duct_mixer(a_duct: FloatArray, ctl: ControllerParams) -> FloatArray:
    """Eq. 16: normalized thrust commands (n, 2) = K_duct a_duct, k5 = k6, clipped to -1..1."""
    frac = np.where(a_duct >= 0.0, ctl.duct_gain_push, ctl.duct_gain_pull) * a_duct
    frac = np.minimum(np.maximum(frac, -1.0), 1.0)
    out = np.empty((frac.shape[0], 2))
    out[:, 0] = frac
    out[:, 1] = frac
    return out


@dataclass(frozen=True, eq=False)
class ControlOutput:
    """What the controller produced at one step (for the actuators and the logs).

    Attributes:
        command: (n, 6) normalized actuator commands (rotors 0..1, ducts -1..1).
        accel_d: (n, 3) Eq. 7 output, m/s^2.
        rot_r: (n, 3, 3) reference attitude.
        thrust_n: (n,) collective rotor thrust setpoint, N.
        duct_frac: (n,) normalized duct thrust command (-1..1).
        a_duct: (n,) Eq. 12, m/s^2.
    """

    command: FloatArray
    accel_d: FloatArray
    rot_r: FloatArray
    thrust_n: FloatArray
    duct_frac: FloatArray
    a_duct: FloatArray


class Controller:
    """The cascade of Sec. III with its rate-loop state for ``n`` runs."""

    def __init__(self, n: int, body: BodyParams, act: ActuatorParams, ctl: ControllerParams,
                 dt: float) -> None:
        self.body, self.act, self.ctl, self.dt = body, act, ctl, dt
        self.rate_int = np.zeros((n, 3))
        self.prev_err = np.zeros((n, 3))
        self.d_filt = np.zeros((n, 3))
        self._kr = np.array([ctl.k_r_rp, ctl.k_r_rp, ctl.k_r_yaw])
        self._rate_lim = np.array([ctl.max_rate_rp, ctl.max_rate_rp, ctl.max_rate_yaw])
        self._kp = np.array([ctl.rate_kp_rp, ctl.rate_kp_rp, ctl.rate_kp_yaw])
        self._ki = np.array([ctl.rate_ki_rp, ctl.rate_ki_rp, ctl.rate_ki_yaw])
        self._kd = np.array([ctl.rate_kd_rp, ctl.rate_kd_rp, 0.0])
        self._j = np.asarray(body.inertia_kg_m2, dtype=np.float64)
        self._d_alpha = 1.0 - math.exp(-2.0 * math.pi * ctl.rate_d_lpf_hz * dt)
        t_max = 4.0 * act.rotor_max_thrust_n
        self._t_lim = (ctl.min_thrust_frac * t_max, ctl.max_thrust_frac * t_max)
        self._outer_decim = max(1, round(1.0 / (ctl.position_rate_hz * dt)))
        self._calls = 0
        # the rate loop's constants as (n, 3) rows (same values; numpy's same-shape loops
        # are the cheap ones for small n)
        def rows(values: FloatArray) -> FloatArray:
            return np.tile(values, (n, 1))

        self._neg_kr_n = rows(-self._kr)
        self._rate_lim_n = rows(self._rate_lim)
        self._neg_rate_lim_n = rows(-self._rate_lim)
        self._int_lim_n = np.full((n, 3), ctl.rate_int_limit)
        self._neg_int_lim_n = np.full((n, 3), -ctl.rate_int_limit)
        self._dt_n = np.full((n, 3), dt)
        self._d_alpha_n = np.full((n, 3), self._d_alpha)
        self._j_n, self._kp_n = rows(self._j), rows(self._kp)
        self._ki_n, self._kd_n = rows(self._ki), rows(self._kd)
        self._mass_n = np.full(n, body.mass_kg)
        self._t_lo_n = np.full(n, self._t_lim[0])
        self._t_hi_n = np.full(n, self._t_lim[1])
        # rotor_command's constants, (n, 4)
        self._zero_n4 = np.zeros((n, 4))
        self._k_n4 = np.full((n, 4), act.rotor_k_n_per_rpm2)
        self._idle_n4 = np.full((n, 4), act.rotor_idle_rpm)
        self._max_rpm_n4 = np.full((n, 4), act.rotor_max_rpm)
        self._mix_scale = torque_scale(body)
        self._held: tuple[FloatArray, Decomposition, FloatArray, FloatArray,
                          FloatArray] | None = None

    def step(self, sp: Setpoint, p: FloatArray, v: FloatArray, rot: FloatArray, w: FloatArray,
             duct: BoolArray) -> ControlOutput:
        """One control step from the estimated state (p, v, rot, w) for modes ``duct`` (n,).

        The outer loop (Eq. 7, 11-13, flatness, duct mixer) runs every ``outer_decim``-th call
        (``ControllerParams.position_rate_hz``) and is held in between, as PX4's position
        controller runs slower than its attitude and rate loops; the thrust (Eq. 8, with the
        current z_B), attitude and rate loops run at every call.
        """
        body, ctl = self.body, self.ctl
        held = self._held
        if held is None or self._calls % self._outer_decim == 0:
            a_d = position_pd(sp, p, v, ctl)
            a_c = a_d.copy()
            a_c[:, 2] += body.gravity_m_s2
            dec = decompose_acceleration(a_c, sp.yaw, duct)
            rot_r = attitude_from_acceleration(dec.a_quad, sp.yaw, ctl.max_tilt_rad)
            forced = np.isfinite(sp.duct_force_n) & duct
            if forced.any():  # a force setpoint (rig test) replaces m a_duct
                dec = Decomposition(
                    a_duct=np.where(forced, sp.duct_force_n / body.mass_kg, dec.a_duct),
                    a_quad=dec.a_quad)
            frac = np.minimum(np.maximum(
                np.where(dec.a_duct >= 0.0, ctl.duct_gain_push, ctl.duct_gain_pull)
                * dec.a_duct, -1.0), 1.0)  # duct_mixer (Eq. 16), one column since k5 = k6
            u_duct = duct_command(frac)  # the output stage of the held duct command
            self._held = (a_d, dec, rot_r, frac, u_duct)
        else:
            a_d, dec, rot_r, frac, u_duct = held
        self._calls += 1
        # collective_thrust (Eq. 8) written out: m (a . z_B), the dot product left to right
        az = dec.a_quad * rot[:, :, 2]
        thrust = np.minimum(np.maximum(self._mass_n * ((az[:, 0] + az[:, 1]) + az[:, 2]),
                                       self._t_lo_n), self._t_hi_n)
        # attitude (Eq. 10, 13) and rates (Eq. 14-15)
        e_r = attitude_error(rot_r, rot)
        w_d = self._neg_kr_n * e_r
        w_d[:, 2] += sp.yaw_rate
        w_e = np.minimum(np.maximum(w_d, self._neg_rate_lim_n), self._rate_lim_n) - w
        dt = self._dt_n
        self.rate_int = np.minimum(np.maximum(self.rate_int + w_e * dt, self._neg_int_lim_n),
                                   self._int_lim_n)
        d_raw = (w_e - self.prev_err) / dt
        self.prev_err = w_e
        self.d_filt = self.d_filt + (d_raw - self.d_filt) * self._d_alpha_n
        torque = self._j_n * ((self._kp_n * w_e + self._ki_n * self.rate_int)
                              + self._kd_n * self.d_filt)
        rotor_thrust = quad_mixer(thrust, torque, body, self._mix_scale)
        command = np.empty((p.shape[0], 6))
        # rotor_command with (n, 4) constants: speed sqrt(T / k) within [idle, max], normalized
        rpm = np.sqrt(np.maximum(rotor_thrust, self._zero_n4) / self._k_n4)
        command[:, :4] = np.minimum(np.maximum(rpm, self._idle_n4), self._max_rpm_n4) \
            / self._max_rpm_n4
        command[:, 4:] = u_duct[:, None]
        return ControlOutput(command=command, accel_d=a_d, rot_r=rot_r, thrust_n=thrust,
                             duct_frac=frac, a_duct=dec.a_duct)
