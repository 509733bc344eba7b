"""Gyro bias from the mean rate of a standstill, and how much of it the Earth rate lets through.

At rest the gyros measure ``w_b = R_bn w_ie_n + b_g + noise``. Levelling gives roll and pitch,
so the *vertical* component of the Earth rate (``-Omega_E sin(lat)`` along the levelled down
axis) is known and the levelled-down component of the bias follows from the mean rate to the
white-noise limit ``ARW / sqrt(T)``. The *horizontal* Earth rate ``Omega_E cos(lat)`` points
north, i.e. along the unknown heading:

- where gyrocompassing works (the bias prior is well below the horizontal Earth rate) the
  horizontal mean rate gives the heading, and the horizontal bias keeps its prior;
- otherwise (consumer and most industrial MEMS: bias >> Earth rate) the horizontal mean rate is
  taken as bias, with the heading unknown (uniform): the Earth rate's projection then adds a
  per-axis variance ``(Omega_E cos(lat))^2 / 2`` -- the observability limit of the horizontal
  gyro biases at rest (about 7 deg/h at 45 deg latitude); the vertical one has no such limit.

Each levelled axis combines that measurement with the noise spec's prior (a Gaussian product),
and the result is rotated into body FRD.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..frames import euler_to_dcm
from ..geo import OMEGA_E
from ..types import ImuNoiseSpec


@dataclass(frozen=True, eq=False)
class StaticBias:
    b_g: np.ndarray  #: (3,) gyro bias estimate, body FRD, rad/s
    cov: np.ndarray  #: (3, 3) its covariance, body FRD, (rad/s)^2
    duration_s: float  #: length of the averaging window, s


def horizontal_limit(lat: float) -> float:
    """Per-axis 1-sigma (rad/s) the unknown heading leaves on a horizontal gyro bias at rest."""
    return OMEGA_E * abs(math.cos(lat)) / math.sqrt(2.0)


def static_gyro_bias(w_mean_b, roll: float, pitch: float, lat: float, duration_s: float,
                     noise: ImuNoiseSpec, heading_known: bool) -> StaticBias:
    """Bias estimate and covariance from the mean rate ``w_mean_b`` (body FRD, rad/s) of a
    standstill of ``duration_s`` s, levelled at ``roll``/``pitch`` (see the module docstring).
    ``heading_known``: the horizontal rate was spent on gyrocompassing."""
    R_lb = euler_to_dcm(np.array([roll, pitch, 0.0]))  # body -> levelled (yaw 0)
    w_l = R_lb @ np.asarray(w_mean_b, float)
    s0 = noise.gyro_bias_total_sigma ** 2
    white = noise.gyro_arw ** 2 / max(duration_s, 1e-3)
    meas = np.array([w_l[0], w_l[1], w_l[2] + OMEGA_E * math.sin(lat)])
    var_m = np.full(3, white)
    var_m[:2] += horizontal_limit(lat) ** 2
    use = np.array([not heading_known, not heading_known, True])
    post_var = np.where(use, s0 * var_m / (s0 + var_m), s0)
    post = np.where(use, s0 / (s0 + var_m) * meas, 0.0)
    return StaticBias(R_lb.T @ post, R_lb.T @ np.diag(post_var) @ R_lb, float(duration_s))
