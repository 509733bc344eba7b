"""Speed of the EKF: real-time factor of the forward filter (and RTS) at 200 Hz.

Usage::

    .venv/bin/python scripts/bench_ekf.py [--scenario long_flight] [--hours 1] [--states paper25]

With ``--scenario NAME`` the flight comes from the simulator (datasets/NAME.toml); without it (or
when the scenario file does not exist) a synthetic hour (``slamnav.sim.straight_flight``): a constant-velocity
flight (100 m/s north-east) whose ideal IMU outputs follow from the navigation equations, with
tactical-grade white noise, and 5 Hz GNSS position + velocity. The numba kernels are compiled
(or loaded from the cache) by a short warm-up run first, so the figure is the steady-state cost.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.sim.straight_flight import straight_flight_log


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
        log = straight_flight_log(args.hours)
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
