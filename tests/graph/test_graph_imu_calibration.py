"""Opt-in estimation of the IMU scale factors / misalignments
(``graph.estimate_imu_scale_misalignment``, slamnav/graph/imu_calibration.py)."""

import dataclasses

import gtsam
import numpy as np
import pytest

from graph_simkit import pos_error_m, simulate
from slamnav.config import default_config
from slamnav.errors import ConfigError
from slamnav.graph import imu_calibration as ic
from slamnav.config.graph import GraphConfig
from slamnav.graph.estimator import make_estimator
from slamnav.graph.keys import B
from slamnav.imu_presets import preset
from slamnav.progress import Progress


def _cfg(**graph):
    c = default_config()
    return dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph))


def test_input_matrix_reproduces_the_matrix_products():
    rng = np.random.default_rng(0)
    Kg, Ka = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    w, f = rng.normal(size=3), rng.normal(size=3)
    kappa = np.r_[Kg.ravel(), Ka.ravel()]
    U = ic.input_matrix(f, w)
    assert U @ kappa == pytest.approx(np.r_[Ka @ f, Kg @ w])  # gtsam order: accel, gyro
    g, a = ic.kappa_to_matrices(kappa)
    assert np.array_equal(g, Kg) and np.array_equal(a, Ka)
    s = ic.kappa_sigmas(1e-4, 2e-4, 3e-4, 4e-4)
    assert s.reshape(2, 3, 3)[0] == pytest.approx(np.where(np.eye(3, dtype=bool), 1e-4, 2e-4))
    assert s.reshape(2, 3, 3)[1] == pytest.approx(np.where(np.eye(3, dtype=bool), 3e-4, 4e-4))


def test_bias_step_factor_error_and_derivative():
    """0.5 |(B(k) - B(k-1) - (U_k - U_{k-1}) kappa_j) / sigma|^2 at arbitrary values, and its
    gradient by central differences against the linearised factor's."""
    rng = np.random.default_rng(1)
    U_prev = ic.input_matrix(rng.normal(size=3) * 3, rng.normal(size=3) * 0.3)
    U_k = ic.input_matrix(rng.normal(size=3) * 3, rng.normal(size=3) * 0.3)
    sig = rng.uniform(0.5, 2.0, 6) * 1e-3
    fac = ic.bias_step_factor(4, U_prev, U_k, 2, sig, ic.zero_point(5, 3))
    x = rng.normal(size=30) * 1e-3  # B(3), B(4), kappa_2

    def values(x):
        v = gtsam.Values()
        v.insert(B(3), gtsam.imuBias.ConstantBias(x[:3], x[3:6]))
        v.insert(B(4), gtsam.imuBias.ConstantBias(x[6:9], x[9:12]))
        v.insert(ic.KAPPA(2), x[12:30])
        return v

    r = (x[6:12] - x[:6] - (U_k - U_prev) @ x[12:]) / sig
    assert fac.error(values(x)) == pytest.approx(0.5 * r @ r, rel=1e-9)

    def err(x):
        return fac.error(values(x))

    h = 1e-7
    num = np.array([(err(x + h * e) - err(x - h * e)) / (2 * h) for e in np.eye(x.size)])
    A, rhs = fac.linearize(values(x)).jacobian()
    offs = {B(3): 0, B(4): 6, ic.KAPPA(2): 12}
    dims = {B(3): 6, B(4): 6, ic.KAPPA(2): 18}
    cols = np.concatenate([np.arange(offs[k], offs[k] + dims[k]) for k in fac.keys()])
    ana = np.zeros(x.size)
    ana[cols] = A.T @ (-rhs)  # gradient of 0.5 |A dx - rhs|^2 at dx = 0
    assert num == pytest.approx(ana, rel=1e-5, abs=1e-6 * np.max(np.abs(ana)))


def test_start_bias_prior_error():
    """0.5 |(B(0) - U_0 kappa_0) / sigma|^2: the start-up prior is on the slow bias C(0)."""
    rng = np.random.default_rng(3)
    U0 = ic.input_matrix(np.array([0.1, -0.2, -9.8]), np.array([1e-3, 0.0, 2e-3]))
    sig = np.r_[np.full(3, 0.05), np.full(3, 1e-4)]
    fac = ic.start_bias_prior(U0, sig, ic.zero_point(1, 1))
    b, kap = rng.normal(size=6) * 1e-3, rng.normal(size=18) * 1e-3
    v = gtsam.Values()
    v.insert(B(0), gtsam.imuBias.ConstantBias(b[:3], b[3:]))
    v.insert(ic.KAPPA(0), kap)
    r = (b - U0 @ kap) / sig
    assert fac.error(v) == pytest.approx(0.5 * r @ r, rel=1e-9)


_MIS_MRAD = {"unmodelled_gyro_misalign_mrad": 1.0, "unmodelled_accel_misalign_mrad": 0.5}


def _log_with_scale_errors(rng, duration=60.0):
    """graph_simkit flight (with noise) whose gyro and accelerometer carry scale factors and
    misalignments drawn from the prior the estimator is given."""
    noise = dataclasses.replace(preset("tactical"), gyro_scale_sigma=3e-3, accel_scale_sigma=1e-3)
    log = simulate(duration=duration, noise=noise, add_noise=True, rng=rng)
    sig = ic.kappa_sigmas(3e-3, 1e-3, 1e-3, 0.5e-3)
    kappa = rng.normal(0.0, sig)
    Kg, Ka = ic.kappa_to_matrices(kappa)
    imu = log.imu
    log = log.replace(imu=dataclasses.replace(imu, gyro=imu.gyro + imu.gyro @ Kg.T,
                                              accel=imu.accel + imu.accel @ Ka.T))
    return log, kappa


def test_estimated_scale_misalignment_is_consistent():
    """Solve the problem's graph directly: the estimated 18-vector against the drawn truth is
    inside its chi-square bound (posterior covariance from gtsam's marginals), over several
    flights, and the yaw-rate scale is learnt (posterior sigma well below the prior's)."""
    from slamnav.graph import problem as pr
    from scipy.stats import chi2
    cfg = _cfg(estimate_imu_scale_misalignment=True, **_MIS_MRAD).graph
    nees = []
    for seed in range(3):
        log, kappa = _log_with_scale_errors(np.random.default_rng(10 + seed), duration=40.0)
        p = pr.build_problem(log, cfg)
        g = gtsam.NonlinearFactorGraph()
        for fs in p.factors:
            for f in fs:
                g.add(f)
        v = gtsam.LevenbergMarquardtOptimizer(g, p.initial_values()).optimize()
        P = gtsam.Marginals(g, v).marginalCovariance(ic.KAPPA(0))
        d = v.atVector(ic.KAPPA(0)) - kappa
        nees.append(float(d @ np.linalg.solve(P, d)))
        assert np.sqrt(P[8, 8]) < 0.8 * 3e-3  # K_g[2, 2]: the flight turns about body z
    assert np.mean(nees) < chi2.ppf(0.999, 18 * 3) / 3
    assert np.mean(nees) > chi2.ppf(0.001, 18 * 3) / 3


@pytest.fixture(scope="module")
def calibrated_runs():
    log, _ = _log_with_scale_errors(np.random.default_rng(6), duration=30.0)
    cfg = _cfg(estimate_imu_scale_misalignment=True, **_MIS_MRAD)
    return log, cfg, make_estimator("batch").run(log, cfg, Progress())


def test_isam2_smoothed_matches_batch(calibrated_runs):
    log, cfg, rb = calibrated_runs
    ri = make_estimator("isam2").run(log, cfg, Progress())
    assert rb.diagnostics.counters["solver_fallbacks"] == 0
    d = np.linalg.norm(pos_error_m(ri.extra_trajectories["smoothed"], rb.trajectory), axis=1)
    assert np.max(d) < 0.01
    e = np.linalg.norm(pos_error_m(rb.trajectory, log.truth), axis=1)
    assert np.sqrt(np.mean(e**2)) < 0.05  # cm-level GNSS of the tiny simulator


def test_fixed_lag_estimates_it_across_segments(calibrated_runs):
    """The default 5 s lag is shorter than one 10 s segment of the chained scale/misalignment
    vector: each segment's vector is kept while keyframes use it and marginalised after (a
    variable marginalised while still in use is a gtsam error). The lag-smoothed trajectory
    keeps the batch solution's accuracy, with a lag longer than the flight too, and with
    ``fixed_lag_kind = "batch"``."""
    log, cfg, rb = calibrated_runs
    rms_b = np.sqrt(np.mean(np.sum(pos_error_m(rb.trajectory, log.truth) ** 2, axis=1)))
    for lag, kind in ((5.0, "incremental"), (60.0, "incremental"), (5.0, "batch")):
        c = dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, fixed_lag_s=lag,
                                                               fixed_lag_kind=kind))
        rf = make_estimator("fixed-lag").run(log, c, Progress())
        rms = np.sqrt(np.mean(np.sum(pos_error_m(rf.trajectory, log.truth) ** 2, axis=1)))
        assert rms < 1.5 * rms_b + 0.01, (lag, kind, rms, rms_b)
        # the window's marginals (gtsam's Python BatchFixedLagSmoother has no query of its own)
        sig = rf.extra_trajectories["causal"].pos_sigma_n
        assert np.all(np.isfinite(sig)) and np.all(sig > 0)


def test_config_excludes_widening_and_estimation_together():
    with pytest.raises(ConfigError):
        GraphConfig(unmodelled_imu_errors=True, estimate_imu_scale_misalignment=True)
