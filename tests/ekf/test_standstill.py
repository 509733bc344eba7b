"""Standstill detection, static gyro bias, ZUPT / ZARU: on a synthetic car log (60 s standing,
a drive with a 600 deg/h z-gyro bias while the noise spec claims 50 deg/h, a 17 s stop, a drive)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ekf_simkit import layout_of
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.estimator import initial_state, make_estimator
from slamnav.ekf.zupt import zaru_zhr
from slamnav.frames import quat_mul, quat_to_dcm, rotvec_to_quat
from slamnav.ins.standstill import StillThresholds, detect_standstills
from slamnav.ins.static_bias import horizontal_limit

from ground_kit import DPH, LLA0, car_log

STOP = (108.0, 125.0)  # the car is at rest between the end of the braking ramp and the restart


@pytest.fixture(scope="module")
def car():
    return car_log(seed=3)


def test_detects_every_standstill_and_nothing_else(car):
    log, st, _ = car
    found = detect_standstills(log.imu.t, log.imu.gyro, log.imu.accel, log.meta.imu_noise, log.gnss)
    assert len(found) == 2
    a, b = found
    # the smootherstep start is a crawl: detection lags the first motion by at most 1 s
    assert a.t_start == 0.0 and 59.0 <= a.t_end <= 61.0
    assert STOP[0] - 1.0 <= b.t_start <= STOP[0] + 1.0 and STOP[1] - 1.0 <= b.t_end <= STOP[1] + 1.0
    speed = np.hypot(st.v_n[:, 0], st.v_n[:, 1])
    # the vehicle stands in each: at the edges a crawl below the GNSS bound (0.2 m/s) where the
    # road vibration of the crawl is within the vibration bounds
    for s in found:
        m = (log.imu.t >= s.t_start) & (log.imu.t <= s.t_end)
        assert speed[m].max() < StillThresholds().max_speed_mps


def test_imu_alone_finds_the_standstills_without_gnss(car):
    log, _, _ = car
    found = detect_standstills(log.imu.t, log.imu.gyro, log.imu.accel, log.meta.imu_noise, None)
    assert [round(s.t_start) for s in found][:1] == [0] and len(found) == 2


def test_idling_engine_standstill_needs_the_gnss_speed():
    """An idling engine shakes the IMU far beyond its white noise: the IMU alone cannot call
    that rest, the GNSS speed confirms it; the static bias survives the vibration."""
    log, _, bg = car_log(seed=3, idle_vibration=True)
    imu = log.imu
    assert detect_standstills(imu.t, imu.gyro, imu.accel, log.meta.imu_noise, None) == ()
    found = detect_standstills(imu.t, imu.gyro, imu.accel, log.meta.imu_noise, log.gnss)
    assert len(found) == 2 and found[0].t_start == 0.0 and found[0].t_end > 59.0
    al = initial_state(imu.t, imu.gyro, imu.accel, log.gnss, log.meta, EkfConfig())
    assert abs(al.gyro_bias.b_g[2] - bg[2]) < 0.1 * abs(bg[2])


def test_alignment_finds_the_600_dph_bias_before_the_vehicle_moves(car):
    log, st, bg = car
    res = make_estimator("ekf").run(log.without_truth(), SlamnavConfig())
    ev = res.diagnostics.events[0][1]
    assert "gyro bias from the static mean" in ev
    # the alignment's own estimate, from the first align_static_s = 5 s
    al = initial_state(log.imu.t, log.imu.gyro, log.imu.accel, log.gnss, log.meta, EkfConfig())
    assert al.static_span == (0.0, pytest.approx(5.0, abs=0.02))
    sig = np.sqrt(np.diag(al.gyro_bias.cov))
    assert abs(al.gyro_bias.b_g[2] - bg[2]) < min(0.1 * abs(bg[2]), 4 * sig[2])
    assert sig[2] < 0.02 * abs(bg[2])
    tr = res.trajectory
    k = int(np.searchsorted(tr.t, 59.0))  # still standing
    b = tr.gyro_bias[k]
    # vertical (body z = down at level): within 10 % -- in fact to the white-noise limit
    assert abs(b[2] - bg[2]) < 0.1 * abs(bg[2])
    assert abs(b[2] - bg[2]) < 4 * tr.gyro_bias_sigma[k, 2]
    # horizontal: the Earth-rate observability limit with an unknown heading
    lim = horizontal_limit(LLA0[0])
    assert np.all(np.abs(b[:2] - bg[:2]) < 2.0 * math.sqrt(2.0) * lim)
    assert np.all(tr.gyro_bias_sigma[k, :2] > 0.5 * lim)
    assert res.diagnostics.standstills[0][0] == 0.0
    assert res.diagnostics.counters["standstills"] == 2


def test_zupt_zaru_during_the_stop_hold_velocity_and_bias(car):
    log, st, bg = car
    res = make_estimator("ekf").run(log.without_truth(), SlamnavConfig())
    c = res.diagnostics.counters
    assert c["zupt_used"] >= 30 and c["zaru_used"] >= 30
    assert c["zupt_rejected"] <= 1 and c["zaru_rejected"] <= 1
    off = make_estimator("ekf").run(log.without_truth(),
                                    SlamnavConfig(ekf=EkfConfig(standstill_updates=False)))
    assert off.diagnostics.counters["zupt_used"] == 0
    tr, tr0 = res.trajectory, off.trajectory
    m = (tr.t > STOP[0] + 1) & (tr.t < STOP[1] - 1)
    # during the stop the zero-velocity updates hold the speed below the GNSS velocity noise
    # (0.03 m/s) and below the filter's without them
    rms = float(np.sqrt(np.mean(np.sum(tr.vel_n[m, :2] ** 2, axis=1))))
    rms0 = float(np.sqrt(np.mean(np.sum(tr0.vel_n[m, :2] ** 2, axis=1))))
    assert rms < 0.015 and rms < 0.85 * rms0
    k = int(np.searchsorted(tr.t, STOP[1] - 0.5))
    assert abs(tr.gyro_bias[k, 2] - bg[2]) < 3 * DPH * 10


def _zaru_z(nav_q, par, w_raw, lat, layout):
    """z of the ZARU from the raw mean rate through the filter's own correction."""
    from slamnav.ins._kernels import correct_increment
    c = np.zeros(6)
    correct_increment(w_raw * 0.5, np.array([0.0, 0.0, -9.8]) * 0.5, 0.5, par, c)
    return zaru_zhr(lat, quat_to_dcm(nav_q), c[0:3] / 0.5, c[3:6] / 0.5, layout,
                    layout.n, 1e-10)[0]


def test_zaru_jacobian_matches_numerical_differentiation():
    layout = layout_of(EkfConfig(), car_log(duration_s=2.0)[0].meta.imu_noise)
    rng = np.random.default_rng(5)
    lat = 0.8
    q = quat_mul(rotvec_to_quat(np.array([0.05, -0.03, 1.1])), np.array([1.0, 0, 0, 0]))
    par = np.zeros(18)
    par[layout.par_index] = rng.normal(scale=1e-3, size=layout.par_index.size)
    w_raw = np.array([1e-3, -2e-3, 3e-3])
    z0 = _zaru_z(q, par, w_raw, lat, layout)
    c = np.zeros(6)
    from slamnav.ins._kernels import correct_increment
    correct_increment(w_raw * 0.5, np.array([0.0, 0.0, -9.8]) * 0.5, 0.5, par, c)
    _, H, _ = zaru_zhr(lat, quat_to_dcm(q), c[0:3] / 0.5, c[3:6] / 0.5, layout, layout.n, 1e-10)
    eps = 1e-7
    for i in range(3):  # attitude: R_est = Exp(dtheta) R_true
        d = np.zeros(3)
        d[i] = eps
        zi = _zaru_z(quat_mul(rotvec_to_quat(d), q), par, w_raw, lat, layout)
        np.testing.assert_allclose((zi - z0) / eps, H[:, 6 + i], atol=1e-9)
    for s, j in enumerate(layout.par_index):  # instrument state x = true - estimated parameter
        p2 = par.copy()
        p2[j] -= eps
        zi = _zaru_z(q, p2, w_raw, lat, layout)
        # H is first order in the instrument errors: the products with the scale factors
        # (|par| ~ 1e-3) are left out, as in every model of the filter
        h = H[:, 9 + s]
        np.testing.assert_allclose((zi - z0) / eps, h, atol=5e-3 * np.abs(h).max() + 1e-9)
    np.testing.assert_allclose(H[:, :6], 0.0)


@pytest.mark.parametrize("speed, zaru_applied", [(0.0, True), (40.0, False)])
def test_a_standstill_the_state_contradicts_gets_no_zero_rate_update(speed, zaru_applied):
    """A smooth straight flight in a GNSS outage looks still to the IMU alone (no vibration,
    |f| = g): the ZUPT is refused by the gate, and then the ZARU is not applied either."""
    from slamnav.ekf.standstill_updates import StandstillUpdater
    from slamnav.ekf.stepper import new_counters
    from slamnav.imu_presets import preset
    from slamnav.ins.standstill import Standstill
    cfg = EkfConfig()
    layout = layout_of(cfg, preset("tactical"))
    t = np.arange(0.0, 10.0, 0.01)
    dt = np.full(t.size, 0.01)
    dth = np.zeros((t.size, 3))
    dvel = np.tile([0.0, 0.0, -9.80 * 0.01], (t.size, 1))
    up = StandstillUpdater(t, dth, dvel, dt, (Standstill(0.0, 10.0),), 0, None, cfg, layout)
    nav = np.r_[math.radians(45.0), 0.0, 100.0, speed, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    P = np.diag(np.r_[np.full(3, 1.0), np.full(3, 0.1 ** 2), np.full(3, 1e-4), layout.sigma0[9:] ** 2,
                      layout.consider_sigma0 ** 2])
    counters, P0 = new_counters(), P.copy()
    up.update(int(up.k[0]), nav, np.zeros(layout.n_par), P, np.zeros(P.shape[0]), counters)
    assert counters["zupt_used"] == (1 if zaru_applied else 0)
    assert counters["zaru_used"] == (1 if zaru_applied else 0)
    assert counters["zaru_rejected"] == (0 if zaru_applied else 1)
    if not zaru_applied:
        assert np.array_equal(P, P0)
