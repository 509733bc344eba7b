"""Errors and Jacobians of the graph's magnetic-heading and airspeed factors (pure numpy,
vectorised over the samples of a window; the factors are in :mod:`slamnav.graph.air_window`).
Rotation derivatives are with respect to the right perturbation ``R Exp(omega)`` of each
sample's attitude ``R_n0b`` (body attitude in the graph's frame n0); ``R_n0n`` is the local NED
in n0.

- **Heading**: the measured field in local NED, ``m_n = R_n0n^T R_n0b m_b``, points at the
  WMM declination ``D``: ``e = wrap(atan2(m_n,y, m_n,x) - D)`` (the heading error, rad; the
  tilt of the current estimate enters through the horizontal projection, as in a
  tilt-compensated compass). ``de = [-m_y, m_x, 0] dm_n / h^2``, ``dm_n = -R_nb [m_b x] omega``.
- **Airspeed + zero sideslip**: ``a = v_n0 - R_n0n (w_N, w_E, 0)``:
  ``e = (|a| - tas, (R_n0b^T a)_y)``; ``d(R^T a)/d omega = [(R^T a) x]``.
"""

from __future__ import annotations

import numpy as np


def heading_errors(R_n0b, R_n0n, m_b, declination: float):
    """``R_n0b`` (n, 3, 3), ``m_b`` (n, 3): ``(e (n,), J_rot (n, 3))``."""
    R_nb = np.einsum("ji,njk->nik", R_n0n, R_n0b)
    m_n = np.einsum("nij,nj->ni", R_nb, m_b)
    h2 = m_n[:, 0] ** 2 + m_n[:, 1] ** 2
    e = np.remainder(np.arctan2(m_n[:, 1], m_n[:, 0]) - declination + np.pi, 2.0 * np.pi) - np.pi
    # d e / d (R_nb x), x in the body
    g = (-m_n[:, 1, None] * R_nb[:, 0] + m_n[:, 0, None] * R_nb[:, 1]) / h2[:, None]
    return e, np.cross(m_b, g)  # g . (-[m_b x] omega) = (m_b x g) . omega


def heading_error(R_n0b, R_n0n, m_b, declination: float):
    """One sample: ``(e (1,), J_pose (1, 6))`` (pose tangent ``[omega_b, t_b]``)."""
    e, J = heading_errors(np.asarray(R_n0b)[None], R_n0n, np.asarray(m_b, float)[None], declination)
    return e, np.hstack([J, np.zeros((1, 3))])


def air_errors(R_n0b, v_n0, wind_ne, R_n0n, tas):
    """``R_n0b`` (n, 3, 3), ``v_n0`` (n, 3), ``wind_ne`` (2,), ``tas`` (n,):
    ``(e (n, 2), J_rot (n, 2, 3), J_vel (n, 2, 3), J_wind (n, 2, 2))``."""
    W = R_n0n[:, 0:2]
    a = v_n0 - W @ wind_ne
    s = np.linalg.norm(a, axis=1)
    a_b = np.einsum("nji,nj->ni", R_n0b, a)
    e = np.column_stack([s - tas, a_b[:, 1]])
    n = a.shape[0]
    J_rot = np.zeros((n, 2, 3))
    J_rot[:, 1, 0], J_rot[:, 1, 2] = a_b[:, 2], -a_b[:, 0]  # row y of [a_b x]
    J_vel = np.empty((n, 2, 3))
    J_vel[:, 0] = a / s[:, None]
    J_vel[:, 1] = R_n0b[:, :, 1]
    return e, J_rot, J_vel, -J_vel @ W
