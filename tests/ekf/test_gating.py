"""The GNSS gate never locks the filter out, and still refuses outliers (slamnav/ekf/gating.py),
on the synthetic car log of ground_kit."""

from __future__ import annotations

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.types import GnssFixes

from ground_kit import car_log

OUT = (70.0, 100.0)  # a 30 s outage while the car drives


def _herr(tr, truth, t):
    k = np.searchsorted(tr.t, t)
    kt = np.searchsorted(truth.t, tr.t[k])
    d = geo.lla_diff_to_ned(tr.lla[k], truth.lla[kt])
    return np.hypot(d[:, 0], d[:, 1])


def test_outage_ending_200_m_off_recovers_to_gnss_level_within_2_fixes():
    # a 0.45 m/s^2 accelerometer fault during the outage drives the state ~200 m off
    log, _, _ = car_log(seed=4, outage=OUT, accel_fault=(OUT[0], OUT[1], 0.45))
    res = make_estimator("ekf").run(log.without_truth(), SlamnavConfig())
    tr = res.trajectory
    t_back = log.gnss.t[log.gnss.t >= OUT[1]][:3]
    end = _herr(tr, log.truth, np.array([OUT[1] - 0.01]))[0]
    assert end > 150.0
    e = _herr(tr, log.truth, t_back + 1e-3)  # just after the 1st, 2nd, 3rd returning fix
    assert e[1] < 0.1 and e[2] < 0.1  # GNSS level (sigma 2 cm) from the 2nd fix on
    c = res.diagnostics.counters
    assert c["gnss_resets"] >= 1 and c["gnss_resets_after_outage"] >= 1
    assert any("GNSS reset: first fix after a GNSS outage of 30." in ev for _, ev in
               res.diagnostics.events)
    assert c["gnss_outliers"] == 0


def _spiked(log, idx, off_m=25.0, sigma_m=0.01):
    g = log.gnss
    d = np.zeros((len(g), 3))
    d[idx, 0] = off_m
    sig = np.array(g.pos_sigma_n)
    sig[idx] = sigma_m
    return log.replace(gnss=GnssFixes(g.t, geo.ned_offset_to_lla(g.lla, d), sig, g.vel_n,
                                      g.vel_sigma_n, g.quality))


@pytest.mark.parametrize("burst", [1, 5])
def test_25_m_spikes_claiming_1_cm_are_rejected_and_counted_as_outliers(burst):
    log, _, _ = car_log(seed=5)
    clean = make_estimator("ekf").run(log.without_truth(), SlamnavConfig())
    rng = np.random.default_rng(burst)
    n_groups = 20 // burst
    g = log.gnss
    cand = np.flatnonzero((g.t > 65.0) & (g.t < 155.0))[:: 20]
    starts = rng.choice(cand, size=n_groups, replace=False)
    idx = np.unique((starts[:, None] + np.arange(burst)[None, :]).ravel())
    res = make_estimator("ekf").run(_spiked(log, idx).without_truth(), SlamnavConfig())
    c, c0 = res.diagnostics.counters, clean.diagnostics.counters
    assert c["gnss_outliers"] - c0["gnss_outliers"] == idx.size
    assert c["gnss_resets"] == c0["gnss_resets"] and c["gnss_rejected_lockout"] == c0["gnss_rejected_lockout"]
    assert c["eps_mode_engagements"] <= c0["eps_mode_engagements"] + 1
    rj = res.diagnostics.series["gnss_rejection"]  # every spike in the series, as an outlier
    spiked = np.isin(np.round(rj.t, 6), np.round(g.t[idx], 6))
    assert spiked.sum() == idx.size and np.all(rj.values[spiked] == 1.0)
    # the output does not follow the spikes: max error within 5 s of them at most 2x clean
    near = np.zeros(res.trajectory.t.size, dtype=bool)
    for j in idx:
        near |= np.abs(res.trajectory.t - g.t[j]) < 5.0
    tt = res.trajectory.t[near]
    assert _herr(res.trajectory, log.truth, tt).max() <= 2.0 * max(_herr(clean.trajectory, log.truth, tt).max(), 0.05)


@pytest.mark.parametrize("gap_s", [2.0, 3.0])
def test_imu_gap_recovers_like_an_outage(gap_s):
    """IMU samples missing while the car drives (issue 19: a 2 s gap locked good fixes out
    for 3.5 s): the fixes inside the gap are skipped, not gated, and the error is at GNSS
    level within 2 fixes of the gap's end; where the gate refuses the first fix after the gap
    (the 3 s gap), it is fused after the inflation."""
    from slamnav.types import ImuSamples
    log, _, _ = car_log(seed=6)
    imu = log.imu
    keep = (imu.t < 80.0) | (imu.t >= 80.0 + gap_s)
    gap = log.replace(imu=ImuSamples(imu.t[keep], imu.gyro[keep], imu.accel[keep]))
    res = make_estimator("ekf").run(gap.without_truth(), SlamnavConfig())
    c = res.diagnostics.counters
    assert c["imu_gaps"] == 1 and c["gnss_in_imu_gap"] >= 5 * gap_s - 2
    t_back = log.gnss.t[log.gnss.t >= 80.0 + gap_s][:3]
    e = _herr(res.trajectory, log.truth, t_back + 1e-3)
    assert e[1] < 0.1 and e[2] < 0.1
    assert c["gnss_rejected_lockout"] == 0 and c["gnss_outliers"] == 0
    resets = [ev for _, ev in res.diagnostics.events if ev.startswith("GNSS reset")]
    assert all("first fix after an IMU gap" in ev for ev in resets)
    if gap_s == 3.0:
        assert c["gnss_resets"] == 1
