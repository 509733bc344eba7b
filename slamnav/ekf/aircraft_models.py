"""Measurement models of the aircraft sensors: ``(z, H, Rdiag)`` with ``z`` = predicted minus
measured and ``H`` its derivative with respect to the error state (``dp_n``, ``dv_n``: estimate
minus truth; ``R_est = Exp(dtheta_n) R_true``; parameter states ``x = p_true - p_est``), as the
other models of the filter (:mod:`slamnav.ekf.zupt`, :mod:`slamnav.ekf.nhc`).

- **Barometer**: ``h_baro = h + b``: ``z = (h_est + b_est) - h_baro``,
  ``H[dp_D] = -1`` (down is positive), ``H[x_b] = -1``.
- **Magnetic heading**: the field is tilt-compensated with the estimated roll and pitch,
  ``m_h = Ry(pitch) Rx(roll) m_b``, and the heading is ``psi_m = D - atan2(m_h,y, m_h,x)`` with
  the WMM declination ``D``; ``z = wrap(psi(R_est) - psi_m)`` with
  ``psi(R) = atan2(R_10, R_00)`` and, from ``dR = [dtheta x] R``,
  ``H_att = (-R_00 R_20, -R_10 R_20, R_00^2 + R_10^2) / (R_00^2 + R_10^2)``.
- **Airspeed**: the air-relative velocity ``a = v_n - (w_N, w_E, 0)``; ``z = |a_est| - tas``,
  ``H_vel = a^T/|a|``, ``H_wind = a_NE^T/|a|`` (``a_est = a + dv + x_w``).
- **Zero sideslip** (fixed wing): ``z = (R_est^T a_est)_y`` measured 0, ``H_vel = (R^T)_y``,
  ``H_wind = (R^T)_y,NE``, ``H_att = (R^T [a x])_y``.
"""

from __future__ import annotations

import math

import numpy as np

from ..frames import skew


def baro_zhr(h_est: float, b_est: float, h_meas: float, sigma: float, n: int, i_bias: int):
    H = np.zeros((1, n))
    H[0, 2] = -1.0
    H[0, i_bias] = -1.0
    return np.array([h_est + b_est - h_meas]), H, np.array([sigma * sigma])


def tilt_compensated_heading(R_nb: np.ndarray, m_b: np.ndarray, declination: float) -> float:
    """True heading (rad) from the body field ``m_b`` with the roll and pitch of ``R_nb``."""
    pitch = math.asin(max(-1.0, min(1.0, -R_nb[2, 0])))
    roll = math.atan2(R_nb[2, 1], R_nb[2, 2])
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    mx = cp * m_b[0] + sp * sr * m_b[1] + sp * cr * m_b[2]
    my = cr * m_b[1] - sr * m_b[2]
    return declination - math.atan2(my, mx)


def heading_zhr(R_nb: np.ndarray, psi_meas: float, sigma: float, n: int):
    r00, r10, r20 = R_nb[0, 0], R_nb[1, 0], R_nb[2, 0]
    c = r00 * r00 + r10 * r10
    H = np.zeros((1, n))
    H[0, 6:9] = (-r00 * r20 / c, -r10 * r20 / c, 1.0)
    z = math.remainder(math.atan2(r10, r00) - psi_meas, 2.0 * math.pi)
    return np.array([z]), H, np.array([sigma * sigma])


def airspeed_zhr(v_n, wind_ne, tas: float, sigma: float, n: int, i_wind: int):
    a = np.array([v_n[0] - wind_ne[0], v_n[1] - wind_ne[1], v_n[2]])
    s = float(np.linalg.norm(a))
    H = np.zeros((1, n))
    H[0, 3:6] = a / s
    H[0, i_wind:i_wind + 2] = a[0:2] / s
    return np.array([s - tas]), H, np.array([sigma * sigma])


def sideslip_zhr(v_n, wind_ne, R_nb, sigma: float, n: int, i_wind: int):
    a = np.array([v_n[0] - wind_ne[0], v_n[1] - wind_ne[1], v_n[2]])
    Rt = np.asarray(R_nb).T
    H = np.zeros((1, n))
    H[0, 3:6] = Rt[1]
    H[0, 6:9] = (Rt @ skew(a))[1]
    H[0, i_wind:i_wind + 2] = Rt[1, 0:2]
    return np.array([Rt[1] @ a]), H, np.array([sigma * sigma])
