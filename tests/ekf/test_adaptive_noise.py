"""Covariance matching of the GNSS velocity noise: the sigma the innovations show, never below
the claimed one; and on the real walk, where RTKLIB's velocity claims 5 cm/s, what it buys."""

from collections import deque

import numpy as np
import pytest

from slamnav.chi2 import chi2_ppf
from slamnav.ekf.adaptive_noise import MIN_FIXES, WINDOW, InnovationNoise


@pytest.mark.parametrize("true_sigma, claimed, expect", [(0.12, 0.05, 0.12), (0.03, 0.05, 0.05)])
def test_the_matched_sigma_is_the_true_one_or_the_claim(true_sigma, claimed, expect):
    rng = np.random.default_rng(11)
    hph = np.full(3, 0.04 ** 2)  # the prior's velocity variance
    got = []
    for _ in range(300):
        m = InnovationNoise()
        for _ in range(WINDOW):
            m.push(rng.normal(0.0, np.sqrt(hph + true_sigma ** 2)), hph)
        got.append(m.sigma(np.full(3, claimed)))
    assert np.median(np.array(got)) == pytest.approx(expect, rel=0.1)


def test_the_claim_stands_until_the_window_has_enough_fixes():
    m = InnovationNoise()
    for _ in range(MIN_FIXES - 1):
        m.push(np.full(3, 1.0), np.zeros(3))
    assert np.all(m.sigma(np.full(3, 0.05)) == 0.05)
    m.push(np.full(3, 1.0), np.zeros(3))
    assert np.allclose(m.sigma(np.full(3, 0.05)), 1.0)


def test_on_the_walk_the_forward_filter_comes_within_1_5_of_the_smoother():
    """The walk (RTK 1 cm fixes, RTKLIB velocities claiming 5 cm/s): the velocity sigma is
    widened, and the forward filter's residual at the RTK-fixed epochs is within 1.5x of the
    batch smoother's (issue 14's bar); without the widening it is not."""
    import dataclasses

    from slamnav.config import default_config
    from slamnav.estimator import get_estimator
    from slamnav.eval.errors import antenna_errors
    from slamnav.io.manifest import load_manifest
    from slamnav.resources import walk_manifest
    lg = load_manifest(walk_manifest())
    g = lg.gnss
    ref = g.quality == 1

    def rmse(name, cfg):
        res = get_estimator(name).run(lg, cfg)
        _, e = antenna_errors(res.trajectory, g.t[ref], g.lla[ref], lg.meta.lever_arm_b)
        return float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))), res.diagnostics.counters

    cfg = default_config()
    off = dataclasses.replace(cfg, ekf=dataclasses.replace(cfg.ekf, adaptive_gnss_velocity_noise=False))
    ekf, counters = rmse("ekf", cfg)
    ekf_off, _ = rmse("ekf", off)
    batch, _ = rmse("batch", cfg)
    assert counters["gnss_vel_sigma_widened"] > 0.5 * counters["gnss_velocity_used"]
    assert ekf <= 1.5 * batch < ekf_off


def test_the_window_is_the_last_fixes_in_order_to_the_bit():
    """The array window against the definition: the mean square of the last WINDOW innovations
    (a deque of the rows, np.mean), bit for bit, also after the window has slid many times."""
    rng = np.random.default_rng(3)
    m = InnovationNoise()
    nu2, hph_q = deque(maxlen=WINDOW), deque(maxlen=WINDOW)
    claimed = np.full(3, 0.05)
    for i in range(3 * WINDOW + 7):
        nu, hph = rng.normal(0.0, 0.2, 3), rng.uniform(1e-4, 4e-3, 3)
        m.push(nu, hph)
        nu2.append(nu ** 2)
        hph_q.append(hph)
        if len(nu2) >= MIN_FIXES:
            ms, h = np.mean(nu2, axis=0), np.mean(hph_q, axis=0)
            bound = (h + claimed ** 2) * chi2_ppf(0.99, len(nu2)) / len(nu2)
            want = np.where(ms > bound, np.sqrt(np.maximum(claimed ** 2, ms - h)), claimed)
            np.testing.assert_array_equal(m.sigma(claimed), want)
