"""A synthetic ground-vehicle log for the standstill / gating tests: a level car that stands,
drives (turning only while it moves), stops and drives again, with an exact IMU (the
simulator's :func:`slamnav.sim.imu_synth.ideal_imu`) plus constant biases, white noise and a
road vibration while it moves (without one, uniform motion and rest are the same to an IMU), and
GNSS fixes of the truth with noise."""

from __future__ import annotations

import math

import numpy as np

from slamnav import frames, geo
from slamnav.sim.imu_synth import ideal_imu
from slamnav.sim.plan import smootherstep
from slamnav.sim.truth import TruthState
from slamnav.types import FlightLog, FlightMeta, GnssFixes, ImuNoiseSpec, ImuSamples, Trajectory

DPH = math.pi / 180.0 / 3600.0
LLA0 = np.array([math.radians(45.0), math.radians(7.0), 250.0])


def _speed(t, ramps):
    """Sum of smootherstep ramps ``(t_start, duration, delta_speed)``: speed and its rate."""
    s = np.zeros_like(t)
    sd = np.zeros_like(t)
    for t0, T, dv in ramps:
        x = np.clip((t - t0) / T, 0.0, 1.0)
        s += dv * smootherstep(x)
        sd += dv * 30.0 * x * x * (1.0 - x) ** 2 / T
    return s, sd


def truth_state(t, ramps, yaw0_deg=30.0) -> TruthState:
    s, sd = _speed(t, ramps)
    kappa = 0.01 * np.sin(0.05 * t)  # curvature, 1/m: the car turns only while it moves
    yaw_rate = kappa * s
    dt = np.diff(t)
    yaw = math.radians(yaw0_deg) + np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * dt)])
    cy, sy = np.cos(yaw), np.sin(yaw)
    v_n = np.column_stack([s * cy, s * sy, np.zeros_like(t)])
    a_n = np.column_stack([sd * cy - s * yaw_rate * sy, sd * sy + s * yaw_rate * cy, np.zeros_like(t)])
    lla = np.empty((t.size, 3))
    lla[0] = LLA0
    for k in range(1, t.size):  # trapezoid on the geodetic rates
        r0 = np.array(geo.lla_rates(lla[k - 1, 0], lla[k - 1, 2], v_n[k - 1]))
        r1 = np.array(geo.lla_rates(lla[k - 1, 0], lla[k - 1, 2], v_n[k]))
        lla[k] = lla[k - 1] + 0.5 * (r0 + r1) * dt[k - 1]
    rpy = np.column_stack([np.zeros_like(t), np.zeros_like(t), yaw])
    R_nb = frames.euler_to_dcm(rpy)
    w_nb = np.column_stack([np.zeros_like(t), np.zeros_like(t), yaw_rate])
    return TruthState(t, lla, v_n, a_n, rpy, R_nb, w_nb)


def car_log(seed=0, *, duration_s=160.0, rate_hz=100.0, gnss_hz=5.0,
            ramps=((60.0, 10.0, 10.0), (100.0, 8.0, -10.0), (125.0, 8.0, 8.0)),
            gyro_bias_dph=(120.0, -150.0, 600.0), accel_bias_mg=(3.0, -2.0, 4.0),
            spec_gyro_bias_dph=50.0, gnss_sigma_m=0.02, outage=None, accel_fault=None,
            idle_vibration=False):
    """``(log, truth_state, true gyro bias rad/s)``. The noise spec claims ``spec_gyro_bias_dph``
    (a data-sheet figure well below the true bias, as on the real car log of issue 14).
    ``outage``: (t0, t1) without fixes; ``accel_fault``: (t0, t1, m/s^2 on body x) added to
    the accelerometer (drives the state off during an outage); ``idle_vibration``: an idling
    engine shakes the IMU while the car stands (31 Hz / 29 Hz, 0.5 m/s^2, 0.6 deg/s)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    st = truth_state(t, ramps)
    w, f = ideal_imu(st)
    # road vibration while moving (17 Hz / 23 Hz, zero mean over each cycle: mm/s in velocity)
    on = np.minimum(np.hypot(st.v_n[:, 0], st.v_n[:, 1]) / 1.0, 1.0)[:, None]
    f = f + on * 0.1 * np.sin(2 * math.pi * 17.0 * t)[:, None] * np.array([1.0, 0.7, 1.3])
    w = w + on * 0.005 * np.sin(2 * math.pi * 23.0 * t)[:, None] * np.array([1.0, 1.2, 0.8])
    if idle_vibration:
        idle = 1.0 - on
        f = f + idle * 0.5 * np.sin(2 * math.pi * 31.0 * t)[:, None] * np.array([0.8, 1.0, 1.2])
        w = w + idle * 0.0105 * np.sin(2 * math.pi * 29.0 * t)[:, None] * np.array([1.0, 0.7, 0.9])
    noise = ImuNoiseSpec.from_boundary_units(
        gyro_arw_deg_per_sqrt_h=0.24, accel_vrw_mps_per_sqrt_h=0.059,
        gyro_bias_sigma_deg_per_h=spec_gyro_bias_dph, accel_bias_sigma_mg=10.0,
        bias_corr_time_s=300.0)
    bg = np.array(gyro_bias_dph) * DPH
    w = w + bg + rng.normal(scale=noise.gyro_arw * math.sqrt(rate_hz), size=w.shape)
    f = f + np.array(accel_bias_mg) * 1e-3 * 9.80665 + rng.normal(
        scale=noise.accel_vrw * math.sqrt(rate_hz), size=f.shape)
    if accel_fault is not None:
        a0, a1, amp = accel_fault
        f[(t >= a0) & (t < a1), 0] += amp
    k = np.arange(0, t.size, int(round(rate_hz / gnss_hz)))
    if outage is not None:
        k = k[(t[k] < outage[0]) | (t[k] >= outage[1])]
    m = k.size
    d = rng.normal(scale=gnss_sigma_m, size=(m, 3))
    lla = geo.ned_offset_to_lla(st.lla[k], d)
    vel = st.v_n[k] + rng.normal(scale=0.03, size=(m, 3))
    gnss = GnssFixes(t[k], lla, np.full((m, 3), gnss_sigma_m), vel, np.full((m, 3), 0.03))
    truth = Trajectory(t, st.lla, st.v_n, frames.dcm_to_quat(st.R_nb), label="truth")
    log = FlightLog(FlightMeta("car", noise), ImuSamples(t, w, f), gnss, truth=truth)
    return log, st, bg
