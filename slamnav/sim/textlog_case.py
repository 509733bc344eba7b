"""The whole-process benchmark's log: a real car log's size as the text files a logger leaves.

``long_flight`` cut to 510 s with a consumer-MEMS IMU at 100 Hz and GNSS position + velocity at
4 Hz (no landmarks), written as an EuRoC IMU CSV, an RTKLIB ``.pos`` and a manifest by
:func:`slamnav.io.text_log.write_text_log` (the size of issue 13's car log: 51k IMU rows, a
5 MB CSV, about 2000 fixes).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..imu_presets import preset
from ..io.atomic import atomic_path
from ..io.kfgins import write_kfgins_inputs
from ..io.text_log import write_text_log
from .scenario import LandmarksSpec, Scenario
from .scenario_io import load_scenario, scenario_path
from .simulate import simulate

#: GPS seconds of the first sample (2025-08-27 00:00:00 GPST)
GPS_START_S = 1_440_288_000
IMU_GRADE = "consumer-mems"


def car_size_scenario(imu_rate_hz: float = 100.0, gnss_rate_hz: float = 4.0) -> Scenario:
    sc = load_scenario(scenario_path("long_flight"))
    return dataclasses.replace(
        sc, name="car_size_text_log", landmarks=LandmarksSpec(),
        imu=dataclasses.replace(sc.imu, rate_hz=imu_rate_hz, grade=IMU_GRADE, belief=None),
        gnss=dataclasses.replace(sc.gnss, rate_hz=gnss_rate_hz, outages=()))


def write_car_size_log(out_dir, *, seed: int = 0, duration_s: float = 510.0) -> Path:
    """Simulate and write the log; returns the manifest's path."""
    log = simulate(car_size_scenario(), seed=seed, duration_s=duration_s)
    return write_text_log(log, out_dir, gps_start_s=GPS_START_S, noise_preset=IMU_GRADE)


def write_car_size_case(out_dir, *, kfgins: bool = False, seed: int = 0,
                        duration_s: float = 510.0) -> Path:
    """The log of :func:`write_car_size_log`, plus its truth (``truth.npz``: GPS seconds ``t``,
    ``lla`` in rad, rad, m) and, with ``kfgins``, the same log in KF-GINS's input formats in
    ``kfgins/`` (:mod:`slamnav.io.kfgins`); returns the manifest's path."""
    log = simulate(car_size_scenario(), seed=seed, duration_s=duration_s)
    out = Path(out_dir)
    manifest = write_text_log(log, out, gps_start_s=GPS_START_S, noise_preset=IMU_GRADE)
    with atomic_path(out / "truth.npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, t=log.truth.t + GPS_START_S, lla=log.truth.lla)
    if kfgins:
        write_kfgins_inputs(log, out / "kfgins", gps_start_s=GPS_START_S, noise=preset(IMU_GRADE))
    return manifest
