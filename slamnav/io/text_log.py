"""Write a :class:`FlightLog` as the text files a real logger leaves: an EuRoC IMU CSV, an RTKLIB
``.pos`` solution and a dataset manifest that names them (the inverse of the manifest reader).

It turns a simulated flight into a "real" log of any size, for whole-process benchmarks and
tests of the readers. Times: the log's ``t`` plus ``gps_start_s`` are GPS seconds; the IMU is
written in body FRD axes (``axes = "frd"``), the GNSS fixes with their NED sigmas and
velocities (RTKLIB's ``vu`` is up), quality Q from the fixes (1 where they have none).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import tomli_w

from ..errors import SlamnavError
from ..types import FlightLog, GnssFixes, ImuSamples
from .atomic import write_text_atomic
from .csv_table import write_csv_table
from .exporters import write_rtklib_rows

EUROC_HEADER = ("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]")
_NS = 1_000_000_000


def write_euroc_imu(imu: ImuSamples, path, gps_start_s: int) -> Path:
    """EuRoC CSV: integer GPS nanoseconds, gyro rad/s, accel m/s^2 (shortest round-trip text)."""
    ts_ns = np.int64(gps_start_s) * _NS + np.rint(imu.t * 1e9).astype(np.int64)
    cols = {"ts": ts_ns}
    for j, ax in enumerate("xyz"):
        cols[f"w{ax}"] = imu.gyro[:, j]
    for j, ax in enumerate("xyz"):
        cols[f"a{ax}"] = imu.accel[:, j]
    return write_csv_table(path, EUROC_HEADER, cols)


def write_gnss_pos(gnss: GnssFixes, path, gps_start_s: int) -> Path:
    """RTKLIB ``.pos`` (lat/lon/height, GPST calendar, with velocities) of the fixes."""
    q = np.ones(len(gnss), np.int64) if gnss.quality is None else np.asarray(gnss.quality)
    return write_rtklib_rows(path, gnss.t + gps_start_s, gnss.lla, gnss.pos_sigma_n, gnss.vel_n,
                             gnss.vel_sigma_n, q, program="slamnav text_log")


def write_text_log(log: FlightLog, out_dir, *, gps_start_s: int, noise_preset: str) -> Path:
    """``imu.csv`` + ``gnss.pos`` + ``flight.toml`` in ``out_dir``; returns the manifest's path.
    ``noise_preset`` is the IMU noise preset the manifest declares."""
    if log.gnss is None:
        raise SlamnavError("a text log needs GNSS fixes (the manifest's clock comes from both)")
    if np.isnan(log.gnss.vel_n).any():
        raise SlamnavError("every GNSS fix needs a velocity to be written as RTKLIB .pos")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_euroc_imu(log.imu, out / "imu.csv", gps_start_s)
    write_gnss_pos(log.gnss, out / "gnss.pos", gps_start_s)
    manifest = {
        "name": log.meta.name,
        "description": f"text export of {log.meta.name} ({log.meta.provenance})",
        "imu": {"path": "imu.csv", "format": "euroc", "axes": "frd",
                "noise": {"preset": noise_preset}},
        "gnss": {"path": "gnss.pos", "format": "rtklib-pos",
                 "lever_arm_m": [float(x) for x in log.meta.lever_arm_b], "use_velocity": True},
    }
    path = out / "flight.toml"
    write_text_atomic(path, tomli_w.dumps(manifest))
    return path
