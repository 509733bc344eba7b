"""Heading by velocity matching: the Procrustes yaw and its sigma against a known rotation, and
the inertial increment against its definition."""

import math

import numpy as np
import pytest

from slamnav.frames import euler_to_dcm, dcm_to_quat
from slamnav.ins.heading_match import HeadingMatcher, fit_heading, horizontal_force_increment


def _rot(d):
    return np.array([[math.cos(d), -math.sin(d)], [math.sin(d), math.cos(d)]])


@pytest.mark.parametrize("d_true", [0.3, -2.5, 3.1])
def test_the_fitted_yaw_is_the_rotation_and_its_sigma_is_honest(d_true):
    """Over 400 trials of 20 noisy velocity changes, the errors' spread equals the claimed
    sigma (within 15 %) and their mean is zero."""
    rng = np.random.default_rng(7)
    z = []
    for _ in range(400):
        du = rng.normal(0.0, 0.5, (20, 2))
        dw = du @ _rot(d_true).T + rng.normal(0.0, 0.05, (20, 2))
        d, s = fit_heading(du, dw)
        z.append(math.remainder(d - d_true, 2 * math.pi) / s)
    z = np.array(z)
    assert abs(z.mean()) < 0.2 and np.std(z) == pytest.approx(1.0, rel=0.15)


def test_no_motion_gives_no_heading():
    """At rest the changes are noise: the sigma floored by the velocities' own noise is huge."""
    rng = np.random.default_rng(1)
    du, dw = rng.normal(0, 1e-3, (30, 2)), rng.normal(0, 0.02, (30, 2))
    assert fit_heading(du, dw, noise_var=2 * 0.02 ** 2)[1] > math.radians(30.0)


def test_the_horizontal_increment_is_the_rotated_sum():
    rng = np.random.default_rng(3)
    eul = rng.uniform(-0.3, 0.3, (50, 3))
    q = np.array([dcm_to_quat(euler_to_dcm(e)) for e in eul])
    dv = rng.normal(0, 0.1, (50, 3))
    ref = sum(euler_to_dcm(e) @ v for e, v in zip(eul, dv))[:2]
    assert np.allclose(horizontal_force_increment(q, dv), ref, atol=1e-12)


def test_the_matcher_finds_a_sideways_walkers_heading():
    """A body pointing 100 deg off its track (yaw error of the filter: 100 deg): the GNSS
    velocity turns the inertial changes by it."""
    m, d_true, rng = HeadingMatcher(), math.radians(100.0), np.random.default_rng(5)
    v_true = np.zeros(2)
    q_level = np.array([[1.0, 0.0, 0.0, 0.0]])
    for k in range(40):
        a = np.array([0.3, 0.0]) + rng.normal(0, 0.8, 2)  # a start plus steps (m/s per interval)
        v_true = v_true + a
        m.add_block(q_level, np.r_[_rot(-d_true) @ a, 0.0][None, :])
        m.add_fix(0.25 * k, v_true + rng.normal(0, 0.05, 2), np.full(3, 0.05))
    fit = m.fit()
    assert abs(math.remainder(fit.d_yaw - d_true, 2 * math.pi)) <= 3 * fit.sigma
    assert fit.sigma < math.radians(2.0)
