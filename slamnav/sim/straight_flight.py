"""A synthetic straight flight whose ideal IMU outputs follow from the navigation equations
(the long-run EKF benchmark ``scripts/bench_ekf.py`` and the hour-long filter test): the position
is the LLA rates integrated by an adaptive ODE solver, the rates and specific force those of a
constant NED velocity on the rotating Earth."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .. import geo
from ..imu_presets import preset
from ..types import FlightLog, FlightMeta, GnssFixes, ImuSamples, Trajectory


def straight_flight_log(hours: float, rate: float = 200.0, seed: int = 0) -> FlightLog:
    """``hours`` of constant-velocity flight (70 m/s north, 70 m/s east, level, body axes = NED)
    at ``rate`` Hz from 45 deg N, 10 deg E, 1000 m, with tactical-grade white noise only, and
    5 Hz GNSS position + velocity (1.5/1.5/3 m, 0.05/0.05/0.1 m/s); with its truth."""
    rng = np.random.default_rng(seed)
    noise = preset("tactical")
    n = int(hours * 3600 * rate) + 1
    t = np.arange(n) / rate
    v = np.array([70.0, 70.0, 0.0])
    lla0 = np.array([math.radians(45.0), math.radians(10.0), 1000.0])
    # position: the lla rates integrated by an adaptive ODE solver (dense output at every sample)
    sol = solve_ivp(lambda _t, y: geo.lla_rates(y[0], y[2], v), (0.0, float(t[-1])), lla0,
                    rtol=1e-11, atol=1e-11, dense_output=True)
    lla = sol.sol(t).T
    w_ie = geo.earth_rate_n(lla[:, 0])
    w_in = w_ie + geo.transport_rate_n(lla[:, 0], lla[:, 2], v)
    f = np.cross(w_ie + w_in, v) - geo.gravity_n(lla[:, 0], lla[:, 2])  # body = NED frame
    gyro = w_in + rng.normal(scale=noise.gyro_arw * math.sqrt(rate), size=(n, 3))
    accel = f + rng.normal(scale=noise.accel_vrw * math.sqrt(rate), size=(n, 3))
    kg = np.arange(0, n, int(rate / 5))
    sig_p = np.array([1.5, 1.5, 3.0])
    sig_v = np.array([0.05, 0.05, 0.1])
    pos = geo.ned_offset_to_lla(lla[kg], rng.normal(size=(kg.size, 3)) * sig_p)
    vel = v + rng.normal(size=(kg.size, 3)) * sig_v
    gnss = GnssFixes(t[kg], pos, np.tile(sig_p, (kg.size, 1)), vel, np.tile(sig_v, (kg.size, 1)))
    meta = FlightMeta(name="synthetic-hour", imu_noise=noise, provenance="slamnav.sim.straight_flight")
    truth = Trajectory(t, lla, np.tile(v, (n, 1)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
                       label="truth")  # body axes = NED throughout
    return FlightLog(meta, ImuSamples(t, gyro, accel), gnss, truth=truth)
