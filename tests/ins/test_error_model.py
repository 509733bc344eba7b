"""The paper's error model: term-by-term transcription and numerical linearisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slamnav import frames, geo
from slamnav.geo import OMEGA_E
from slamnav.ins.error_model import (instrument_coupling, nav_F_ned, paper_nav_F,
                                     paper_state_map)
from slamnav.ins.mechanization import nav_derivatives


def _paper_scalar_F(phi, r, V, n, g0):
    """The expanded scalar system of the paper (docs/ekf.md) written out term by term (state order
    chi, alpha, beta, dVx, dVy, dVz, dphi, dh, dlambda), with the dlambda slip corrected."""
    Vx, Vy, Vz = V
    nx, ny, nz = n
    W = OMEGA_E
    wx = W * math.cos(phi) + Vz / r
    wy = W * math.sin(phi) + Vz * math.tan(phi) / r
    wz = -Vx / r
    F = np.zeros((9, 9))
    CHI, ALPHA, BETA, DVX, DVY, DVZ, DPHI, DH, DLAM = range(9)
    # alpha' = wx beta - wz chi + tg(phi)/r dVz + (Vz/(r cos^2) + W cos) dphi - Vz/r^2 tg dr - eps_y
    F[ALPHA, BETA] += wx
    F[ALPHA, CHI] += -wz
    F[ALPHA, DVZ] += math.tan(phi) / r
    F[ALPHA, DPHI] += Vz / (r * math.cos(phi) ** 2) + W * math.cos(phi)
    F[ALPHA, DH] += -Vz / r**2 * math.tan(phi)
    # beta' = -wx alpha + wy chi - dVx/r + Vx/r^2 dr - eps_z
    F[BETA, ALPHA] += -wx
    F[BETA, CHI] += wy
    F[BETA, DVX] += -1.0 / r
    F[BETA, DH] += Vx / r**2
    # chi' = wz alpha - wy beta + dVz/r - W sin(phi) dphi - Vz/r^2 dr - eps_x
    F[CHI, ALPHA] += wz
    F[CHI, BETA] += -wy
    F[CHI, DVZ] += 1.0 / r
    F[CHI, DPHI] += -W * math.sin(phi)
    F[CHI, DH] += -Vz / r**2
    # dVx' = g0 beta ny - g0 alpha nz ; dVy' = g0 chi nz - g0 beta nx ; dVz' = g0 alpha nx - g0 chi ny
    F[DVX, BETA] += g0 * ny
    F[DVX, ALPHA] += -g0 * nz
    F[DVY, CHI] += g0 * nz
    F[DVY, BETA] += -g0 * nx
    F[DVZ, ALPHA] += g0 * nx
    F[DVZ, CHI] += -g0 * ny
    # dphi' = dVx/r - Vx/r^2 dr ; dh' = dVy
    F[DPHI, DVX] += 1.0 / r
    F[DPHI, DH] += -Vx / r**2
    F[DH, DVY] += 1.0
    # dlambda' = dVz/(r cos) + Vz sin(phi)/(r cos^2) dphi - Vz/(r^2 cos) dr   (sin: slip fixed)
    F[DLAM, DVZ] += 1.0 / (r * math.cos(phi))
    F[DLAM, DPHI] += Vz * math.sin(phi) / (r * math.cos(phi) ** 2)
    F[DLAM, DH] += -Vz / (r**2 * math.cos(phi))
    return F


STATES = [  # (lat_deg, h, v_ned, rpy_deg, omega_b (rad/s), f_b)
    (45.0, 300.0, (60.0, 20.0, -3.0), (2.0, 5.0, 18.0), (0.001, 0.002, 0.05), None),
    (78.0, 1000.0, (40.0, -70.0, 0.0), (0.0, 1.0, 300.0), (0.0, 0.0, 0.0), None),
    (-33.0, 9000.0, (240.0, 150.0, 10.0), (-5.0, 3.0, 120.0), (0.0, 0.0, 0.01), None),
    (52.0, 500.0, (30.0, 30.0, -8.0), (45.0, 10.0, 60.0), (0.3, -0.2, 0.25), (3.0, -2.0, -25.0)),
]


@pytest.mark.parametrize("lat_deg,h,v_ned,rpy,_w,_f", STATES)
def test_exact_form_matches_scalar_equations(lat_deg, h, v_ned, rpy, _w, _f):
    phi = math.radians(lat_deg)
    g0 = 9.80665
    r = geo.A + h
    V = frames.ned_to_nue(np.array(v_ned))
    n = np.array([0.3, 1.2, -0.4])  # specific force in g, NUE
    F = paper_nav_F(phi, h, V, n * g0, exact=True, r=r)
    F_ref = _paper_scalar_F(phi, r, V, n, g0)
    np.testing.assert_allclose(F, F_ref, rtol=1e-12, atol=1e-18)


def _perturbed(lla, v, R, e):
    r_m, r_n = geo.radii(lla[0])
    lla_p = lla + np.array([e[0] / (r_m + lla[2]), e[1] / ((r_n + lla[2]) * math.cos(lla[0])), -e[2]])
    return lla_p, v + e[3:6], frames.so3_exp(e[6:9]) @ R


def _error_rate(lla, v, R, e, w_b, f_b):
    """Time derivative of the NED error [dp_n, dv_n, dtheta_n] of a perturbed copy of the
    state integrated with the same IMU input (the continuous mechanization)."""
    lla_p, v_p, R_p = _perturbed(lla, v, R, e)
    ld_t, vd_t, Rd_t = nav_derivatives(lla, v, R, w_b, f_b)
    ld_p, vd_p, Rd_p = nav_derivatives(lla_p, v_p, R_p, w_b, f_b)
    dl = lla_p - lla
    dld = ld_p - ld_t

    def tmat(lat, h):
        r_m, r_n = geo.radii(lat)
        return np.array([r_m + h, (r_n + h) * math.cos(lat), -1.0])

    tau = 1e-3
    Td = (tmat(lla[0] + ld_t[0] * tau, lla[2] + ld_t[2] * tau)
          - tmat(lla[0] - ld_t[0] * tau, lla[2] - ld_t[2] * tau)) / (2 * tau)
    dp_dot = tmat(lla[0], lla[2]) * dld + Td * dl
    Ed = Rd_p @ R.T + R_p @ Rd_t.T
    S = 0.5 * (Ed - Ed.T)
    th_dot = np.array([S[2, 1], S[0, 2], S[1, 0]])
    return np.concatenate([dp_dot, vd_p - vd_t, th_dot])


@pytest.mark.parametrize("lat_deg,h,v_ned,rpy,w_b,f_b", STATES)
def test_full_F_matches_numerical_linearisation(lat_deg, h, v_ned, rpy, w_b, f_b):
    lla = np.array([math.radians(lat_deg), 0.4, h])
    v = np.array(v_ned, float)
    R = frames.euler_to_dcm(np.radians(rpy))
    w_b = np.array(w_b, float)
    if f_b is None:  # unaccelerated: specific force balances gravity
        f_b = R.T @ (-geo.gravity_n(lla[0], lla[2]))
    f_b = np.asarray(f_b, float)
    F = nav_F_ned(lla[0], lla[2], v, R @ f_b)
    steps = np.array([1.0, 1.0, 1.0, 1e-2, 1e-2, 1e-2, 1e-5, 1e-5, 1e-5])
    Fn = np.zeros((9, 9))
    for j in range(9):
        e = np.zeros(9)
        e[j] = steps[j]
        Fn[:, j] = (_error_rate(lla, v, R, e, w_b, f_b) - _error_rate(lla, v, R, -e, w_b, f_b)) / (2 * steps[j])
    scale = np.maximum(np.abs(Fn), 1e-9)
    err = np.abs(F - Fn)
    # relative 1e-4 on every entry that matters, absolute floor far below any physical term
    assert np.all((err <= 1e-4 * scale) | (err < 1e-10)), np.argwhere(~((err <= 1e-4 * scale) | (err < 1e-10)))
    # the vertical channel is unstable (2 g / R), and tilt couples to specific force
    assert F[5, 2] > 0  # d(dv_D)/d(dp_D) = 2 g / R: the unstable vertical channel
    assert abs(F[3, 7] - (R @ f_b)[2]) < 1e-9  # dv_N from a tilt about east: (th x f_n)_N = th_E f_D


def test_state_map_and_attitude_sign():
    """e_r = -R_NUE_NED dtheta_n: a computed attitude rotated by +x about north (project
    convention) is a paper error chi = -x (R_true = Exp(e_r) R_computed)."""
    lat, h = math.radians(40.0), 100.0
    T = paper_state_map(lat, h)
    dth = np.array([1e-3, 0.0, 0.0])
    x = np.zeros(9)
    x[6:9] = dth
    e = T @ x
    R_true = frames.euler_to_dcm(np.radians([3.0, 4.0, 50.0]))
    R_est = frames.so3_exp(dth) @ R_true
    R_nue_true = frames.R_NUE_NED @ R_true
    R_nue_est = frames.R_NUE_NED @ R_est
    e_from_def = frames.so3_log(R_nue_true @ R_nue_est.T)  # R_true = Exp(e) R_est in NUE
    np.testing.assert_allclose(e[0:3], e_from_def, atol=1e-9)
    # position: 1 m north is dphi = 1 / (R_M + h)
    x = np.zeros(9)
    x[0] = 1.0
    r_m, _ = geo.radii(lat)
    assert (T @ x)[6] == pytest.approx(1.0 / (r_m + h))


def test_instrument_coupling_numerical():
    """Gyro/accelerometer parameter columns against a finite difference of the corrected
    measurement model (measured - true) mapped to NED."""
    from slamnav.ins import _kernels
    R = frames.euler_to_dcm(np.radians([10.0, -5.0, 70.0]))
    w = np.array([0.1, -0.2, 0.3])
    f = np.array([1.0, 2.0, -9.0])
    dt = 0.01
    C = instrument_coupling(R, w, f)
    # a small parameter error dp in the *estimate* leaves the residual error -dp in the
    # corrected increments; the coupling maps residual (measured - true) errors -> +columns
    for j in range(18):
        par = np.zeros(18)
        par[j] = 1e-6
        out_p, out_m = np.empty(6), np.empty(6)
        _kernels.correct_increment(w * dt, f * dt, dt, par, out_p)
        _kernels.correct_increment(w * dt, f * dt, dt, -par, out_m)
        d = -(out_p - out_m) / (2e-6) / dt  # d(corrected)/d(par) with the residual sign
        np.testing.assert_allclose(C[6:9, j], R @ d[0:3], rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(C[3:6, j], R @ d[3:6], rtol=1e-5, atol=1e-9)
