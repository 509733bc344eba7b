"""Schmidt-Kalman consider states: the update leaves the consider block alone, equals a plain
KF without consider coupling, and is consistent (Monte Carlo NEES) on a linear system with a
hidden constant where the plain filter is not; the consider columns of F (through the
mechanization) and of H by central differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from ekf_simkit import layout_of
from slamnav import frames, geo
from slamnav.ekf import _propagate, _update
from slamnav.config.ekf import EkfConfig
from slamnav.imu_presets import preset
from slamnav.ins import _kernels
from slamnav.types import G0_STD

NO_CONSIDER = np.zeros(0, dtype=np.int64)
ALL_KINDS = "gyro_misalign+gyro_gdep+accel_misalign"


def _nav():
    lla = np.array([math.radians(47.0), 0.2, 800.0])
    v = np.array([40.0, -20.0, 2.0])
    R = frames.euler_to_dcm(np.radians([10.0, 5.0, 200.0]))
    return np.concatenate([lla, v, frames.dcm_to_quat(R)])


def _fix(nav, rng):
    fix = geo.ned_offset_to_lla(nav[0:3], rng.normal(0, 2.0, 3))
    return fix, nav[3:6] + rng.normal(0, 0.1, 3)


def _spd(rng, n, diag):
    A = rng.normal(size=(n, n)) * 0.1
    return A @ A.T * np.sqrt(np.outer(diag, diag)) + np.diag(diag)


def test_update_leaves_consider_block_and_feeds_back_only_estimates(rng):
    lay = layout_of(EkfConfig(consider_states=ALL_KINDS), preset("tactical"))
    n, N = lay.n, lay.n_total
    nav = _nav()
    P = _spd(rng, N, np.r_[np.ones(9), lay.sigma0[9:] ** 2, lay.consider_sigma0 ** 2])
    fix, vfix = _fix(nav, rng)
    P1, par, dx, zo = P.copy(), np.zeros(18), np.zeros(N), np.zeros(6)
    nis, ok = _update.gnss_update(nav.copy(), par, P1, fix, vfix, np.ones(3), np.full(3, 0.1),
                                  True, np.array([0.8, -0.3, -0.5]), np.array([0.05, -0.1, 0.2]),
                                  np.array([1.0, 0.5, -9.5]), 0.0, lay.par_index, -1.0, dx, zo,
                                  lay.consider_code)
    assert ok and nis > 0
    np.testing.assert_array_equal(P1[n:, n:], P[n:, n:])
    assert np.all(dx[n:] == 0.0) and np.any(dx[:n] != 0.0)
    assert not np.allclose(P1[:n, n:], P[:n, n:])  # the cross block is updated
    assert np.all(np.linalg.eigvalsh(P1) > 0)
    # the estimated block shrinks (in the Loewner order) as with an optimal gain
    assert np.all(np.linalg.eigvalsh(P[:n, :n] - P1[:n, :n]) > -1e-12)


def test_no_consider_coupling_equals_plain_filter(rng):
    """Consider states uncorrelated with the estimated ones and without H columns (zero lever
    arm): the estimate and its covariance equal those of the filter without them."""
    lay = layout_of(EkfConfig(consider_states=ALL_KINDS), preset("tactical"))
    n, N = lay.n, lay.n_total
    nav = _nav()
    Pxx = _spd(rng, n, np.r_[np.ones(9), lay.sigma0[9:] ** 2])
    P = np.zeros((N, N))
    P[:n, :n] = Pxx
    P[n:, n:] = np.diag(lay.consider_sigma0 ** 2)
    fix, vfix = _fix(nav, rng)
    args = (fix, vfix, np.ones(3), np.full(3, 0.1), True, np.zeros(3), np.array([0.05, -0.1, 0.2]),
            np.array([1.0, 0.5, -9.5]), 0.002, lay.par_index, -1.0)
    nav_s, par_s, dx_s = nav.copy(), np.zeros(18), np.zeros(N)
    nis_s, _ = _update.gnss_update(nav_s, par_s, P, *args, dx_s, np.zeros(6), lay.consider_code)
    nav_p, par_p, dx_p, Pp = nav.copy(), np.zeros(18), np.zeros(n), Pxx.copy()
    nis_p, _ = _update.gnss_update(nav_p, par_p, Pp, *args, dx_p, np.zeros(6), NO_CONSIDER)
    assert nis_s == pytest.approx(nis_p, rel=1e-12)
    np.testing.assert_allclose(dx_s[:n], dx_p, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(P[:n, :n], Pp, rtol=1e-10, atol=1e-18)
    assert np.all(P[:n, n:] == 0.0)
    np.testing.assert_allclose(nav_s, nav_p, rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(par_s, par_p)


def _linear_mc(rng, schmidt: bool, runs=300, steps=60):
    """x' = x + dt u(t) c + w, z = x + v with a hidden constant c ~ N(0, sc^2) and a known
    signal u; returns the (runs, steps) NEES of x after each update."""
    dt, q, r, sc = 1.0, 0.01, 0.25, 0.5
    u = np.sin(0.15 * np.arange(steps)) + 0.5
    out = np.empty((runs, steps))
    for m in range(runs):
        c = rng.normal(0, sc)
        x = rng.normal(0, 1.0)
        xh = 0.0
        P = np.diag([1.0, sc ** 2]) if schmidt else np.array([[1.0]])
        for k in range(steps):
            x = x + dt * u[k] * c + rng.normal(0, math.sqrt(q))
            z_meas = x + rng.normal(0, math.sqrt(r))
            if schmidt:
                F = np.array([[1.0, dt * u[k]], [0.0, 1.0]])
                P = F @ P @ F.T + np.diag([q, 0.0])
                H = np.array([[1.0, 0.0]])
            else:
                P = P + q
                H = np.array([[1.0]])
            z = np.array([xh - z_meas])  # predicted minus measured, as the filter's
            dx, _ = _update.schmidt_update(P, H, np.array([r]), z, 1)
            xh -= dx[0]
            out[m, k] = (xh - x) ** 2 / P[0, 0]
    return out


def test_schmidt_nees_consistent_where_plain_filter_is_not(rng):
    runs = 300
    lo, hi = chi2.ppf([0.025, 0.975], runs) / runs
    a_s = _linear_mc(rng, True, runs).mean(0)[10:]
    a_p = _linear_mc(rng, False, runs).mean(0)[10:]
    assert np.mean((a_s >= lo) & (a_s <= hi)) >= 0.9
    assert np.mean(a_p > hi) >= 0.9 and a_p.mean() > 3.0


def _errors(nav, nav_true):
    R, Rt = frames.quat_to_dcm(nav[6:10]), frames.quat_to_dcm(nav_true[6:10])
    return np.r_[geo.lla_diff_to_ned(nav[0:3], nav_true[0:3]), nav[3:6] - nav_true[3:6],
                 frames.attitude_error_n(R, Rt)]


@pytest.mark.parametrize("kinds", ["gyro_misalign", "gyro_gdep", "accel_misalign"])
def test_consider_columns_of_phi_match_mechanization_differences(kinds):
    """Phi's consider columns over 1 s of manoeuvre (20 covariance blocks) against central
    differences of the mechanization run on IMU data carrying +-eps of each parameter."""
    lay = layout_of(EkfConfig(consider_states=kinds), preset("tactical"))
    n, N = lay.n, lay.n_total
    nav0 = _nav()
    R0 = frames.quat_to_dcm(nav0[6:10])
    h, K = 0.005, 200
    w = np.array([0.08, -0.05, 0.12])
    f = R0.T @ (-geo.gravity_n(nav0[0], nav0[2])) + np.array([1.5, -2.0, -3.0])
    dt = np.full(K + 1, h)
    dt[0] = 0.0
    dth = np.tile(w * h, (K + 1, 1))
    dvel = np.tile(f * h, (K + 1, 1))
    nav = nav0.copy()
    P = np.eye(N)
    Phi = np.eye(N)
    _propagate.propagate(nav, np.zeros(18), P, Phi, np.zeros(6), dth, dvel, dt, 1, K + 1, 10, 1.0,
                         lay.par_index, lay.decay, lay.qc, np.arange(9), np.zeros((K + 1, 10)),
                         np.zeros((K + 1, 9)), np.zeros(6), np.zeros(9), np.zeros((3, 3)),
                         np.zeros((3, 3)), np.zeros(3), np.zeros((3, 3)), 60.0, lay.consider_code)
    true = np.zeros((K + 1, 10))
    _kernels.mechanize_run(nav0, np.zeros(18), dth[1:], dvel[1:], dt[1:], true[1:])
    eps = 1e-4
    for s, code in enumerate(lay.consider_code):
        typ, a, j = code // 9, (code // 3) % 3, code % 3
        runs = []
        for sgn in (1.0, -1.0):
            g2, a2 = dth.copy(), dvel.copy()
            if typ == 0:
                g2[:, a] += sgn * eps * w[j] * h
            elif typ == 1:
                g2[:, a] += sgn * eps * (f[j] + (G0_STD if j == 2 else 0.0)) / G0_STD * h
            else:
                a2[:, a] += sgn * eps * (f[j] + (G0_STD if j == 2 else 0.0)) * h
            out = np.zeros((K, 10))
            _kernels.mechanize_run(nav0, np.zeros(18), g2[1:], a2[1:], dt[1:], out)
            runs.append(_errors(out[-1], true[-1]))
        num = (runs[0] - runs[1]) / (2 * eps)
        col = Phi[:9, n + s]
        scale = np.abs(num).max()
        assert scale > 0
        np.testing.assert_allclose(col, num, rtol=0, atol=0.03 * scale, err_msg=f"code {code}")
    assert np.all(Phi[n:, :n] == 0.0)
    np.testing.assert_array_equal(Phi[n:, n:], np.eye(N - n))


def test_consider_columns_of_h_match_central_differences():
    """The lever-arm velocity's consider columns: z with the rate carrying +-eps of each
    parameter (predicted from the corrected rate = true + c s)."""
    lay = layout_of(EkfConfig(consider_states=ALL_KINDS), preset("tactical"))
    n, N = lay.n, lay.n_total
    nav = _nav()
    arm = np.array([0.8, -0.3, -0.5])
    w_ib = np.array([0.05, -0.1, 0.2])
    f_b = np.array([1.0, 0.5, -9.5])
    fix = geo.ned_offset_to_lla(nav[0:3], [3.0, -2.0, 1.0])
    vfix = nav[3:6] + 0.1
    args = (np.ones(3), np.ones(3), True, arm)
    _, H, _ = _update.gnss_zhr(nav, fix, vfix, *args, w_ib, f_b, 0.0, lay.par_index, N,
                               lay.consider_code)
    eps = 1e-5
    for s, code in enumerate(lay.consider_code):
        typ, a, j = code // 9, (code // 3) % 3, code % 3
        load = f_b[j] + (G0_STD if j == 2 else 0.0)
        sig = w_ib[j] if typ == 0 else (load / G0_STD if typ == 1 else load)
        d = np.zeros(3)
        d[a] = eps * sig
        dw, df = (d, 0.0 * d) if typ < 2 else (0.0 * d, d)  # typ 2: the accelerometer's
        zp = _update.gnss_zhr(nav, fix, vfix, *args, w_ib + dw, f_b + df, 0.0, lay.par_index, N,
                              lay.consider_code)[0]
        zm = _update.gnss_zhr(nav, fix, vfix, *args, w_ib - dw, f_b - df, 0.0, lay.par_index, N,
                              lay.consider_code)[0]
        num = (zp - zm) / (2 * eps)
        np.testing.assert_allclose(H[:, n + s], num, rtol=1e-6, atol=1e-12, err_msg=f"code {code}")
        if typ == 2:
            assert not H[:, n + s].any()
        else:
            assert np.abs(H[3:, n + s]).max() > 0
