"""The online GNSS gate: the predicted antenna's Jacobians against central differences, its
covariance against Monte Carlo, and the decision rule against the chi-square quantile."""

import gtsam
import numpy as np
import pytest
from scipy.stats import chi2

from slamnav import frames
from slamnav.config.graph import GraphConfig
from slamnav.imu_belief import graph_belief
from slamnav.graph.gnss_gate import (GnssGate, antenna_jacobians, gate_d2, predicted_antenna,
                                     predicted_cov)
from slamnav.graph.imu import bias_to_gtsam, make_params, preintegrate
from slamnav.imu_presets import preset

ARM = np.array([0.4, -0.2, -0.3])


def _pim(rng, omega_ie=np.zeros(3)):
    params = make_params(graph_belief(preset("consumer-mems"), GraphConfig()),
                         np.array([0.0, 0.0, 9.8]), omega_ie, 1e-3)
    n = 25
    accel = np.array([1.5, -0.5, -9.8]) + rng.normal(0, 0.3, (n, 3))
    gyro = np.array([0.1, -0.2, 0.5]) + rng.normal(0, 0.05, (n, 3))
    return preintegrate(params, bias_to_gtsam(np.zeros(3), np.zeros(3)), accel, gyro, np.full(n, 0.01))


def _state(rng):
    pose = gtsam.Pose3(gtsam.Rot3(frames.so3_exp(rng.normal(0, 0.7, 3))), rng.normal(0, 20, 3))
    return pose, rng.normal(0, 3, 3)


def test_antenna_jacobians_match_central_differences():
    rng = np.random.default_rng(5)
    pim, (pose, v) = _pim(rng), _state(rng)
    b = bias_to_gtsam(np.zeros(3), np.zeros(3))
    J_x, J_v = antenna_jacobians(pose, pim, ARM)
    h = 1e-6
    num_x = np.column_stack([
        (predicted_antenna(pose.retract(h * e), v, pim, b, ARM)
         - predicted_antenna(pose.retract(-h * e), v, pim, b, ARM)) / (2 * h) for e in np.eye(6)])
    num_v = np.column_stack([
        (predicted_antenna(pose, v + h * e, pim, b, ARM)
         - predicted_antenna(pose, v - h * e, pim, b, ARM)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(J_x, num_x, atol=1e-6)
    np.testing.assert_allclose(J_v, num_v, atol=1e-9)


def test_earth_rate_coriolis_is_negligible_in_the_jacobian():
    rng = np.random.default_rng(6)
    pim, (pose, v) = _pim(rng, np.array([5e-5, 0.0, -5e-5])), _state(rng)
    b = bias_to_gtsam(np.zeros(3), np.zeros(3))
    _, J_v = antenna_jacobians(pose, pim, ARM)
    h = 1e-4
    num_v = np.column_stack([
        (predicted_antenna(pose, v + h * e, pim, b, ARM)
         - predicted_antenna(pose, v - h * e, pim, b, ARM)) / (2 * h) for e in np.eye(3)])
    # 2 Omega dt^2 / 2 ~ 3e-6 of dt = 0.25 s
    np.testing.assert_allclose(J_v, num_v, atol=1e-5)


def test_predicted_covariance_bounds_monte_carlo_of_the_state_part():
    rng = np.random.default_rng(7)
    pim, (pose, v) = _pim(rng), _state(rng)
    b = bias_to_gtsam(np.zeros(3), np.zeros(3))
    A = rng.normal(size=(6, 6))
    cov_x = (A @ A.T + np.eye(6)) * 1e-4
    cov_v = np.diag([0.04, 0.01, 0.02])
    n = 4000
    dx = rng.multivariate_normal(np.zeros(6), cov_x, n)
    dv = rng.multivariate_normal(np.zeros(3), cov_v, n)
    p0 = predicted_antenna(pose, v, pim, b, ARM)
    mc = np.array([predicted_antenna(pose.retract(a), v + c, pim, b, ARM) - p0 for a, c in zip(dx, dv)])
    S_mc = np.cov(mc.T)
    Q_part = predicted_cov(pose, pim, ARM, np.zeros((6, 6)), np.zeros((3, 3)))
    S = predicted_cov(pose, pim, ARM, cov_x, cov_v) - Q_part
    # without cross-covariance the state part is exactly twice the Monte-Carlo covariance
    np.testing.assert_allclose(S, 2.0 * S_mc, atol=0.08 * np.abs(S).max())  # sampling: ~3 %
    assert np.all(np.linalg.eigvalsh(Q_part) > 0)


def test_gate_threshold_is_the_chi_square_quantile_and_readmits_after_a_lockout():
    assert gate_d2(0.9999) == pytest.approx(chi2.ppf(0.9999, 3))
    assert gate_d2(0.0) == np.inf
    gate = GnssGate(0.99, max_reject_s=1.0, t0=0.0)
    S = np.eye(3) * 0.01
    lim = np.sqrt(chi2.ppf(0.99, 3) * 0.01)
    assert gate.decide(0.25, np.array([0.99 * lim, 0, 0]), S).accept
    d = gate.decide(0.5, np.array([1.01 * lim, 0, 0]), S)
    assert not d.accept and d.d2 == pytest.approx(1.01 ** 2 * chi2.ppf(0.99, 3))
    assert not gate.decide(1.0, np.array([5.0, 0, 0]), S).accept
    forced = gate.decide(1.5, np.array([5.0, 0, 0]), S)  # 1.25 s since the last accepted fix
    assert forced.accept and forced.forced
    assert not gate.decide(1.75, np.array([5.0, 0, 0]), S).accept
