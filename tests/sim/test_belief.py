"""The simulator's belief (what estimators are told) against the statistics of what it draws:
turn-on bias = the spread of the drawn constant biases, bias sigma = the in-run Gauss-Markov
process, misalignment sigmas = the spread of the drawn off-diagonal terms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slamnav.imu_presets import preset
from slamnav.sim import imu_errors
from slamnav.sim.scenario import ImuErrorsSpec, ImuSpec
from slamnav.units import DPH_TO_RPS


@pytest.mark.parametrize("grade", ["tactical", "consumer-mems"])
def test_belief_matches_the_drawn_distributions(grade):
    spec = ImuSpec(grade=grade)
    mag = imu_errors.magnitudes(spec)
    b = imu_errors.belief(spec, mag)
    rng = np.random.default_rng(11)
    draws = [imu_errors.draw(mag, rng) for _ in range(3000)]
    bg = np.array([d.b_g for d in draws])
    ba = np.array([d.b_a for d in draws])
    off = ~np.eye(3, dtype=bool)
    mg = np.array([d.M_g[off] for d in draws])
    ma = np.array([d.M_a[off] for d in draws])
    # 9000 / 18000 samples: the sample std is within ~2.5 % (4 sigma) of the true one
    assert bg.std() == pytest.approx(b.gyro_bias_turn_on_sigma, rel=0.025)
    assert ba.std() == pytest.approx(b.accel_bias_turn_on_sigma, rel=0.025)
    assert mg.std() == pytest.approx(b.gyro_misalign_sigma, rel=0.025)
    assert ma.std() == pytest.approx(b.accel_misalign_sigma, rel=0.025)
    # in-run part: stationary std and one-step driving noise of the simulated process
    dt, tau = 0.5, b.bias_corr_time_s
    assert tau == mag.bias_corr_time_s
    x0, w = [], []
    for _ in range(1500):
        x = imu_errors.bias_process(2, dt, mag.gyro_bias_instability_dph * DPH_TO_RPS, tau,
                                    "gauss-markov", rng)
        x0.append(x[0])
        w.append(x[1] - math.exp(-dt / tau) * x[0])
    assert np.std(x0) == pytest.approx(b.gyro_bias_sigma, rel=0.04)
    # var(w) = sigma^2 (1 - phi^2) ~ q dt with q = the belief's driving density squared
    assert np.var(w) / dt == pytest.approx(b.gyro_bias_rw ** 2, rel=0.06)
    # the in-run part is much smaller than the constant one for these grades
    assert b.gyro_bias_sigma < 0.6 * b.gyro_bias_turn_on_sigma
    assert b.gyro_bias_total_sigma == pytest.approx(
        math.hypot(b.gyro_bias_turn_on_sigma, b.gyro_bias_sigma), rel=1e-14)


def test_belief_follows_overrides_random_walk_presets_and_perfect():
    spec = ImuSpec(grade="tactical", bias_model="random-walk",
                   errors=ImuErrorsSpec(gyro_bias_dph=5.0, gyro_misalignment_mrad=2.0))
    b = imu_errors.belief(spec, imu_errors.magnitudes(spec))
    assert b.gyro_bias_turn_on_sigma == pytest.approx(5.0 * DPH_TO_RPS, rel=1e-14)
    assert b.gyro_misalign_sigma == pytest.approx(2e-3, rel=1e-14)
    assert b.preset is None  # overridden: no longer the grade
    # random walk from 0 reaching the instability after an hour: ImuNoiseSpec's infinite tau
    assert math.isinf(b.bias_corr_time_s)
    rng = np.random.default_rng(3)
    x = imu_errors.bias_process(3601, 1.0, b.gyro_bias_sigma, 1.0, "random-walk", rng)
    assert np.diff(x, axis=0).std() == pytest.approx(b.gyro_bias_rw, rel=0.05)
    named = ImuSpec(grade="tactical", belief="consumer-mems")
    assert imu_errors.belief(named, imu_errors.magnitudes(named)) == preset("consumer-mems")
    perfect = ImuSpec(grade="perfect")
    assert imu_errors.belief(perfect, imu_errors.magnitudes(perfect)) == preset("navigation")
