"""Standstill measurement models: zero velocity (ZUPT) and zero angular rate (ZARU).

Pure functions returning ``(z, H, Rdiag)`` with ``z`` predicted minus measured, like
:mod:`slamnav.ekf.measurements`; ``n`` is the covariance size (estimated + consider states; the
consider columns stay zero: at rest the rate and the load that drive them are nil).

- ZUPT: the vehicle is at rest, ``v_n = 0``: ``z = v_n``, ``H = [0 I 0 ...]``.
- ZARU: at rest the body turns with the Earth only, ``w_ib_b = R_nb^T w_ie_n``. With the mean
  corrected rate ``w_c`` over the interval since the previous update,
  ``z = w_c - R_nb^T w_ie_n``; the attitude error ``R_est = Exp(dtheta_n) R_true`` enters as
  ``-R_nb^T [w_ie_n x]`` and the gyro instrument states through
  :func:`slamnav.ekf.measurements.gyro_error_jacobian`. Its noise: the white rate noise
  averaged over the interval, ``ARW^2 / T``, plus a floor for vibration.
"""

from __future__ import annotations

import numpy as np

from .. import geo
from ..frames import skew
from .measurements import gyro_error_jacobian
from .states import StateLayout


def zupt_zhr(v_n, n: int, sigma_mps: float):
    H = np.zeros((3, n))
    H[:, 3:6] = np.eye(3)
    return np.array(v_n, float), H, np.full(3, sigma_mps ** 2)


def zaru_zhr(lat: float, R_nb, w_c_b, f_b, layout: StateLayout, n: int, var_rate: float):
    """``w_c_b`` / ``f_b``: mean corrected rate (rad/s) and specific force (m/s^2), body FRD;
    ``var_rate``: variance of each axis of ``w_c_b`` ((rad/s)^2)."""
    R_nb = np.asarray(R_nb, float)
    w_ie_n = geo.earth_rate_n(lat)
    z = np.asarray(w_c_b, float) - R_nb.T @ w_ie_n
    H = np.zeros((3, n))
    H[:, 6:9] = -R_nb.T @ skew(w_ie_n)
    H[:, :layout.n] += gyro_error_jacobian(layout, w_c_b, f_b)
    return z, H, np.full(3, var_rate)
