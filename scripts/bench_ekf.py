"""Speed of the EKF: real-time factor of the forward filter (and RTS) at 200 Hz.

Usage::

    .venv/bin/python scripts/bench_ekf.py [--scenario long_flight] [--hours 1] [--states paper25]

With ``--scenario NAME`` the flight comes from the simulator (datasets/NAME.toml); without it (or
when the scenario file does not exist) a synthetic hour is built here: a constant-velocity
flight (100 m/s north-east) whose ideal IMU outputs follow from the navigation equations, with
tactical-grade white noise, and 5 Hz GNSS position + velocity. The numba kernels are compiled
(or loaded from the cache) by a short warm-up run first, so the figure is the steady-state cost.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.imu_presets import preset
from slamnav.types import FlightLog, FlightMeta, GnssFixes, ImuSamples, Trajectory


def synthetic_log(hours: float, rate: float = 200.0, seed: int = 0) -> FlightLog:
    rng = np.random.default_rng(seed)
    noise = preset("tactical")
    n = int(hours * 3600 * rate) + 1
    t = np.arange(n) / rate
    v = np.array([70.0, 70.0, 0.0])
    lla0 = np.array([math.radians(45.0), math.radians(10.0), 1000.0])
    # position: the lla rates integrated by an adaptive ODE solver (dense output at every sample)
    from scipy.integrate import solve_ivp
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
    meta = FlightMeta(name="synthetic-hour", imu_noise=noise, provenance="scripts/bench_ekf.py")
    truth = Trajectory(t, lla, np.tile(v, (n, 1)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
                       label="truth")  # body axes = NED throughout
    return FlightLog(meta, ImuSamples(t, gyro, accel), gnss, truth=truth)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=None)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--states", default="paper25")
    ap.add_argument("--estimators", default="ekf,ekf-rts")
    ap.add_argument("--cov-rate-hz", type=float, default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
    log = None
    if args.scenario:
        from slamnav.sim import load_scenario, scenario_path, simulate
        p = scenario_path(args.scenario)
        if Path(p).exists():
            log = simulate(load_scenario(p), seed=0)
    if log is None:
        log = synthetic_log(args.hours)
    log = log.without_truth()
    t_build = time.perf_counter() - t0
    ekf_kw = {"states": args.states}
    if args.cov_rate_hz:
        ekf_kw["cov_rate_hz"] = args.cov_rate_hz
    cfg = SlamnavConfig(ekf=EkfConfig(**ekf_kw))
    warm = log.replace(imu=log.imu.slice(0.0, 30.0))
    make_estimator("ekf").run(warm, cfg)  # compile / load the numba cache
    print(f"log: {log.meta.name}, {len(log.imu)} IMU samples at {log.imu.rate_hz:.0f} Hz, "
          f"{log.duration_s:.0f} s, {len(log.gnss)} GNSS fixes (built in {t_build:.1f} s)")
    print(f"states: {args.states}")
    print(f"{'estimator':10s} {'wall_s':>8s} {'x_realtime':>11s} {'samples/s':>11s}")
    for name in args.estimators.split(","):
        t1 = time.perf_counter()
        res = make_estimator(name).run(log, cfg)
        w = time.perf_counter() - t1
        assert np.isfinite(res.trajectory.lla).all()
        print(f"{name:10s} {w:8.2f} {log.duration_s / w:11.0f} {len(log.imu) / w:11.0f}")


if __name__ == "__main__":
    main()
