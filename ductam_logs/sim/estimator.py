"""A simple estimator standing in for PX4's EKF2 fed by Vicon (Sec. IV-A).

* Position / velocity: a complementary filter. Every physics step predicts with the IMU's
  specific force rotated by the estimated attitude (``v += (R f_b + g) dt``, ``p += v dt``). A
  Vicon frame captured at step c reaches the filter ``mocap_latency_s`` later (step d); there
  the residual ``r = z - p_hat(d - assumed)`` is formed against the estimate ``assumed`` steps
  back (EKF2's ``EKF2_EV_DELAY``: the latency the estimator believes) and applied to the
  current estimate (``p += K_p r dt_m``, ``v += K_v r dt_m``). With the assumed delay equal to
  the true latency this is the delayed-fusion scheme of EKF2's time horizon (no lag); with
  less, the estimate lags the vehicle by about the difference at low frequency (the residual
  vanishes when p_hat(t) = p(t - latency + assumed)). With K_p = 16 1/s, K_v = 100 1/s^2 the
  error dynamics are s^2 + 16 s + 100 (wn 10 rad/s).
* Attitude: the estimated rotation is the true one times a small EKF error
  ``R_hat = R (I + hat(delta))`` with ``delta`` a Gauss-Markov process (SensorParams
  ``att_error_std_rad``, ``att_error_tau_s``): an error model of the EKF's Vicon-aided
  attitude rather than a second filter, which keeps the inner loop cheap.
* Angular velocity: the gyro (with its bias and noise), as PX4's ``vehicle_angular_velocity``.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt

from ductam_logs.sim import so3

FloatArray = npt.NDArray[np.float64]

__all__ = ["Estimator"]


class Estimator:
    """Position/velocity complementary filter with delayed mocap fusion, for ``n`` runs.

    ``history_steps``: how many past estimates are kept (at least the largest look-back of a
    residual, i.e. the latency in steps).
    """

    def __init__(self, p0: FloatArray, v0: FloatArray, gravity_m_s2: float,
                 pos_gain: float, vel_gain: float, mocap_dt: float,
                 history_steps: int = 0) -> None:
        self.p = p0.copy()
        self.v = v0.copy()
        self._g = gravity_m_s2
        # (n, 3) rows: subtracting 0 leaves x, y as they are
        self._g_vec = np.tile(np.array([0.0, 0.0, gravity_m_s2]), (self.p.shape[0], 1))
        self._dt_n: FloatArray | None = None
        self._kp = pos_gain * mocap_dt
        self._kv = vel_gain * mocap_dt
        self._pending: deque[tuple[int, int, FloatArray]] = deque()
        self._size = max(1, history_steps) + 2
        self._hist = np.repeat(p0[None, :, :], self._size, axis=0)
        self._step = 0

    def predict(self, accel_b: FloatArray, rot_hat: FloatArray, dt: float) -> None:
        """Propagate by ``dt`` with the IMU specific force (n, 3) body and attitude estimate;
        the new estimate is kept as that of the next step."""
        if self._dt_n is None or self._dt_n[0, 0] != dt:
            self._dt_n = np.full(self.p.shape, dt)
        dt_n = self._dt_n
        self.v += (so3.matvec(rot_hat, accel_b) - self._g_vec) * dt_n
        self.p += self.v * dt_n
        self._step += 1
        self._hist[self._step % self._size] = self.p

    def capture(self, z: FloatArray, deliver_step: int, compare_step: int) -> None:
        """A Vicon frame measured now (``z`` (n, 3)); it reaches the filter at ``deliver_step``
        and is compared there with the estimate of ``compare_step`` (clipped to the steps
        between now and delivery that the history holds)."""
        self._pending.append((deliver_step, compare_step, z.copy()))

    def deliver(self, step: int) -> None:
        """Fuse every residual due at or before ``step``."""
        while self._pending and self._pending[0][0] <= step:
            _, cmp, z = self._pending.popleft()
            cmp = min(max(cmp, self._step - self._size + 1), self._step)
            r = z - self._hist[cmp % self._size]
            self.p += self._kp * r
            self.v += self._kv * r

    @staticmethod
    def error_matrix(delta: FloatArray) -> FloatArray:
        """``I + hat(delta)`` (n, 3, 3) for the EKF attitude error ``delta`` (n, 3), rad."""
        e = so3.hat(delta)
        e[:, 0, 0] = 1.0
        e[:, 1, 1] = 1.0
        e[:, 2, 2] = 1.0
        return e

    @staticmethod
    def attitude(rot: FloatArray, error: FloatArray) -> FloatArray:
        """``R (I + hat(delta))``: the estimate for the true attitude ``rot`` and the error
        matrix of :meth:`error_matrix`."""
        return so3.mul_rot(rot, error)
