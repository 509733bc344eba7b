"""The IMU belief each estimator resolves from the noise spec and its overrides, against numbers
computed here by hand from the spec's boundary units (deg/sqrt(h), deg/h, mg, ppm, mrad)."""

import math

import pytest

from slamnav.config.ekf import EkfConfig
from slamnav.config.graph import GraphConfig
from slamnav.imu_belief import ekf_belief, graph_belief, misalign_sigma
from slamnav.imu_presets import noise_from_spec

D2R = math.pi / 180.0
DPH = D2R / 3600.0  # deg/h in rad/s
MG = 9.80665e-3  # mg in m/s^2

#: the tactical preset with a turn-on part, a zero gyro scale sigma and the misalignments given
SPLIT = {"preset": "tactical", "gyro_bias_turn_on_deg_per_h": 2.0, "accel_bias_turn_on_mg": 0.5,
         "gyro_scale_sigma_ppm": 0.0, "gyro_misalign_sigma_mrad": 0.2,
         "accel_misalign_sigma_mrad": 0.3}


def test_rule_configured_then_spec_then_scale_capped():
    assert misalign_sigma(0.2, 5000e-6, 0.7e-3) == pytest.approx(0.2e-3)
    assert misalign_sigma(None, 150e-6, 0.7e-3) == pytest.approx(0.7e-3)
    assert misalign_sigma(None, 150e-6) == pytest.approx(450e-6)
    assert misalign_sigma(None, 5000e-6) == pytest.approx(0.5e-3)
    assert misalign_sigma(0.0, 150e-6) == 0.0


def test_ekf_belief_of_the_tactical_preset():
    b = ekf_belief(noise_from_spec({"preset": "tactical"}), EkfConfig())
    assert b.gyro_arw == pytest.approx(0.125 * D2R / 60.0, rel=1e-14)
    assert b.accel_vrw == pytest.approx(0.03 / 60.0, rel=1e-14)
    assert b.gyro_bias_sigma == pytest.approx(1.0 * DPH, rel=1e-14)
    assert b.accel_bias_sigma == pytest.approx(1.0 * MG, rel=1e-14)
    assert b.gyro_bias_prior_sigma == pytest.approx(1.0 * DPH, rel=1e-14)
    assert b.gyro_bias_rw == pytest.approx(1.0 * DPH * math.sqrt(2.0 / 3600.0), rel=1e-14)
    assert (b.gyro_scale_sigma, b.accel_scale_sigma) == pytest.approx((150e-6, 300e-6), rel=1e-14)
    assert b.gyro_misalign_sigma == pytest.approx(450e-6, rel=1e-14)  # 3 x 150 ppm
    assert b.accel_misalign_sigma == pytest.approx(1e-3, rel=1e-14)  # the EKF's default
    assert b.gyro_gdep_sigma == pytest.approx(1.0 * DPH, rel=1e-14)
    assert b.gyro_aniso_sigma == pytest.approx(0.1 * DPH, rel=1e-14)
    assert not (b.gyro_misalign_in_spec or b.accel_misalign_in_spec)


def test_ekf_belief_with_a_split_spec_and_overrides():
    cfg = EkfConfig(gyro_bias_instability_dph=0.5, accel_bias_instability_mg=0.2,
                    gyro_gdep_sigma_dph_per_g=3.0, gyro_aniso_sigma_dph_per_g2=0.4,
                    default_scale_sigma_ppm=800.0)
    b = ekf_belief(noise_from_spec(SPLIT), cfg)
    assert b.gyro_bias_sigma == pytest.approx(0.5 * DPH, rel=1e-14)  # drives the state
    assert b.accel_bias_sigma == pytest.approx(0.2 * MG, rel=1e-14)
    # the prior stays the spec's whole bias: turn-on 2 deg/h and in-run 1 deg/h
    assert b.gyro_bias_prior_sigma == pytest.approx(math.sqrt(5.0) * DPH, rel=1e-14)
    assert b.accel_bias_prior_sigma == pytest.approx(math.sqrt(1.25) * MG, rel=1e-14)
    assert b.gyro_bias_turn_on_sigma == pytest.approx(2.0 * DPH, rel=1e-14)
    assert b.gyro_scale_sigma == pytest.approx(800e-6, rel=1e-14)  # the spec gives 0
    assert b.accel_scale_sigma == pytest.approx(300e-6, rel=1e-14)
    assert b.gyro_misalign_sigma == pytest.approx(0.2e-3, rel=1e-14)  # the spec's
    assert b.accel_misalign_sigma == pytest.approx(0.3e-3, rel=1e-14)
    assert b.gyro_gdep_sigma == pytest.approx(3.0 * DPH, rel=1e-14)
    assert b.gyro_aniso_sigma == pytest.approx(0.4 * DPH, rel=1e-14)
    assert b.gyro_misalign_in_spec and b.accel_misalign_in_spec
    over = ekf_belief(noise_from_spec(SPLIT), EkfConfig(gyro_misalign_sigma_mrad=0.1,
                                                        accel_misalign_sigma_mrad=2.0))
    assert (over.gyro_misalign_sigma, over.accel_misalign_sigma) == pytest.approx((0.1e-3, 2e-3))
    # no override: the g-dependent drift is the whole gyro bias per g, aniso a tenth of it
    plain = ekf_belief(noise_from_spec(SPLIT), EkfConfig())
    assert plain.gyro_gdep_sigma == pytest.approx(math.sqrt(5.0) * DPH, rel=1e-14)
    assert plain.gyro_aniso_sigma == pytest.approx(0.1 * math.sqrt(5.0) * DPH, rel=1e-14)


def test_ekf_misalignment_is_capped_for_a_consumer_imu():
    b = ekf_belief(noise_from_spec({"preset": "consumer-mems"}), EkfConfig())
    assert b.gyro_misalign_sigma == pytest.approx(0.5e-3, rel=1e-14)  # 3 x 5000 ppm, capped


def test_graph_belief_takes_the_whole_bias_as_its_random_walk():
    b = graph_belief(noise_from_spec(SPLIT), GraphConfig())
    assert b.gyro_bias_sigma == pytest.approx(math.sqrt(5.0) * DPH, rel=1e-14)
    assert b.accel_bias_sigma == pytest.approx(math.sqrt(1.25) * MG, rel=1e-14)
    assert b.gyro_bias_turn_on_sigma == 0.0 and b.accel_bias_turn_on_sigma == 0.0
    assert b.gyro_bias_rw == pytest.approx(math.sqrt(5.0) * DPH * math.sqrt(2.0 / 3600.0), rel=1e-14)
    assert b.gyro_bias_prior_sigma == pytest.approx(math.sqrt(5.0) * DPH, rel=1e-14)
    assert b.gyro_scale_sigma == 0.0  # the graph keeps the spec's scale sigmas
    assert b.gyro_misalign_sigma == pytest.approx(0.2e-3, rel=1e-14)


def test_graph_belief_overrides():
    cfg = GraphConfig(prior_gyro_bias_sigma=1e-5, prior_accel_bias_sigma=0.02,
                      unmodelled_accel_misalign_mrad=0.4)
    b = graph_belief(noise_from_spec({"preset": "tactical"}), cfg)
    assert (b.gyro_bias_prior_sigma, b.accel_bias_prior_sigma) == (1e-5, 0.02)
    assert b.gyro_bias_sigma == pytest.approx(1.0 * DPH, rel=1e-14)  # the prior only
    assert b.gyro_misalign_sigma == pytest.approx(450e-6, rel=1e-14)  # 3 x 150 ppm
    assert b.accel_misalign_sigma == pytest.approx(0.4e-3, rel=1e-14)
    default = graph_belief(noise_from_spec({"preset": "tactical"}), GraphConfig())
    assert default.accel_misalign_sigma == pytest.approx(0.5e-3, rel=1e-14)  # 3 x 300 ppm, capped
