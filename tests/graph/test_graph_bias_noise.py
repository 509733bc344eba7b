"""The graph's bias model with a spec that splits turn-on and in-run bias: start-up prior and
random walk both from the total sigma (docs/graph.md: the measured choice)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slamnav.graph.imu import make_params
from slamnav.config.graph import GraphConfig
from slamnav.imu_belief import graph_belief
from slamnav.imu_presets import preset

DPH = math.pi / 180.0 / 3600.0


def test_graph_bias_random_walk_uses_the_total_sigma():
    split = dataclasses.replace(preset("tactical"), gyro_bias_sigma=0.35 * DPH,
                                gyro_bias_turn_on_sigma=1.0 * DPH,
                                accel_bias_sigma=0.05e-3 * 9.80665,
                                accel_bias_turn_on_sigma=1.0e-3 * 9.80665)
    g = graph_belief(split, GraphConfig())
    tot_g = math.sqrt(1.0 ** 2 + 0.35 ** 2) * DPH
    assert g.gyro_bias_sigma == pytest.approx(tot_g, rel=1e-14)
    assert g.gyro_bias_prior_sigma == pytest.approx(tot_g, rel=1e-14)
    assert g.gyro_bias_turn_on_sigma == 0.0
    p = make_params(g, np.array([0.0, 0.0, 9.8]), np.zeros(3), 1e-7)
    # first-order Gauss-Markov density of the total sigma: 2 sigma^2 / tau
    np.testing.assert_allclose(np.diag(p.getBiasOmegaCovariance()), 2 * tot_g ** 2 / 3600.0,
                               rtol=1e-12)
    tot_a = math.sqrt(1.0 ** 2 + 0.05 ** 2) * 1e-3 * 9.80665
    np.testing.assert_allclose(np.diag(p.getBiasAccCovariance()), 2 * tot_a ** 2 / 3600.0,
                               rtol=1e-12)
    # a spec without a turn-on part keeps its in-run sigma
    old = preset("tactical")
    assert graph_belief(old, GraphConfig()).gyro_bias_sigma == old.gyro_bias_sigma
