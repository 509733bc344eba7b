"""GNSS measurement models of the filter as pure functions returning ``(z, H, R)``.

The paper's 6 observations: antenna position and velocity, expressed in the geographic frame
(here NED, metres and m/s). ``z`` is "predicted minus measured", so ``z = H dx + noise`` for the
error state ``dx`` (computed minus true), with the lever arm ``l_b`` (body FRD, m) of the antenna:

- position: ``p_ant = p + R_nb l_b``; ``d p_ant = dp - [(R_nb l_b) x] dtheta``
- velocity: ``v_ant = v + R_nb (w_nb_b x l_b)``; ``d v_ant = dv - [(R_nb (w_nb x l)) x] dtheta
  - R_nb [l_b x] d(w_ib_b)`` where the gyro error ``d(w_ib_b)`` comes from the gyro states
  (bias, scale factor, g-dependent drift).
"""

from __future__ import annotations

import numpy as np

from .. import geo
from ..frames import skew
from ..ins.lever_arm import antenna_offset_n, antenna_velocity_offset_n
from ..types import G0_STD
from .states import StateLayout


def gyro_error_jacobian(layout: StateLayout, omega_b, f_b) -> np.ndarray:
    """3 x n: d(w_ib_b error) / d(state) of the gyro instrument states (body FRD)."""
    J = np.zeros((3, layout.n))
    for s, j in enumerate(layout.par_index):
        col = 9 + s
        kind, a = divmod(int(j), 3)
        if kind == 0:
            J[a, col] = 1.0
        elif kind == 1:
            J[a, col] = omega_b[a]
        elif kind == 5:
            J[a, col] = f_b[a] / G0_STD
    return J


def gnss_position(lla, v_n, R_nb, lever_arm_b, fix_lla, sigma_n, dt_ext: float, n: int):
    """Position observation. ``lla``/``v_n``/``R_nb``: the INS state at the IMU sample just
    before the fix; ``dt_ext`` (s, >= 0): the fix time minus that sample's time (the INS
    antenna position is extrapolated by the velocity). Returns ``(z (3,), H (3,n), R (3,3))``."""
    la_n = antenna_offset_n(R_nb, lever_arm_b)
    ant = geo.ned_offset_to_lla(np.asarray(lla, float), la_n + np.asarray(v_n, float) * dt_ext)
    z = geo.lla_diff_to_ned(ant, np.asarray(fix_lla, float))
    H = np.zeros((3, n))
    H[:, 0:3] = np.eye(3)
    H[:, 3:6] = dt_ext * np.eye(3)  # through the extrapolation by the velocity
    H[:, 6:9] = -skew(la_n)
    R = np.diag(np.asarray(sigma_n, float) ** 2)
    return z, H, R


def gnss_velocity(v_n, R_nb, omega_nb_b, lever_arm_b, fix_vel_n, sigma_n, layout: StateLayout,
                  omega_ib_b=None, f_b=None):
    """Velocity observation of the antenna. ``omega_nb_b``: body rate relative to NED (rad/s,
    FRD) used for the lever-arm velocity; ``omega_ib_b``/``f_b`` (corrected IMU signals) give the
    gyro-state columns. Returns ``(z (3,), H (3,n), R (3,3))``."""
    R_nb = np.asarray(R_nb, float)
    l_b = np.asarray(lever_arm_b, float)
    lv_n = antenna_velocity_offset_n(R_nb, omega_nb_b, l_b)
    z = np.asarray(v_n, float) + lv_n - np.asarray(fix_vel_n, float)
    H = np.zeros((3, layout.n))
    H[:, 3:6] = np.eye(3)
    H[:, 6:9] = -skew(lv_n)
    if omega_ib_b is not None and np.any(l_b):
        H += -R_nb @ skew(l_b) @ gyro_error_jacobian(layout, omega_ib_b, f_b)
    R = np.diag(np.asarray(sigma_n, float) ** 2)
    return z, H, R


def joseph_update(P, H, R, z):
    """Kalman update in Joseph form. Returns ``(dx, P_new, nis, S)``; ``P_new`` symmetric."""
    S = H @ P @ H.T + R
    S = 0.5 * (S + S.T)
    PHt = P @ H.T
    K = np.linalg.solve(S, PHt.T).T
    dx = K @ z
    IKH = np.eye(P.shape[0]) - K @ H
    Pn = IKH @ P @ IKH.T + K @ R @ K.T
    Pn = 0.5 * (Pn + Pn.T)
    nis = float(z @ np.linalg.solve(S, z))
    return dx, Pn, nis, S
