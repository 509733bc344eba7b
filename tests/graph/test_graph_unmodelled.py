"""Opt-in bias random-walk widening for unmodelled scale factors / misalignments
(``graph.unmodelled_imu_errors``): the variance formulas against Monte Carlo, and the factor's
covariance against the formula on a log with a known rate step."""

import dataclasses

import numpy as np
import pytest

from graph_simkit import simulate
from slamnav.imu_belief import misalign_sigma
from slamnav.config import default_config
from slamnav.errors import ConfigError
from slamnav.graph import problem as pr
from slamnav.config.graph import GraphConfig
from slamnav.graph.imu import swept_variance, unmodelled_bias_var
from slamnav.imu_presets import preset


def _mc_var_of_change(u_from, u_to, s, m, n, rng):
    """Monte Carlo: variance of ((S + M) (u_to - u_from))_i over drawn S (diag), M (off-diag)."""
    K = np.zeros((n, 3, 3))
    K[:, range(3), range(3)] = rng.normal(0.0, s, (n, 3))
    off = ~np.eye(3, dtype=bool)
    K[:, off] = rng.normal(0.0, m, (n, 6))
    d = K @ (np.asarray(u_to) - np.asarray(u_from))
    return d.var(axis=0)


def test_swept_variance_counts_a_ramp_by_its_total_change():
    rng = np.random.default_rng(3)
    up = np.sort(rng.uniform(0.0, 2.0, 37))  # monotone ramp 0..~2, irregular steps
    down = np.linspace(up[-1], -0.5, 9)[1:]
    u = np.r_[0.0, up, up[-1], down][:, None]
    w = swept_variance(u)[:, 0]
    n_up = 1 + up.size
    assert w[0] == 0.0
    # the variance of c * (total change) for unit-variance c, run by run
    assert w[:n_up].sum() == pytest.approx(up[-1] ** 2, rel=1e-12)
    assert w[n_up] == 0.0  # no change
    assert w[n_up + 1:].sum() == pytest.approx((up[-1] + 0.5) ** 2, rel=1e-12)
    # a plain sum of squared steps would count the ramp far lower
    assert np.sum(np.diff(u[:n_up, 0]) ** 2) < 0.2 * up[-1] ** 2


def test_swept_variance_deadband():
    u = np.array([[0.0], [0.05], [1.05], [1.0]])
    w = swept_variance(u, deadband=np.full(3, 0.1))[:, 0]
    assert w == pytest.approx([0.0, 0.0, 0.9**2, 0.0])


def test_unmodelled_bias_var_matches_monte_carlo():
    rng = np.random.default_rng(7)
    s, m = 3e-4, 5e-4
    u0, u1 = np.array([0.02, -0.05, 0.3]), np.array([0.05, 0.1, -0.1])
    v = unmodelled_bias_var(np.stack([u0, u1]), s, m)
    mc = _mc_var_of_change(u0, u1, s, m, 400_000, rng)
    assert v[0] == pytest.approx(np.zeros(3))
    assert v[1] == pytest.approx(mc, rel=0.02)


def test_factor_covariance_widens_after_a_rate_step():
    """Constant IMU input with a yaw-rate step at a keyframe: the gyro-bias block of the
    next-but-one interval's CombinedImuFactor grows by the formula's variance (lagged one
    interval: causal), every other interval keeps the spec's random walk."""
    log = simulate(duration=6.0, rate=100.0, gnss_rate=5.0, noise=preset("tactical"))
    imu = log.imu
    t_step, omega = 3.0, 0.2  # rad/s on body z from the keyframe at 3.0 s
    gyro = np.tile([0.01, -0.02, 0.03], (len(imu), 1))
    gyro[imu.t >= t_step - 1e-9, 2] += omega
    accel = np.tile([0.1, 0.0, -9.8], (len(imu), 1))
    log = log.replace(imu=dataclasses.replace(imu, gyro=gyro, accel=accel))
    base = dataclasses.replace(default_config().graph, keyframe_dt_s=0.2)  # every fix
    p_off = pr.build_problem(log, base)
    p_on = pr.build_problem(log, dataclasses.replace(base, unmodelled_imu_errors=True))
    k_step = int(np.argmin(np.abs(p_off.kf_t - t_step)))  # interval k_step starts at the step
    assert abs(p_off.kf_t[k_step] - t_step) < 1e-9
    noise = log.meta.imu_noise
    s = noise.gyro_scale_sigma
    m = min(3.0 * s, 0.5e-3)
    T = np.diff(p_off.kf_t)
    db = 3.0 * noise.gyro_arw * np.sqrt(1.0 / T[k_step] + 1.0 / T[k_step - 1])
    d = np.array([0.0, 0.0, omega - db])
    expect = s**2 * d**2 + m**2 * (np.sum(d**2) - d**2)
    for k in range(T.size):
        c_off = np.diag(p_off.pims[k].preintMeasCov()[12:15, 12:15])
        c_on = np.diag(p_on.pims[k].preintMeasCov()[12:15, 12:15])
        assert c_off == pytest.approx(np.full(3, noise.gyro_bias_rw**2 * T[k]), rel=1e-6)
        if k == k_step + 1:
            assert c_on - c_off == pytest.approx(expect, rel=1e-6)
        else:
            assert c_on == pytest.approx(c_off, rel=1e-9)
        a_off = np.diag(p_off.pims[k].preintMeasCov()[9:12, 9:12])
        a_on = np.diag(p_on.pims[k].preintMeasCov()[9:12, 9:12])
        assert a_on == pytest.approx(a_off, rel=1e-9)  # the specific force never changes


def test_config_rejects_non_finite_misalignment():
    with pytest.raises(ConfigError):
        GraphConfig(unmodelled_gyro_misalign_mrad=float("nan"))
    assert misalign_sigma(None, 150e-6) == pytest.approx(450e-6)
    assert misalign_sigma(None, 5000e-6) == pytest.approx(0.5e-3)
    assert misalign_sigma(0.2, 5000e-6) == pytest.approx(0.2e-3)


def test_misalignment_sigma_from_the_noise_spec_when_it_knows_one():
    """The spec's misalignment sigma wins over the scale-factor rule; the config over both."""
    assert misalign_sigma(None, 150e-6, 0.7e-3) == pytest.approx(0.7e-3)
    assert misalign_sigma(0.2, 150e-6, 0.7e-3) == pytest.approx(0.2e-3)
    assert misalign_sigma(None, 150e-6, float("nan")) == pytest.approx(450e-6)
