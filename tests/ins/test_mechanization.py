"""Strapdown mechanization: analytic cases and the simulator's perfect-IMU round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slamnav import frames, geo
from slamnav.ins.mechanization import (ImuErrorParams, NavState, increments_from_rates,
                                       mechanize, mechanize_rates)
from slamnav.resources import shipped_path


def _errors(out, lla, v, R):
    dp = geo.lla_diff_to_ned(out[:, 0:3], lla)
    dv = out[:, 3:6] - v
    da = frames.attitude_error_n(frames.quat_to_dcm(out[:, 6:10]), R)
    return np.abs(dp).max(), np.abs(dv).max(), np.degrees(np.abs(da).max())


def test_stationary_on_rotating_earth():
    """At rest the gyros see only the Earth rate and the accelerometers minus normal gravity:
    10 minutes at 200 Hz stay put (numerical round-off only)."""
    lla = np.array([math.radians(61.0), 0.2, 250.0])
    R = frames.euler_to_dcm(np.radians([4.0, -3.0, 230.0]))
    n = 200 * 600
    t = np.arange(n) / 200.0
    w = np.tile(R.T @ geo.earth_rate_n(lla[0]), (n, 1))
    f = np.tile(R.T @ -geo.gravity_n(lla[0], lla[2]), (n, 1))
    out = mechanize_rates(NavState(lla, np.zeros(3), frames.dcm_to_quat(R)), t, w, f)
    dp, dv, da = _errors(out, lla, np.zeros(3), R)
    assert dp < 1e-4 and dv < 1e-6 and da < 1e-7


@pytest.mark.parametrize("lat0_deg,v_ned", [(30.0, (80.0, 0.0, 0.0)), (70.0, (0.0, 120.0, 0.0)),
                                             (-45.0, (150.0, -150.0, -5.0))])
def test_constant_velocity_flight(lat0_deg, v_ned):
    """Constant NED velocity (along a meridian, along a parallel at high latitude, diagonal
    climbing) with the attitude held level and north-pointing: the IMU outputs follow from the
    navigation equations; the truth comes from an independent ODE solver."""
    v = np.array(v_ned, float)
    lla0 = np.array([math.radians(lat0_deg), 0.1, 1000.0])
    sol = solve_ivp(lambda _t, y: geo.lla_rates(y[0], y[2], v), (0.0, 300.0), lla0,
                    rtol=1e-12, atol=1e-12, dense_output=True)
    rate = 100.0
    t = np.arange(0.0, 300.0 + 1e-9, 1.0 / rate)
    lla = sol.sol(t).T
    w_in = geo.earth_rate_n(lla[:, 0]) + geo.transport_rate_n(lla[:, 0], lla[:, 2], v)
    # body frame = NED (R_nb = I): omega_ib_b = w_in; f = (2 w_ie + w_en) x v - g
    w_ie = geo.earth_rate_n(lla[:, 0])
    f = np.cross(w_ie + w_in, v) - geo.gravity_n(lla[:, 0], lla[:, 2])
    # the NED frame rotates with w_in, so a body fixed to it has R_nb = I throughout
    out = mechanize_rates(NavState(lla0, v, np.array([1.0, 0, 0, 0])), t, w_in, f)
    R = np.broadcast_to(np.eye(3), (t.size, 3, 3))
    dp, dv, da = _errors(out, lla, np.broadcast_to(v, (t.size, 3)), R)
    assert dp < 0.05 and dv < 1e-3 and da < 1e-4


def test_increments_and_rates_agree():
    rng = np.random.default_rng(3)
    t = np.cumsum(np.full(500, 0.005))
    w = rng.normal(scale=0.1, size=(500, 3))
    f = rng.normal(scale=1.0, size=(500, 3)) + [0, 0, -9.8]
    nav0 = NavState(np.array([0.8, 0.1, 10.0]), np.array([10.0, 0.0, 0.0]), np.array([1.0, 0, 0, 0]))
    for method in ("trapezoid", "rectangular"):
        a = mechanize_rates(nav0, t, w, f, method=method)
        b = mechanize(nav0, *increments_from_rates(t, w, f, method))
        np.testing.assert_array_equal(a, b)
    dth, dvel, dt = increments_from_rates(t, w, f, "rectangular")
    np.testing.assert_allclose(dth[1:], w[1:] * 0.005, rtol=1e-9)
    assert dt[0] == 0 and np.all(dth[0] == 0)


def test_imu_error_correction_is_inverted():
    """Samples corrupted by the documented measurement model and mechanized with the same
    parameters reproduce the clean solution."""
    lla = np.array([math.radians(50.0), 0.0, 100.0])
    R = frames.euler_to_dcm(np.radians([2.0, 1.0, 30.0]))
    n = 2000
    t = np.arange(n) / 200.0
    w = np.tile(R.T @ geo.earth_rate_n(lla[0]), (n, 1))
    f = np.tile(R.T @ -geo.gravity_n(lla[0], lla[2]), (n, 1))
    e = ImuErrorParams(gyro_bias=np.array([1e-4, -2e-4, 3e-4]), gyro_scale=np.array([1e-3, 0, -1e-3]),
                       accel_bias=np.array([0.01, -0.02, 0.03]), accel_scale=np.array([5e-4, 0, 1e-3]),
                       accel_misalign=np.array([1e-3, -2e-3, 5e-4]), gyro_gdep=np.array([1e-6, 2e-6, -3e-6]))
    fx, fy = f[:, 0], f[:, 1]
    mis = np.column_stack([np.zeros(n), e.accel_misalign[2] * fx,
                           e.accel_misalign[0] * fx - e.accel_misalign[1] * fy])
    wm = (1 + e.gyro_scale) * w + e.gyro_bias + e.gyro_gdep * f / 9.80665
    fm = (1 + e.accel_scale) * f + e.accel_bias + mis
    nav0 = NavState(lla, np.zeros(3), frames.dcm_to_quat(R))
    out = mechanize_rates(nav0, t, wm, fm, imu_errors=e, method="rectangular")
    raw = mechanize_rates(nav0, t, wm, fm, method="rectangular")
    dp, dv, da = _errors(out, lla, np.zeros(3), R)
    # the correction is first order (misalignment/g-terms use the measured f): second-order
    # residuals ~ 1e-3 * 0.03 m/s^2 give ~1.5 mm in 10 s; uncorrected: metres
    assert dp < 5e-3 and dv < 1e-3 and da < 1e-5
    assert _errors(raw, lla, np.zeros(3), R)[0] > 100 * dp


def _perfect_log(duration_s):
    from slamnav.sim import loads_scenario, simulate
    txt = shipped_path("long_flight.toml").read_text()
    assert 'grade = "tactical"' in txt
    txt = txt.replace('grade = "tactical"', 'grade = "perfect"\nsaturation = false')
    return simulate(loads_scenario(txt), seed=0, duration_s=duration_s)


def _round_trip(duration_s):
    log = _perfect_log(duration_s)
    tr = log.truth
    out = mechanize_rates(NavState(tr.lla[0], tr.vel_n[0], tr.q_nb[0]), log.imu.t, log.imu.gyro,
                          log.imu.accel)
    return _errors(out, tr.lla, tr.vel_n, tr.R_nb)


def test_perfect_imu_round_trip_short():
    dp, dv, da = _round_trip(200.0)  # straight, 180 deg turn, climb at 200 Hz
    assert dp < 0.05 and da < 0.002


@pytest.mark.slow
def test_perfect_imu_round_trip_10min():
    dp, dv, da = _round_trip(600.0)
    assert dp < 1.0 and da < 0.01
