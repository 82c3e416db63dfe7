"""Instrument models: IMU (every physics step) and motion capture (100 Hz, noisy, delayed).

* IMU: specific force in body FLU ``f_b = R^T (a - g) + n_a`` and rate ``w + b_g + n_g`` with a
  drifting gyro bias ``b_g`` (Gauss-Markov), sampled every physics step; the white noise
  ``n_a``, ``n_g`` is drawn at ``imu_rate_hz`` (250 Hz) and held between draws. Noise values in
  SensorParams.
* Mocap: the true CoM position plus white noise at each Vicon frame (``mocap_rate_hz``); the
  estimator receives it ``mocap_latency_s`` later (the fusion of a delayed measurement is in
  :mod:`ductam_logs.sim.estimator`). The recorded mocap stream holds the capture time (the Vicon
  frame time) and the noisy pose; the attitude noise of the recording is added after the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ductam_logs.sim import so3
from ductam_logs.sim.params import BodyParams, SensorParams

FloatArray = npt.NDArray[np.float64]

__all__ = ["ImuSample", "imu_sample", "mocap_position"]


@dataclass(frozen=True, eq=False)
class ImuSample:
    """Accelerometer ``accel_b`` (n, 3) m/s^2 and gyro ``gyro_b`` (n, 3) rad/s, body FLU."""

    accel_b: FloatArray
    gyro_b: FloatArray


def imu_sample(rot: FloatArray, specific_w: FloatArray, w: FloatArray, gyro_bias: FloatArray,
               xi: FloatArray, sens: SensorParams) -> ImuSample:
    """One IMU sample. ``xi`` (n, 6) standard normals (accel 3, gyro 3)."""
    accel = so3.mat_t_vec(rot, specific_w) + sens.accel_noise_m_s2 * xi[:, :3]
    gyro = w + gyro_bias + sens.gyro_noise_rad_s * xi[:, 3:6]
    return ImuSample(accel_b=accel, gyro_b=gyro)


def mocap_position(p: FloatArray, xi: FloatArray, sens: SensorParams) -> FloatArray:
    """Measured CoM position (n, 3) m at a Vicon frame; ``xi`` (n, 3) standard normals."""
    return p + sens.mocap_pos_noise_m * xi


def gravity_vector(body: BodyParams) -> FloatArray:
    """(3,) world gravity, m/s^2."""
    return np.array([0.0, 0.0, -body.gravity_m_s2])
