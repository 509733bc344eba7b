"""State layouts, measurement Jacobians (central differences), the compiled time update, RTS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from ekf_simkit import layout_of
from slamnav import frames, geo
from slamnav.ekf import _propagate
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.feedback import apply_correction
from slamnav.ekf.measurements import gnss_position, gnss_velocity, joseph_update
from slamnav.ekf.rts import rts_backward
from slamnav.errors import ConfigError
from slamnav.imu_presets import preset
from slamnav.ins import _kernels
from slamnav.ins.error_model import instrument_coupling, nav_F_ned

NO_CONSIDER = np.zeros(0, dtype=np.int64)  # kernels called on the estimated states only


@pytest.mark.parametrize("states,n,n_noise", [("paper25", 25, 21), ("paper25a", 25, 21),
                                              ("ins15", 15, 12), ("kfgins21", 21, 18),
                                              ("gyro_bias+accel_bias+accel_scale", 18, 15)])
def test_layout_sizes(states, n, n_noise):
    lay = layout_of(EkfConfig(states=states), preset("tactical"))
    assert lay.n == n and lay.n_noise == n_noise
    assert lay.par_index.size == n - 9 and len(set(lay.par_index.tolist())) == n - 9


def test_layout_rejects_unknown_and_overlapping_blocks():
    with pytest.raises(ConfigError):
        EkfConfig(states="bogus")
    with pytest.raises(ConfigError):
        layout_of(EkfConfig(states="gyro_bias+nope"), preset("tactical"))
    with pytest.raises(ConfigError):
        layout_of(EkfConfig(states="gyro_scale+gyro_scale_vertical"), preset("tactical"))


def _state():
    lla = np.array([math.radians(47.0), 0.2, 800.0])
    v = np.array([40.0, -20.0, 2.0])
    R = frames.euler_to_dcm(np.radians([10.0, 5.0, 200.0]))
    return lla, v, R


DT_EXT = 0.004  #: the fix 4 ms after the IMU sample: the antenna extrapolated by the velocity


def test_gnss_jacobians_numerical():
    """H against central differences: the "true" state is the nominal corrected by dx
    (closed-loop feedback), its gyro rate the measured one corrected by the updated
    instrument parameters; z(nominal) - z(true) = H dx. The fix falls between IMU samples, so
    the position rows depend on the velocity too (``dt_ext``)."""
    lay = layout_of(EkfConfig(), preset("tactical"))
    lla, v, R = _state()
    arm = np.array([0.8, -0.3, -0.5])
    dt = 0.005
    w_meas = np.array([0.05, -0.1, 0.2])
    f_meas = np.array([1.0, 0.5, -9.5])
    fix = geo.ned_offset_to_lla(lla, [3.0, -2.0, 1.0])
    vfix = v + np.array([0.1, 0.2, -0.1])

    def z_of(dx):
        nav = np.concatenate([lla, v, frames.dcm_to_quat(R)])
        par = np.zeros(18)
        apply_correction(nav, par, dx, lay.par_index)
        c = np.empty(6)
        _kernels.correct_increment(w_meas * dt, f_meas * dt, dt, par, c)
        R2 = frames.quat_to_dcm(nav[6:10])
        zp = gnss_position(nav[0:3], nav[3:6], R2, arm, fix, np.ones(3), DT_EXT, lay.n)[0]
        zv = gnss_velocity(nav[3:6], R2, c[0:3] / dt, arm, vfix, np.ones(3), lay)[0]
        return np.r_[zp, zv]

    _, Hp, _ = gnss_position(lla, v, R, arm, fix, np.ones(3), DT_EXT, lay.n)
    _, Hv, _ = gnss_velocity(v, R, w_meas, arm, vfix, np.ones(3), lay, omega_ib_b=w_meas, f_b=f_meas)
    H = np.vstack([Hp, Hv])
    steps = np.r_[np.full(3, 0.1), np.full(3, 0.01), np.full(3, 1e-4), np.full(lay.n - 9, 1e-5)]
    for j in range(lay.n):
        d = np.zeros(lay.n)
        d[j] = steps[j]
        num = (z_of(-d) - z_of(d)) / (2 * steps[j])
        np.testing.assert_allclose(H[:, j], num, rtol=1e-4, atol=1e-6, err_msg=f"state {j}")


def test_propagation_kernel_matches_matrix_exponential():
    """One covariance block of the compiled kernel (constant rates over 0.1 s) against
    Phi = expm(F T) with F from the error model's reference functions."""
    cfg = EkfConfig(states="paper25")
    lay = layout_of(cfg, preset("tactical"))
    lla, v, R = np.array([0.9, 0.1, 500.0]), np.array([50.0, 10.0, -1.0]), frames.euler_to_dcm([0.1, 0.05, 1.0])
    w = np.array([0.01, 0.02, 0.1])
    f = R.T @ (-geo.gravity_n(lla[0], lla[2])) + np.array([0.5, 1.0, -0.5])
    N = 20
    dt = np.full(N + 1, 0.005)
    dt[0] = 0.0
    dth = np.tile(w * 0.005, (N + 1, 1))
    dvel = np.tile(f * 0.005, (N + 1, 1))
    nav = np.concatenate([lla, v, frames.dcm_to_quat(R)])
    P0 = np.diag(np.r_[np.full(9, 1.0), lay.sigma0[9:] ** 2])
    P = P0.copy()
    Phi_seg = np.eye(lay.n)
    out_nav = np.zeros((N + 1, 10))
    out_sig = np.zeros((N + 1, 9))
    n = _propagate.propagate(nav, np.zeros(18), P, Phi_seg, np.zeros(6), dth, dvel, dt, 1, N + 1,
                             N, 1.0, lay.par_index, lay.decay, lay.qc, np.arange(9), out_nav,
                             out_sig, np.zeros(6), np.zeros(9), np.zeros((3, 3)), np.zeros((3, 3)),
                             np.zeros(3), np.zeros((3, 3)), 12.0, NO_CONSIDER)
    assert n == 1
    mid = out_nav[N // 2]
    Rm = frames.quat_to_dcm(mid[6:10])
    F = np.zeros((lay.n, lay.n))
    F[:9, :9] = nav_F_ned(mid[0], mid[2], mid[3:6], Rm @ f)
    C = instrument_coupling(Rm, w, f)
    F[:9, 9:] = C[:, lay.par_index]
    F[9:, 9:] -= np.diag(lay.decay[9:])
    Phi_ref = expm(F * 0.1)
    np.testing.assert_allclose(Phi_seg, Phi_ref, rtol=2e-2, atol=2e-6)
    # P = Phi P0 Phi^T + Qd, symmetric and positive definite
    assert np.allclose(P, P.T) and np.all(np.linalg.eigvalsh(P) > 0)
    # process noise against Van Loan's exact integral of e^{Fs} Qc e^{F's} over the block
    nn = lay.n
    M = np.zeros((2 * nn, 2 * nn))
    M[:nn, :nn] = -F
    M[:nn, nn:] = np.diag(lay.qc)
    M[nn:, nn:] = F.T
    EM = expm(M * 0.1)
    Qd_ref = EM[nn:, nn:].T @ EM[:nn, nn:]
    Qd = P - Phi_seg @ P0 @ Phi_seg.T
    scale = np.sqrt(np.outer(np.diag(Qd_ref), np.diag(Qd_ref))) + 1e-30
    assert np.all(np.abs(Qd - Qd_ref) <= 0.02 * scale + 1e-18)


def test_joseph_update_matches_information_form(rng):
    A = rng.normal(size=(6, 6))
    P = A @ A.T + np.eye(6)
    H = rng.normal(size=(3, 6))
    Rm = np.diag([0.5, 1.0, 2.0])
    z = rng.normal(size=3)
    dx, Pn, nis, S = joseph_update(P, H, Rm, z)
    Pi = np.linalg.inv(np.linalg.inv(P) + H.T @ np.linalg.inv(Rm) @ H)
    np.testing.assert_allclose(Pn, Pi, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(dx, Pi @ H.T @ np.linalg.inv(Rm) @ z, rtol=1e-9, atol=1e-12)
    assert nis == pytest.approx(z @ np.linalg.solve(H @ P @ H.T + Rm, z))


def test_rts_closed_loop_equals_batch_least_squares(rng):
    """A linear 2-state (position, velocity) system run as a closed-loop error-state filter
    (nominal corrected and error reset at every update): the RTS pass over the stored epochs
    must give the batch (information-form) smoother's answer."""
    E, dt = 30, 1.0
    Phi = np.array([[1.0, dt], [0.0, 1.0]])
    Q = np.diag([0.01, 0.02])
    Rm = np.array([[0.5]])
    H = np.array([[1.0, 0.0]])
    x_true = np.zeros((E, 2))
    x_true[0] = [0.0, 1.0]
    for k in range(1, E):
        x_true[k] = Phi @ x_true[k - 1] + rng.multivariate_normal(np.zeros(2), Q)
    y = x_true[:, 0] + rng.normal(scale=math.sqrt(0.5), size=E)
    m0, P0 = np.array([0.5, 0.5]), np.diag([4.0, 1.0])
    # closed-loop forward pass
    X = m0.copy()
    P = P0.copy()
    Pm_all, Pp_all, Phi_all, dx_all, Xp = [], [], [], [], []
    for k in range(E):
        if k > 0:
            X = Phi @ X
            P = Phi @ P @ Phi.T + Q
        Pm_all.append(P.copy())
        Phi_all.append(Phi if k else np.eye(2))
        z = np.array([X[0] - y[k]])  # predicted minus measured
        dx, P, _, _ = joseph_update(P, H, Rm, z)
        X = X - dx
        dx_all.append(dx)
        Pp_all.append(P.copy())
        Xp.append(X.copy())
    e_s, _, P_s = rts_backward(np.array(Pp_all), np.array(Pm_all), np.array(Phi_all), np.array(dx_all))
    x_s = np.array(Xp) - e_s
    # batch: minimise prior + dynamics + measurement terms over all states jointly
    n = 2 * E
    Hb, Wb, rb = [], [], []
    row = np.zeros((2, n))
    row[:, 0:2] = np.eye(2)
    Hb.append(row)
    Wb.append(np.linalg.inv(P0))
    rb.append(m0)
    for k in range(1, E):
        row = np.zeros((2, n))
        row[:, 2 * k:2 * k + 2] = np.eye(2)
        row[:, 2 * k - 2:2 * k] = -Phi
        Hb.append(row)
        Wb.append(np.linalg.inv(Q))
        rb.append(np.zeros(2))
    for k in range(E):
        row = np.zeros((1, n))
        row[0, 2 * k] = 1.0
        Hb.append(row)
        Wb.append(np.linalg.inv(Rm))
        rb.append(np.array([y[k]]))
    from scipy.linalg import block_diag
    Hm = np.vstack(Hb)
    W = block_diag(*Wb)
    r = np.concatenate(rb)
    info = Hm.T @ W @ Hm
    xb = np.linalg.solve(info, Hm.T @ W @ r).reshape(E, 2)
    Pb = np.linalg.inv(info)
    np.testing.assert_allclose(x_s, xb, rtol=1e-7, atol=1e-8)
    for k in range(E):
        np.testing.assert_allclose(P_s[k], Pb[2 * k:2 * k + 2, 2 * k:2 * k + 2], rtol=1e-7, atol=1e-10)


def test_compiled_update_matches_reference_models(rng):
    """The compiled z/H/R and Joseph update agree with the readable reference functions."""
    from slamnav.ekf import _update
    lay = layout_of(EkfConfig(), preset("tactical"))
    lla, v, R = _state()
    nav = np.concatenate([lla, v, frames.dcm_to_quat(R)])
    arm = np.array([0.8, -0.3, -0.5])
    w_ib = np.array([0.05, -0.1, 0.2])
    f_b = np.array([1.0, 0.5, -9.5])
    fix = geo.ned_offset_to_lla(lla, [3.0, -2.0, 1.0])
    vfix = v + np.array([0.1, 0.2, -0.1])
    psig, vsig = np.array([1.0, 1.5, 2.0]), np.array([0.1, 0.1, 0.2])
    z, H, Rd = _update.gnss_zhr(nav, fix, vfix, psig, vsig, True, arm, w_ib, f_b, 0.003,
                                lay.par_index, lay.n, NO_CONSIDER)
    w_in = geo.earth_rate_n(lla[0]) + geo.transport_rate_n(lla[0], lla[2], v)
    zp, Hp, Rp = gnss_position(lla, v, R, arm, fix, psig, 0.003, lay.n)
    zv, Hv, Rv = gnss_velocity(v, R, w_ib - R.T @ w_in, arm, vfix, vsig, lay, omega_ib_b=w_ib, f_b=f_b)
    np.testing.assert_allclose(z, np.r_[zp, zv], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(H, np.vstack([Hp, Hv]), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Rd, np.r_[np.diag(Rp), np.diag(Rv)])
    A = rng.normal(size=(lay.n, lay.n)) * 0.1
    P = A @ A.T + np.diag(np.r_[np.ones(9), lay.sigma0[9:] ** 2])
    dx_ref, P_ref, nis_ref, _ = joseph_update(P, H, np.diag(Rd), z)
    P1, par, nav1, dxo, zo = P.copy(), np.zeros(18), nav.copy(), np.zeros(lay.n), np.zeros(6)
    nis, ok = _update.gnss_update(nav1, par, P1, fix, vfix, psig, vsig, True, arm, w_ib, f_b, 0.003,
                                  lay.par_index, -1.0, dxo, zo, NO_CONSIDER)
    assert ok and nis == pytest.approx(nis_ref, rel=1e-9)
    np.testing.assert_allclose(P1, P_ref, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(dxo, dx_ref, rtol=1e-8, atol=1e-14)
    nav2, par2 = nav.copy(), np.zeros(18)
    apply_correction(nav2, par2, dx_ref, lay.par_index)
    np.testing.assert_allclose(nav1, nav2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(par, par2, rtol=1e-9, atol=1e-15)
    # the gate: a threshold below the NIS rejects and leaves everything untouched
    P3, nav3 = P.copy(), nav.copy()
    nis3, ok3 = _update.gnss_update(nav3, np.zeros(18), P3, fix, vfix, psig, vsig, True, arm, w_ib,
                                    f_b, 0.003, lay.par_index, 0.5 * nis_ref, np.zeros(lay.n), zo,
                                    NO_CONSIDER)
    assert not ok3 and np.array_equal(P3, P) and np.array_equal(nav3, nav)
