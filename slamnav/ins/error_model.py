"""The paper's strapdown error model (Doronin et al. 2012, eqs. (1), (2) and the expanded system),
in its geographic trihedron M (x North, y Up, z East), and its mapping to the filter's NED state.

Paper navigation error state, in this order (``PAPER_NAV_STATES``)::

    e_r = (chi, alpha, beta)   small rotation about (N, U, E), rad
    dV  = (dVx, dVy, dVz)      velocity error in NUE, m/s (computed - true)
    (dphi, dh, dlambda)        latitude (rad), height (m), longitude (rad) errors

Equations (vector form): ``de_r/dt = e_r x w_M - eps_M + dw_M`` and
``d(dV)/dt = -e_r x f_M + da_M - da^k`` (+ the gravity error), ``w_M = w_ie + w_en``.

Sign of ``e_r``: the paper's equations hold for ``R_true = Exp(e_r) R_computed``, i.e. ``e_r`` is
*minus* the project's attitude error (``frames.attitude_error_n``: ``R_est = Exp(dtheta_n)
R_true``): ``e_r = -R_NUE_NED @ dtheta_n`` (derivation in docs/ekf.md).

Two forms are built by :func:`paper_nav_F`:

- ``exact=True``: the paper's expanded scalar system as printed (spherical Earth of radius
  ``r = R + h``, no gravity-height coupling, the Coriolis-compensation error ``da^k`` left out),
  **with the slip in its dlambda equation corrected**: the dphi term is
  ``V_z sin(phi) / (r cos^2 phi)`` (the paper prints it without ``sin phi``).
- ``exact=False`` (what the filter uses): the same equations on the WGS-84 ellipsoid (meridian
  and prime-vertical radii and their latitude derivatives), with ``da^k`` expanded
  (``d[(2 w_ie + w_en) x V]``) and the normal-gravity gradient in latitude and height (the
  unstable vertical channel).

:func:`nav_F_ned` maps the full form to the filter's state ``[dp_n (m), dv_n, dtheta_n]`` (NED):
``F_ned = T^-1 F_M T + (dT^-1/dt) T`` with ``x_M = T x_ned``.
:func:`instrument_coupling` gives the columns of the instrument-error states (the kernels'
18-parameter layout, see :mod:`slamnav.ins._kernels`).

The functions are compiled with numba so that the filter's kernel calls them directly.
"""

from __future__ import annotations

import math

import numpy as np

from ._blas import preload_cython_blas

preload_cython_blas()  # before numba loads its BLAS: no scipy.linalg import (see _blas)

from numba import njit

from ..geo import A, E2, F, GAMMA_E, K_SOMIGLIANA, M_GRAV, OMEGA_E
from ..types import G0_STD
from ._kernels import skew_into

PAPER_NAV_STATES = ("chi", "alpha", "beta", "dVx", "dVy", "dVz", "dphi", "dh", "dlambda")
NED_NAV_STATES = ("dp_N", "dp_E", "dp_D", "dv_N", "dv_E", "dv_D", "dth_N", "dth_E", "dth_D")


@njit(cache=True)
def _radii_and_derivs(lat):
    s = math.sin(lat)
    c = math.cos(lat)
    w2 = 1.0 - E2 * s * s
    w = math.sqrt(w2)
    r_n = A / w
    r_m = A * (1.0 - E2) / (w2 * w)
    dr_n = A * E2 * s * c / (w2 * w)
    dr_m = 3.0 * A * (1.0 - E2) * E2 * s * c / (w2 * w2 * w)
    return r_m, r_n, dr_m, dr_n


@njit(cache=True)
def _gravity_derivs(lat, h):
    """d(gamma)/d(lat) and d(gamma)/dh of WGS-84 normal gravity (as in geo.normal_gravity)."""
    s = math.sin(lat)
    c = math.cos(lat)
    s2 = s * s
    w2 = 1.0 - E2 * s2
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / math.sqrt(w2)
    hk = 1.0 - 2.0 / A * (1.0 + F + M_GRAV - 2.0 * F * s2) * h + 3.0 / (A * A) * h * h
    dg0_ds2 = GAMMA_E * (K_SOMIGLIANA / math.sqrt(w2) + (1.0 + K_SOMIGLIANA * s2) * 0.5 * E2 / (w2 * math.sqrt(w2)))
    dhk_ds2 = 4.0 * F / A * h
    d_lat = (dg0_ds2 * hk + g0 * dhk_ds2) * 2.0 * s * c
    d_h = g0 * (-2.0 / A * (1.0 + F + M_GRAV - 2.0 * F * s2) + 6.0 / (A * A) * h)
    return d_lat, d_h


@njit(cache=True)
def paper_F_kernel(lat, h, vx, vy, vz, fx, fy, fz, r_sph, exact, out):
    """Fill ``out`` (9x9) with the continuous-time F of the paper's state (NUE, see module doc).

    ``v``/``f`` are the velocity and specific force in NUE (m/s, m/s^2); ``r_sph`` is the
    spherical radius ``R + h`` used when ``exact``."""
    for i in range(9):
        for j in range(9):
            out[i, j] = 0.0
    s = math.sin(lat)
    c = math.cos(lat)
    t = s / c
    if exact:
        r_m = r_sph
        r_n = r_sph
        dr_m = 0.0
        dr_n = 0.0
    else:
        R_M, R_N, dr_m, dr_n = _radii_and_derivs(lat)
        r_m = R_M + h
        r_n = R_N + h
    W = OMEGA_E
    # w_M = w_ie + w_en (paper: w_x, w_y, w_z)
    wie = (W * c, W * s, 0.0)
    wen = (vz / r_n, vz * t / r_n, -vx / r_m)
    w = (wie[0] + wen[0], wie[1] + wen[1], wie[2] + wen[2])
    # Jacobian of w_M (= dw_M) w.r.t. [dVx, dVy, dVz, dphi, dh]; columns 3..8 of the state
    Jw = np.zeros((3, 9))
    Jw[0, 5] = 1.0 / r_n
    Jw[1, 5] = t / r_n
    Jw[2, 3] = -1.0 / r_m
    Jw[0, 6] = -W * s - vz * dr_n / (r_n * r_n)
    Jw[1, 6] = W * c + vz / (r_n * c * c) - vz * t * dr_n / (r_n * r_n)
    Jw[2, 6] = vx * dr_m / (r_m * r_m)
    Jw[0, 7] = -vz / (r_n * r_n)
    Jw[1, 7] = -vz * t / (r_n * r_n)
    Jw[2, 7] = vx / (r_m * r_m)
    # (1) attitude: e x w_M = -[w_M x] e, plus dw_M
    skew_into(out, 0, 0, w, -1.0)
    for i in range(3):
        for j in range(3, 9):
            out[i, j] += Jw[i, j]
    # (2) velocity: -e x f = [f x] e
    out[3, 1] = -fz
    out[3, 2] = fy
    out[4, 0] = fz
    out[4, 2] = -fx
    out[5, 0] = -fy
    out[5, 1] = fx
    if not exact:
        # - da^k, a^k = (2 w_ie + w_en) x V:  da^k = (2 dw_ie + dw_en) x V + (2 w_ie + w_en) x dV
        u = (2.0 * wie[0] + wen[0], 2.0 * wie[1] + wen[1], 2.0 * wie[2] + wen[2])
        # (2 w_ie + w_en) x dV
        out[3, 4] -= -u[2]
        out[3, 5] -= u[1]
        out[4, 3] -= u[2]
        out[4, 5] -= -u[0]
        out[5, 3] -= -u[1]
        out[5, 4] -= u[0]
        # (2 dw_ie + dw_en) x V = -[V x] (2 dw_ie + dw_en)
        Jd = Jw.copy()
        Jd[0, 6] += -W * s
        Jd[1, 6] += W * c
        for j in range(3, 9):
            a0, a1, a2 = Jd[0, j], Jd[1, j], Jd[2, j]
            out[3, j] -= a1 * vz - a2 * vy
            out[4, j] -= a2 * vx - a0 * vz
            out[5, j] -= a0 * vy - a1 * vx
        # gravity g_M = (0, -gamma(phi, h), 0)
        g_lat, g_h = _gravity_derivs(lat, h)
        out[4, 6] -= g_lat
        out[4, 7] -= g_h
    # position
    out[6, 3] = 1.0 / r_m
    out[6, 7] = -vx / (r_m * r_m)
    out[6, 6] = -vx * dr_m / (r_m * r_m)
    out[7, 4] = 1.0
    out[8, 5] = 1.0 / (r_n * c)
    out[8, 6] = vz * s / (r_n * c * c) - vz * dr_n / (r_n * r_n * c)
    out[8, 7] = -vz / (r_n * r_n * c)


@njit(cache=True)
def nav_F_ned_kernel(lat, h, vn, ve, vd, fn, fe, fd, out):
    """Fill ``out`` (9x9) with F of the NED state ``[dp_n, dv_n, dtheta_n]`` (see module doc)."""
    Fp = np.empty((9, 9))
    # NUE vectors: (N, U, E) = (N, -D, E)
    paper_F_kernel(lat, h, vn, -vd, ve, fn, -fd, fe, 0.0, False, Fp)
    R_M, R_N, dr_m, dr_n = _radii_and_derivs(lat)
    r_m = R_M + h
    r_n = R_N + h
    c = math.cos(lat)
    # x_M = T x_ned; T is a signed permutation with scalings -> build it explicitly
    T = np.zeros((9, 9))
    Ti = np.zeros((9, 9))
    # e_r = -R_NUE_NED dtheta: chi = -th_N, alpha = +th_D, beta = -th_E
    T[0, 6] = -1.0
    T[1, 8] = 1.0
    T[2, 7] = -1.0
    # dV_M = R_NUE_NED dv: (dvN, -dvD, dvE)
    T[3, 3] = 1.0
    T[4, 5] = -1.0
    T[5, 4] = 1.0
    # (dphi, dh, dlambda) = (dpN / r_m, -dpD, dpE / (r_n cos))
    T[6, 0] = 1.0 / r_m
    T[7, 2] = -1.0
    T[8, 1] = 1.0 / (r_n * c)
    Ti[6, 0] = -1.0
    Ti[8, 1] = 1.0
    Ti[7, 2] = -1.0
    Ti[3, 3] = 1.0
    Ti[5, 4] = -1.0
    Ti[4, 5] = 1.0
    Ti[0, 6] = r_m
    Ti[2, 7] = -1.0
    Ti[1, 8] = r_n * c
    M = Ti @ Fp @ T
    for i in range(9):  # element copy: a slice assignment compiles numba's shape-error text
        for j in range(9):
            out[i, j] = M[i, j]
    # + d(T^-1)/dt T on the position block
    lat_dot = vn / r_m
    h_dot = -vd
    out[0, 0] += (dr_m * lat_dot + h_dot) / r_m
    out[1, 1] += (dr_n * lat_dot + h_dot) / r_n - math.tan(lat) * lat_dot


@njit(cache=True)
def instrument_kernel(R, w, f, out):
    """Fill ``out`` (9x18): d(x_nav_ned)/dt per unit of each of the 18 instrument parameters
    (layout of :mod:`slamnav.ins._kernels`) at attitude ``R`` (R_nb), corrected rate ``w`` and
    specific force ``f`` (body FRD). Gyro errors drive dtheta (rows 6..8), accelerometer errors
    dv (rows 3..5)."""
    for i in range(9):
        for j in range(18):
            out[i, j] = 0.0
    for a in range(3):
        for i in range(3):
            out[6 + i, a] = R[i, a]
            out[6 + i, 3 + a] = R[i, a] * w[a]
            out[6 + i, 15 + a] = R[i, a] * f[a] / G0_STD
            out[3 + i, 6 + a] = R[i, a]
            out[3 + i, 9 + a] = R[i, a] * f[a]
    for i in range(3):
        out[3 + i, 12] = R[i, 2] * f[0]
        out[3 + i, 13] = -R[i, 2] * f[1]
        out[3 + i, 14] = R[i, 1] * f[0]


def paper_nav_F(lat: float, h: float, v_nue, f_nue, *, exact: bool = True,
                r: float | None = None) -> np.ndarray:
    """The paper's 9x9 F in its state order (``PAPER_NAV_STATES``), NUE inputs (m/s, m/s^2).

    ``exact=True`` with ``r`` (default ``A + h``) is the printed spherical model (dlambda slip
    corrected); ``exact=False`` the WGS-84 extension the filter uses."""
    out = np.empty((9, 9))
    v = np.asarray(v_nue, float)
    f = np.asarray(f_nue, float)
    rr = float(A + h if r is None else r)
    paper_F_kernel(float(lat), float(h), v[0], v[1], v[2], f[0], f[1], f[2], rr, bool(exact), out)
    return out


def nav_F_ned(lat: float, h: float, v_n, f_n) -> np.ndarray:
    """9x9 continuous-time F of ``[dp_n, dv_n, dtheta_n]`` (NED; project attitude convention)."""
    out = np.empty((9, 9))
    v = np.asarray(v_n, float)
    f = np.asarray(f_n, float)
    nav_F_ned_kernel(float(lat), float(h), v[0], v[1], v[2], f[0], f[1], f[2], out)
    return out


def instrument_coupling(R_nb, omega_b, f_b) -> np.ndarray:
    """9x18 coupling of the instrument parameters into the NED navigation error rates."""
    out = np.empty((9, 18))
    instrument_kernel(np.ascontiguousarray(R_nb, float), np.asarray(omega_b, float),
                      np.asarray(f_b, float), out)
    return out


def paper_state_map(lat: float, h: float) -> np.ndarray:
    """``T`` with ``x_paper = T @ x_ned`` (9x9) at latitude ``lat`` and height ``h``."""
    r_m, r_n, _, _ = _radii_and_derivs(float(lat))
    T = np.zeros((9, 9))
    T[0, 6], T[1, 8], T[2, 7] = -1.0, 1.0, -1.0
    T[3, 3], T[4, 5], T[5, 4] = 1.0, -1.0, 1.0
    T[6, 0] = 1.0 / (r_m + h)
    T[7, 2] = -1.0
    T[8, 1] = 1.0 / ((r_n + h) * math.cos(lat))
    return T
