"""The EKF's bias model from the noise spec: the initial bias covariance holds the whole bias
(turn-on and in-run), the Gauss-Markov driving noise the in-run instability alone, and the
misalignment priors come from the spec when it knows them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ekf_simkit import layout_of
from slamnav.config.ekf import EkfConfig
from slamnav.imu_presets import preset

DPH = math.pi / 180.0 / 3600.0
MG = 9.80665e-3


def _split_spec():
    """Tactical data sheet split: turn-on 1 deg/h / 1 mg, in-run 0.35 deg/h / 0.05 mg, 1 h."""
    return dataclasses.replace(
        preset("tactical"), gyro_bias_sigma=0.35 * DPH, accel_bias_sigma=0.05 * MG,
        gyro_bias_turn_on_sigma=1.0 * DPH, accel_bias_turn_on_sigma=1.0 * MG,
        gyro_misalign_sigma=0.7e-3, accel_misalign_sigma=0.3e-3)


def test_initial_bias_sigma_is_turn_on_and_instability():
    lay = layout_of(EkfConfig(level_bias_prior=False), _split_spec())
    g, a = lay.slice("gyro_bias"), lay.slice("accel_bias")
    np.testing.assert_allclose(lay.sigma0[g], math.sqrt(1.0 ** 2 + 0.35 ** 2) * DPH, rtol=1e-12)
    np.testing.assert_allclose(lay.sigma0[a], math.sqrt(1.0 ** 2 + 0.05 ** 2) * MG, rtol=1e-12)


def test_bias_process_noise_is_the_gauss_markov_density_of_the_instability_alone():
    lay = layout_of(EkfConfig(), _split_spec())
    g, a = lay.slice("gyro_bias"), lay.slice("accel_bias")
    tau = 3600.0
    # driving density of a first-order Gauss-Markov of stationary variance s^2: qc = 2 s^2 / tau;
    # with a turn-on constant the state does not decay (the constant does not fade)
    np.testing.assert_allclose(lay.qc[g], 2.0 * (0.35 * DPH) ** 2 / tau, rtol=1e-12)
    np.testing.assert_allclose(lay.qc[a], 2.0 * (0.05 * MG) ** 2 / tau, rtol=1e-12)
    np.testing.assert_array_equal(lay.decay[g], 0.0)
    np.testing.assert_array_equal(lay.decay[a], 0.0)
    # the stationary variance of that process (qc tau / 2) is the in-run part, not the total
    np.testing.assert_allclose(lay.qc[a] * tau / 2.0, (0.05 * MG) ** 2, rtol=1e-12)
    # config override of the instability: driving noise only, the prior stays the spec's total
    lay2 = layout_of(EkfConfig(gyro_bias_instability_dph=0.1, accel_bias_instability_mg=0.0),
                        _split_spec())
    np.testing.assert_allclose(lay2.qc[g], 2.0 * (0.1 * DPH) ** 2 / tau, rtol=1e-12)
    np.testing.assert_allclose(lay2.qc[a], 0.0, atol=0.0)
    np.testing.assert_allclose(lay2.sigma0[g], lay.sigma0[g], rtol=0.0)


def test_old_spec_without_turn_on_keeps_its_meaning():
    """A spec without the turn-on part (old logs, the presets): one Gauss-Markov bias of the
    spec's sigma drives the state and is its prior, as before."""
    old = preset("tactical")
    lay = layout_of(EkfConfig(), old)  # one bias figure: measured at 1 g, nothing added
    g = lay.slice("gyro_bias")
    np.testing.assert_allclose(lay.sigma0[g], 1.0 * DPH, rtol=1e-12)
    np.testing.assert_allclose(lay.qc[g], 2.0 * (1.0 * DPH) ** 2 / 3600.0, rtol=1e-12)
    np.testing.assert_allclose(lay.decay[g], 1.0 / 3600.0, rtol=1e-15)
    # misalignment unknown: the filter's defaults (3 x 150 ppm gyro, 1 mrad accelerometer)
    np.testing.assert_allclose(lay.consider_sigma0, 0.45e-3, rtol=1e-12)
    np.testing.assert_allclose(lay.sigma0[lay.slice("accel_misalign")], 1e-3, rtol=1e-12)


def test_misalignment_priors_from_the_spec_and_config_overrides():
    lay = layout_of(EkfConfig(), _split_spec())
    assert lay.n_consider == 6
    np.testing.assert_allclose(lay.consider_sigma0, 0.7e-3, rtol=1e-12)
    np.testing.assert_allclose(lay.sigma0[lay.slice("accel_misalign")], 0.3e-3, rtol=1e-12)
    # the accelerometer misalignments no state holds get the same sigma as consider-noise
    c = layout_of(EkfConfig(consider_states=""), _split_spec()).consider
    assert c.c_af[0, 1] == pytest.approx((0.3e-3) ** 2, rel=1e-12)
    assert c.c_w[0, 1] == pytest.approx((0.7e-3) ** 2, rel=1e-12)
    # explicit config values win over the spec
    lay3 = layout_of(EkfConfig(gyro_misalign_sigma_mrad=0.2, accel_misalign_sigma_mrad=2.0),
                        _split_spec())
    np.testing.assert_allclose(lay3.consider_sigma0, 0.2e-3, rtol=1e-12)
    np.testing.assert_allclose(lay3.sigma0[lay3.slice("accel_misalign")], 2e-3, rtol=1e-12)


def _drawn_level_bias_sigma(n=40000):
    """Per-axis 1-sigma of the level-flight effective bias the simulator's tactical grade gives
    (constant + in-run part, eval.metrics.level_flight_bias of the drawn errors), deg/h and mg."""
    from slamnav.eval.metrics import level_flight_bias
    from slamnav.sim import imu_errors
    from slamnav.sim.scenario import ImuSpec
    mag = imu_errors.magnitudes(ImuSpec(grade="tactical"))
    rng = np.random.default_rng(7)
    g, a = [], []
    for _ in range(n):
        e = imu_errors.draw(mag, rng)
        truth = {"gyro_bias_dph": e.b_g / DPH, "accel_bias_mg": e.b_a / MG,
                 "gyro_g_sensitivity_dph_per_g": e.G_g / DPH,
                 "accel_misalignment_mrad": e.M_a * 1e3, "accel_scale_factor_ppm": e.S_a * 1e6}
        lg, la = level_flight_bias(truth)
        g.append(lg)
        a.append(la)
    inrun_g, inrun_a = mag.gyro_bias_instability_dph, mag.accel_bias_instability_mg
    return (np.sqrt(np.var(g, 0) + inrun_g ** 2), np.sqrt(np.var(a, 0) + inrun_a ** 2), mag)


def test_level_bias_prior_matches_the_simulated_level_flight_bias():
    """With the magnitudes the simulator draws (the belief, and the g-sensitivity it draws),
    the bias prior of each axis is the spread of the level-flight effective bias of many drawn
    IMUs, less what a state of the layout holds: paper25's vertical g-dependent drift holds
    G_g[2, 2] and its accelerometer scale factor S_a,z, so axis z keeps the plain bias; ins15
    holds neither, so z gets them too."""
    from slamnav.sim import imu_errors
    from slamnav.sim.scenario import ImuSpec
    sg, sa, mag = _drawn_level_bias_sigma()
    spec = imu_errors.belief(ImuSpec(grade="tactical"), mag)
    cfg = EkfConfig(gyro_gdep_sigma_dph_per_g=mag.gyro_g_sensitivity_dph_per_g)
    lay15 = layout_of(dataclasses.replace(cfg, states="ins15"), spec)
    np.testing.assert_allclose(lay15.sigma0[lay15.slice("gyro_bias")] / DPH, sg, rtol=0.02)
    np.testing.assert_allclose(lay15.sigma0[lay15.slice("accel_bias")] / MG, sa, rtol=0.02)
    lay = layout_of(cfg, spec)
    gb, ab = lay.sigma0[lay.slice("gyro_bias")] / DPH, lay.sigma0[lay.slice("accel_bias")] / MG
    np.testing.assert_allclose(gb[:2], sg[:2], rtol=0.02)
    np.testing.assert_allclose(ab[:2], sa[:2], rtol=0.02)
    # z: the plain bias, the rest is in the gyro_gdep_vertical / accel_scale states' priors
    gdep = lay.sigma0[lay.slice("gyro_gdep_vertical")][0] / DPH
    sz = lay.sigma0[lay.slice("accel_scale")][2] * 9.80665 / MG
    np.testing.assert_allclose(math.hypot(gb[2], gdep), sg[2], rtol=0.02)
    np.testing.assert_allclose(math.hypot(ab[2], sz), sa[2], rtol=0.02)
    # and the level part is really there: without it x and y are too narrow by > 25 %
    off = layout_of(dataclasses.replace(cfg, level_bias_prior=False), spec)
    assert np.all(off.sigma0[off.slice("gyro_bias")][:2] / DPH < 0.8 * sg[:2])
