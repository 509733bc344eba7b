"""An hour of flight: the covariance stays symmetric positive definite and the solution finite
(slow: the hour is built and filtered in ~15 s, plus the eigen-decompositions)."""

from __future__ import annotations

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.ekf.estimator import forward_filter
from slamnav.sim.straight_flight import straight_flight_log


def _synthetic(hours):
    return straight_flight_log(hours)


def _forward(log, cfg):
    inp, fwd = forward_filter(log, cfg.ekf, cfg.aircraft)
    return inp.t, fwd


def _check_spd(fwd):
    for P in (fwd.P_plus, fwd.P_minus):
        assert np.isfinite(P).all()
        assert np.abs(P - np.swapaxes(P, 1, 2)).max() <= 1e-12 * np.abs(P).max()
        # scale to a correlation matrix before the eigenvalues (states span 1e-12 .. 1e2)
        d = np.sqrt(np.einsum("kii->ki", P))
        C = P / (d[:, :, None] * d[:, None, :])
        assert np.linalg.eigvalsh(C).min() > 0


def test_covariance_spd_short():
    log = _synthetic(0.05)  # 3 minutes
    t, fwd = _forward(log.without_truth(), SlamnavConfig())
    _check_spd(fwd)


@pytest.mark.slow
def test_covariance_spd_over_an_hour():
    log = _synthetic(1.0)
    t, fwd = _forward(log.without_truth(), SlamnavConfig())
    _check_spd(fwd)
    assert np.isfinite(fwd.nav).all()
    dp = geo.lla_diff_to_ned(fwd.nav[fwd.k0:, 0:3], log.truth.lla[fwd.k0:])
    assert np.abs(dp[t[fwd.k0:] > 10.0]).max() < 5.0  # GNSS 1.5 m / 3 m (1 sigma) all hour
    assert fwd.counters["gnss_rejected"] < 0.01 * len(log.gnss)
