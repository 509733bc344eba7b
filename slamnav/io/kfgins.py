"""Write a :class:`FlightLog` in the input formats of KF-GINS (i2Nav-WHU's C++ loosely coupled
GNSS/INS EKF, GPL-3), for the whole-process comparison of ``scripts/bench_process.py``.

Written from the formats its README documents (no code of it is used):

- the IMU text file: GPS seconds of week, then the X-Y-Z angle increments (rad) and velocity
  increments (m/s) over the interval that ends at that time, body forward-right-down;
- the GNSS position file: seconds of week, latitude and longitude (deg), ellipsoidal height
  (m), the position 1-sigma north-east-down (m);
- the YAML configuration: file paths, the IMU rate, the processing interval, the initial state
  (position deg/deg/m, NED velocity, roll-pitch-yaw deg) and its 1-sigmas, the IMU noise
  (deg/sqrt(h), m/s/sqrt(h), deg/h, mGal, ppm, correlation time in hours) and the antenna lever
  arm (m, forward-right-down).

slamnav's IMU samples are instantaneous values; the increment over the interval that ends at a
sample is the trapezoid of the two samples that bound it, ``(x[k-1] + x[k]) / 2 * dt`` (its
average rate is the second-order-accurate value at the interval's midpoint, where slamnav's
KF-GINS reader, ``slamnav.io.readers.kfgins``, stamps it back). The first row only opens the
first interval (its increment: the first sample over the nominal interval).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from ..errors import SlamnavError
from ..frames import quat_to_euler
from ..types import FlightLog, ImuNoiseSpec
from ..units import MGAL_TO_MPS2, RAD_TO_DEG, RATIO_TO_PPM, RPS_TO_DPH
from .atomic import atomic_path, write_text_atomic
from .readers.gpstime import SECONDS_PER_WEEK

#: a random-walk bias (infinite correlation time) as KF-GINS's Gauss-Markov time, hours
RANDOM_WALK_CORR_H = 1e6


@dataclasses.dataclass(frozen=True)
class KfginsInputs:
    """The files written: the configuration (KF-GINS's one argument) and its output folder."""

    config: Path
    output_dir: Path
    start_sow: float


def _sow(t: np.ndarray, gps_start_s: int) -> np.ndarray:
    return (gps_start_s % SECONDS_PER_WEEK) + np.asarray(t, float)


def _write_rows(path: Path, rows: np.ndarray) -> Path:
    """Whitespace-separated rows, 17 significant digits (exact float64), written atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savetxt(fh, rows, fmt="%.17g")
    return path


def write_imu_increments(log: FlightLog, path: Path, gps_start_s: int) -> Path:
    imu = log.imu
    dt = np.diff(imu.t, prepend=imu.t[0] - 1.0 / imu.rate_hz)[:, None]

    def increments(x: np.ndarray) -> np.ndarray:
        mean = np.vstack([x[:1], 0.5 * (x[:-1] + x[1:])])
        return mean * dt

    return _write_rows(path, np.column_stack([_sow(imu.t, gps_start_s), increments(imu.gyro),
                                              increments(imu.accel)]))


def write_gnss_positions(log: FlightLog, path: Path, gps_start_s: int) -> Path:
    g = log.gnss
    return _write_rows(path, np.column_stack([_sow(g.t, gps_start_s), np.degrees(g.lla[:, :2]),
                                              g.lla[:, 2], g.pos_sigma_n]))


def imu_noise_section(spec: ImuNoiseSpec) -> dict:
    """KF-GINS's ``imunoise`` in its units (the spec's turn-on bias becomes the initial bias
    sigma, see :func:`initial_sigmas`)."""
    corr_h = (RANDOM_WALK_CORR_H if math.isinf(spec.bias_corr_time_s)
              else spec.bias_corr_time_s / 3600.0)

    def three(x: float) -> list[float]:
        return [float(x)] * 3

    return {
        "arw": three(spec.gyro_arw * RAD_TO_DEG * 60.0),  # rad/sqrt(s) -> deg/sqrt(h)
        "vrw": three(spec.accel_vrw * 60.0),  # m/s/sqrt(s) -> m/s/sqrt(h)
        "gbstd": three(spec.gyro_bias_sigma * RPS_TO_DPH),
        "abstd": three(spec.accel_bias_sigma / MGAL_TO_MPS2),
        "gsstd": three(spec.gyro_scale_sigma * RATIO_TO_PPM),
        "asstd": three(spec.accel_scale_sigma * RATIO_TO_PPM),
        "corrtime": float(corr_h),
    }


def initial_sigmas(spec: ImuNoiseSpec) -> dict:
    """The initial IMU-error sigmas: the total (turn-on and in-run) bias, the scale factors."""
    gb = math.hypot(spec.gyro_bias_sigma, spec.gyro_bias_turn_on_sigma) * RPS_TO_DPH
    ab = math.hypot(spec.accel_bias_sigma, spec.accel_bias_turn_on_sigma) / MGAL_TO_MPS2
    return {"initbgstd": [gb] * 3, "initbastd": [ab] * 3,
            "initsgstd": [spec.gyro_scale_sigma * RATIO_TO_PPM] * 3,
            "initsastd": [spec.accel_scale_sigma * RATIO_TO_PPM] * 3}


def initial_state(log: FlightLog) -> dict:
    """The initial state: the truth at the first IMU sample (KF-GINS aligns from the given
    state only), with the first fix's position sigma, 0.1 m/s and (0.5, 0.5, 2) deg."""
    tr = log.truth
    i = int(np.searchsorted(tr.t, log.imu.t[0]))
    rpy = np.degrees(quat_to_euler(tr.q_nb[i]))
    return {
        "initpos": [float(np.degrees(tr.lla[i, 0])), float(np.degrees(tr.lla[i, 1])),
                    float(tr.lla[i, 2])],
        "initvel": [float(v) for v in tr.vel_n[i]],
        "initatt": [float(a) for a in rpy],
        "initgyrbias": [0.0] * 3, "initaccbias": [0.0] * 3,
        "initgyrscale": [0.0] * 3, "initaccscale": [0.0] * 3,
        "initposstd": [float(s) for s in log.gnss.pos_sigma_n[0]],
        "initvelstd": [0.1] * 3,
        "initattstd": [0.5, 0.5, 2.0],
    }


def write_kfgins_inputs(log: FlightLog, out_dir, *, gps_start_s: int,
                        noise: ImuNoiseSpec) -> KfginsInputs:
    """``imu.txt``, ``gnss.txt``, ``kf-gins.yaml`` and an empty ``output/`` in ``out_dir``;
    ``noise`` is the IMU belief (the one the slamnav run is given, e.g. the manifest's preset)."""
    if log.truth is None or log.gnss is None:
        raise SlamnavError("a KF-GINS input needs the truth (its initial state) and GNSS fixes")
    out = Path(out_dir)
    (out / "output").mkdir(parents=True, exist_ok=True)
    imu_path = write_imu_increments(log, out / "imu.txt", gps_start_s)
    gnss_path = write_gnss_positions(log, out / "gnss.txt", gps_start_s)
    start = float(_sow(log.imu.t[:1], gps_start_s)[0])
    config = {
        "imupath": str(imu_path), "gnsspath": str(gnss_path), "outputpath": str(out / "output"),
        "imudatalen": 7, "imudatarate": int(round(log.imu.rate_hz)),
        "starttime": start, "endtime": -1,
        **initial_state(log), **initial_sigmas(noise), "imunoise": imu_noise_section(noise),
        "antlever": [float(x) for x in log.meta.lever_arm_b],
    }
    path = out / "kf-gins.yaml"
    write_text_atomic(path, yaml.safe_dump(config, default_flow_style=None, sort_keys=False))
    return KfginsInputs(config=path, output_dir=out / "output", start_sow=start)
