"""Compiled GNSS measurement update (the hot path at 5-10 Hz over hours of flight).

The same models as :mod:`slamnav.ekf.measurements` (the readable reference, which the tests
compare this with): ``z`` predicted minus measured (NED), antenna lever arm in position and
velocity, chi-square gate, Joseph-form update, closed-loop feedback into the navigation state
and the instrument parameters.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geo import OMEGA_E
from ..ins._kernels import quat_to_dcm_s, qmul_s, radii_s, rotvec_quat_s, skew_into
from ..types import G0_STD
from ._linalg import cholesky, quad_form_inv, right_solve


@njit(cache=True)
def gnss_zhr(nav, fix_lla, fix_vel, psig, vsig, use_vel, lever, w_ib, f_b, dt_ext, par_index, n,
             cons_code):
    """``(z, H, Rdiag)`` of one fix: 3 rows (position) or 6 (position, velocity). ``n`` is the
    covariance size; its last ``cons_code.size`` columns are the Schmidt consider states (gyro
    misalignment / g-dependent drift enter the lever-arm velocity like the gyro drift, per unit
    rate ``w_j`` / load ``df_j / g0``)."""
    m = 6 if use_vel else 3
    z = np.zeros(m)
    H = np.zeros((m, n))
    Rd = np.zeros(m)
    R = np.empty((3, 3))
    quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], R)
    la = R @ lever
    lat, lon, h = nav[0], nav[1], nav[2]
    r_m, r_n = radii_s(lat)
    dN = la[0] + nav[3] * dt_ext
    dE = la[1] + nav[4] * dt_ext
    dD = la[2] + nav[5] * dt_ext
    a_lat = lat + dN / (r_m + h)
    a_lon = lon + dE / ((r_n + h) * math.cos(lat))
    a_h = h - dD
    fr_m, fr_n = radii_s(fix_lla[0])
    dlon = (a_lon - fix_lla[1] + math.pi) % (2.0 * math.pi) - math.pi
    z[0] = (a_lat - fix_lla[0]) * (fr_m + fix_lla[2])
    z[1] = dlon * (fr_n + fix_lla[2]) * math.cos(fix_lla[0])
    z[2] = -(a_h - fix_lla[2])
    for i in range(3):
        H[i, i] = 1.0
        H[i, 3 + i] = dt_ext  # the antenna extrapolated by the velocity to the fix's time
        Rd[i] = psig[i] * psig[i]
    skew_into(H, 0, 6, la, -1.0)  # -[la x]
    if use_vel:
        slat = math.sin(lat)
        clat = math.cos(lat)
        w_in = np.empty(3)
        w_in[0] = OMEGA_E * clat + nav[4] / (r_n + h)
        w_in[1] = -nav[3] / (r_m + h)
        w_in[2] = -OMEGA_E * slat - nav[4] * slat / clat / (r_n + h)
        w_nb = w_ib - R.T @ w_in
        c = np.empty(3)
        c[0] = w_nb[1] * lever[2] - w_nb[2] * lever[1]
        c[1] = w_nb[2] * lever[0] - w_nb[0] * lever[2]
        c[2] = w_nb[0] * lever[1] - w_nb[1] * lever[0]
        lv = R @ c
        for i in range(3):
            z[3 + i] = nav[3 + i] + lv[i] - fix_vel[i]
            H[3 + i, 3 + i] = 1.0
            Rd[3 + i] = vsig[i] * vsig[i]
        skew_into(H, 3, 6, lv, -1.0)  # -[lv x]
        # -R [l x] J_gyro
        Lx = np.zeros((3, 3))
        skew_into(Lx, 0, 0, lever, 1.0)
        RL = R @ Lx
        for s in range(par_index.size):
            j = par_index[s]
            kind = j // 3
            a = j % 3
            if kind == 0:
                g = 1.0
            elif kind == 1:
                g = w_ib[a]
            elif kind == 5:
                g = f_b[a] / G0_STD
            else:
                continue
            for i in range(3):
                H[3 + i, 9 + s] -= RL[i, a] * g
        n_est = n - cons_code.size
        for s in range(cons_code.size):
            code = cons_code[s]
            typ = code // 9
            a = (code // 3) % 3
            j = code % 3
            if typ == 0:
                g = w_ib[j]
            elif typ == 1:
                g = (f_b[j] + (G0_STD if j == 2 else 0.0)) / G0_STD
            else:
                continue
            for i in range(3):
                H[3 + i, n_est + s] -= RL[i, a] * g
    return z, H, Rd


@njit(cache=True)
def _innovation_cov(P, H, Rd):
    m = H.shape[0]
    PHt = P @ H.T
    S = H @ PHt
    for i in range(m):
        S[i, i] += Rd[i]
    for i in range(m):
        for j in range(i + 1, m):
            s = 0.5 * (S[i, j] + S[j, i])
            S[i, j] = s
            S[j, i] = s
    return PHt, S


@njit(cache=True)
def _schmidt_joseph(P, PHt, L, H, Rd, z, n_est):
    """Schmidt-Kalman update in Joseph form, in place; returns the correction ``dx`` (n).

    The gain ``K = P H^T S^-1`` has its rows of the consider states (indices ``>= n_est``)
    zeroed: they are never estimated, so their covariance block ``P_cc`` is left exactly as it
    was, while the cross block ``P_xc`` is updated with the estimated states' gain. The Joseph
    form ``(I - K H) P (I - K H)^T + K R K^T`` is the covariance of any gain, the suboptimal
    Schmidt gain included. ``L`` is the Cholesky factor of the innovation covariance ``S``."""
    n = P.shape[0]
    m = z.size
    K = right_solve(PHt, L)
    for i in range(n_est, n):
        for j in range(m):
            K[i, j] = 0.0
    dx = K @ z
    Pc = P[n_est:, n_est:].copy()
    IKH = -K @ H
    for i in range(n):
        IKH[i, i] += 1.0
    KR = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            KR[i, j] = K[i, j] * Rd[j]
    Pn = IKH @ P @ IKH.T + KR @ K.T
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.5 * (Pn[i, j] + Pn[j, i])
    for i in range(n_est, n):  # exactly unchanged (not only to rounding)
        for j in range(n_est, n):
            P[i, j] = Pc[i - n_est, j - n_est]
    return dx


@njit(cache=True)
def schmidt_update(P, H, Rd, z, n_est):
    """Linear Schmidt-Kalman update of ``P`` (in place) with ``z`` (m), ``H`` (m, n), diagonal
    ``Rd`` (m); states ``>= n_est`` are consider states. Returns ``(dx, nis)``."""
    PHt, S = _innovation_cov(P, H, Rd)
    L = cholesky(S)
    return _schmidt_joseph(P, PHt, L, H, Rd, z, n_est), quad_form_inv(L, z)


@njit(cache=True)
def gnss_update(nav, par, P, fix_lla, fix_vel, psig, vsig, use_vel, lever, w_ib, f_b, dt_ext,
                par_index, threshold, dx_out, z_out, cons_code):
    """One fix: gate (``nis > threshold`` rejects; ``threshold < 0`` accepts always), Schmidt
    (consider states ``cons_code``, the last rows of ``P``) Joseph update and feedback of the
    estimated states, all in place. Returns ``(nis, accepted)``; ``z_out[:m]`` receives the
    innovation, ``dx_out`` the applied correction (added to it; zero for consider states)."""
    n = P.shape[0]
    z, H, Rd = gnss_zhr(nav, fix_lla, fix_vel, psig, vsig, use_vel, lever, w_ib, f_b, dt_ext,
                        par_index, n, cons_code)
    m = z.size
    for i in range(m):
        z_out[i] = z[i]
    PHt, S = _innovation_cov(P, H, Rd)
    L = cholesky(S)
    nis = quad_form_inv(L, z)
    if threshold >= 0.0 and nis > threshold:
        return nis, False
    dx = _schmidt_joseph(P, PHt, L, H, Rd, z, n - cons_code.size)
    # closed-loop feedback
    r_m, r_n = radii_s(nav[0])
    h = nav[2]
    lat = nav[0]
    nav[0] = lat - dx[0] / (r_m + h)
    nav[1] = nav[1] - dx[1] / ((r_n + h) * math.cos(lat))
    nav[2] = h + dx[2]
    for i in range(3):
        nav[3 + i] -= dx[3 + i]
    cw, cx, cy, cz = rotvec_quat_s(-dx[6], -dx[7], -dx[8])
    qw, qx, qy, qz = qmul_s(cw, cx, cy, cz, nav[6], nav[7], nav[8], nav[9])
    nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if qw < 0:
        nq = -nq
    nav[6] = qw / nq
    nav[7] = qx / nq
    nav[8] = qy / nq
    nav[9] = qz / nq
    for s in range(par_index.size):
        par[par_index[s]] += dx[9 + s]
    for i in range(n):
        dx_out[i] += dx[i]
    return nis, True
