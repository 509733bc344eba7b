"""The misalignment rule where the noise spec gives no misalignment: 3 x the scale-factor sigma,
at most 0.5 mrad; the EKF and the graph resolve it through the same function."""

import math

import pytest

from slamnav.config.ekf import EkfConfig
from slamnav.ekf import consider
from slamnav.imu_belief import misalign_sigma
from slamnav.imu_presets import noise_from_spec


def test_rule_configured_then_spec_then_scale_capped():
    assert misalign_sigma(0.2, 5000e-6, 0.7e-3) == pytest.approx(0.2e-3)
    assert misalign_sigma(None, 150e-6, 0.7e-3) == pytest.approx(0.7e-3)
    assert misalign_sigma(None, 150e-6) == pytest.approx(450e-6)
    assert misalign_sigma(None, 5000e-6) == pytest.approx(0.5e-3)
    assert misalign_sigma(0.0, 150e-6) == 0.0


def test_ekf_gyro_misalignment_follows_the_rule():
    noise = noise_from_spec({"preset": "tactical"})
    assert math.isnan(noise.gyro_misalign_sigma)
    cfg = EkfConfig()
    expected = min(3.0 * consider.scale_sigmas(cfg, noise)[0], 0.5e-3)
    assert consider.gyro_misalign_sigma(cfg, noise) == pytest.approx(expected, rel=1e-15)
