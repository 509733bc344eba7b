"""Errors and Jacobians of the graph's magnetic-heading and airspeed factors (pure numpy; the
factors are in :mod:`slamnav.graph.aircraft_factors`). Pose derivatives are with respect to
gtsam's Pose3 tangent ``[omega_b, t_b]`` (right perturbation ``R Exp(omega)``); ``R_n0b`` is
the body attitude in the graph's frame n0, ``R_n0n`` the local NED at the keyframe in n0.

- **Heading**: the measured field in local NED, ``m_n = R_n0n^T R_n0b m_b``, points at the
  WMM declination ``D``: ``e = wrap(atan2(m_n,y, m_n,x) - D)`` (the heading error, rad; the
  tilt of the current estimate enters through the horizontal projection, as in a
  tilt-compensated compass). ``de = [-m_y, m_x, 0] dm_n / h^2``, ``dm_n = -R_nb [m_b x] omega``.
- **Airspeed + zero sideslip**: ``a = v_n0 - R_n0n (w_N, w_E, 0)``:
  ``e = (|a| - tas, (R_n0b^T a)_y)``; ``d(R^T a)/d omega = [(R^T a) x]``.
"""

from __future__ import annotations

import math

import numpy as np


def heading_error(R_n0b, R_n0n, m_b, declination: float):
    """``(e (1,), J_pose (1, 6))``."""
    R_nb = R_n0n.T @ R_n0b
    m_n = R_nb @ m_b
    h2 = m_n[0] ** 2 + m_n[1] ** 2
    e = math.remainder(math.atan2(m_n[1], m_n[0]) - declination, 2.0 * math.pi)
    g = (-m_n[1] * R_nb[0] + m_n[0] * R_nb[1]) / h2  # d e / d (R_nb x), x in the body
    J = np.zeros((1, 6))
    J[0, 0:3] = np.cross(m_b, g)  # g . (-[m_b x] omega) = (m_b x g) . omega
    return np.array([e]), J


def air_error(R_n0b, v_n0, wind_ne, R_n0n, tas: float):
    """``(e (2,), J_pose (2, 6), J_vel (2, 3), J_wind (2, 2))``."""
    W = R_n0n[:, 0:2]
    a = v_n0 - W @ wind_ne
    s = float(np.linalg.norm(a))
    a_b = R_n0b.T @ a
    e = np.array([s - tas, a_b[1]])
    J_pose = np.zeros((2, 6))
    J_pose[1, 0:3] = (a_b[2], 0.0, -a_b[0])  # row y of [a_b x]
    J_vel = np.empty((2, 3))
    J_vel[0] = a / s
    J_vel[1] = R_n0b[:, 1]
    J_wind = -J_vel @ W
    return e, J_pose, J_vel, J_wind
