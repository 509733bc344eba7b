"""IMU saturation: found from a stated range or from values pinned at a rail, never in a
noisy unclipped signal; the integrated error sigma; the graph's weakened preintegration matches
gtsam's own propagated covariance."""

import math

import numpy as np
import pytest

from slamnav.graph.imu import bias_to_gtsam, make_params, preintegrate, saturation_white_var
from slamnav.imu_presets import preset
from slamnav.ins.saturation import (ImuRange, detect_saturation, per_sample_sigmas, saturated_spans,
                                    velocity_sigma, warning_text)
from slamnav.types import G0_STD


def _signals(rng, n=5000):
    gyro = rng.normal(0, 0.5, (n, 3))
    accel = np.array([0.0, 0.0, -G0_STD]) + rng.normal(0, 6.0, (n, 3))  # up to ~30 m/s^2
    return gyro, accel


def test_noisy_signal_without_rail_is_not_saturated():
    g, a = _signals(np.random.default_rng(0))
    s = detect_saturation(g, a)
    assert s.count == 0 and s.source == ""


def test_quantised_static_signal_below_the_smallest_full_scale_is_not_a_rail():
    a = np.tile([0.068647, 0.166713, -9.914523], (500, 1))  # a static, quantised accelerometer
    assert detect_saturation(np.zeros((500, 3)), a).count == 0


def test_pinned_values_are_found_with_their_rail():
    g, a = _signals(np.random.default_rng(1))
    a[1000:1050, 0] = 78.48  # 8 g rail on x
    a[3000:3002, 1] = -78.48  # two samples only: below min_run on y, but |.| is y's extreme
    s = detect_saturation(g, a)
    assert s.source == "rail" and s.accel_rail == pytest.approx(78.48)
    np.testing.assert_array_equal(np.flatnonzero(s.accel), np.arange(1000, 1050))
    assert not s.gyro.any()
    t = np.arange(a.shape[0]) * 0.01
    assert saturated_spans(t, s.any) == [(pytest.approx(10.0), pytest.approx(10.49))]
    assert "50 samples in 1 spans" in warning_text(s, t)


def test_stated_range_flags_every_axis_reading_at_it():
    g, a = _signals(np.random.default_rng(2))
    g[10, 2] = math.radians(249.0)  # >= 99.5 % of 250 deg/s
    a[20:22, 1] = 40.0
    s = detect_saturation(g, a, ImuRange(gyro_rad_s=math.radians(250.0), accel_mps2=40.0))
    assert s.source == "range"
    np.testing.assert_array_equal(np.flatnonzero(s.gyro), [10])
    np.testing.assert_array_equal(np.flatnonzero(s.accel), [20, 21])


def test_integrated_sigma_is_rail_times_saturated_time():
    dt = np.full(10, 0.01)
    m = np.zeros(10, bool)
    m[3:7] = True
    assert velocity_sigma(dt, m, 150.0) == pytest.approx(150.0 * 0.04)
    g, a = np.zeros((10, 3)), np.zeros((10, 3))
    a[3:7] = 150.0
    sv, sth = per_sample_sigmas(detect_saturation(g, a), dt)
    assert sv.sum() == pytest.approx(6.0) and not sth.any()


def test_weakened_preintegration_carries_the_saturation_velocity_variance():
    noise = preset("consumer-mems")
    n, d = 25, 0.01
    rng = np.random.default_rng(3)
    accel = np.array([0.0, 0.0, -G0_STD]) + rng.normal(0, 1, (n, 3))
    gyro = rng.normal(0, 0.1, (n, 3))
    mask = np.zeros(n, bool)
    mask[5:15] = True
    q = saturation_white_var(np.full(n, d), mask, 150.0)
    zero = bias_to_gtsam(np.zeros(3), np.zeros(3))
    g0 = np.array([0.0, 0.0, G0_STD])

    def vel_cov(extra):
        p = make_params(noise, g0, np.zeros(3), 1e-3, extra_accel_white_var=extra)
        return preintegrate(p, zero, accel, gyro, np.full(n, d)).preintMeasCov()[6:9, 6:9]

    added = np.diag(vel_cov(q) - vel_cov(0.0))
    # (150 m/s^2 x 0.1 s)^2 per axis, rotated by the small attitude change: trace preserved
    assert added.sum() == pytest.approx(3 * (150.0 * 0.1) ** 2, rel=1e-3)
