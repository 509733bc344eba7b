"""KF-GINS text files (i2Nav-WHU/KF-GINS), whitespace or comma separated, no header.

- IMU: ``t, dtheta_x, dtheta_y, dtheta_z [rad], dvel_x, dvel_y, dvel_z [m/s]``: angle and velocity
  *increments* over the interval ending at ``t``, body FRD. They are converted to average rates
  (``dtheta / dt``, ``dvel / dt``) stamped at the interval's midpoint, the second-order-accurate
  instant of an average; the first row only starts the first interval.
- GNSS: ``t, lat_deg, lon_deg, h_m, sd_n, sd_e, sd_d`` (7 columns), optionally followed by
  ``v_n, v_e, v_d [m/s], sd_vn, sd_ve, sd_vd`` (13 columns). Heights ellipsoidal.

Time system: KF-GINS stamps are GPS seconds of week. With ``gps_week`` in the manifest they become
GPS seconds; stamps of 604800 or more are taken as GPS seconds already. Otherwise the stream is on
the "seconds of week" clock and combines only with another such stream. The files carry no
quality flag: Q is reported as 1 (the default of GnssFixes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from .gpstime import SECONDS_PER_WEEK
from .streams import (CLOCK_GPST, GnssStream, ImuStream, ReadOptions, check_gnss_units,
                      check_imu_units, check_increasing, check_latlon_range, check_time_range,
                      split_float_epoch)
from .text import numeric_table, parse_text_file

CLOCK_SOW = "gps-seconds-of-week"


def _sep(lines: list[str]) -> str | None:
    for s in lines:
        s = s.strip()
        if s and not s.startswith(("#", "%")):
            return "," if "," in s else None
    return None


def _clock(t: np.ndarray, opts: ReadOptions, path) -> tuple[int, np.ndarray, str]:
    if opts.gps_week is not None:
        if float(t.max()) >= SECONDS_PER_WEEK:
            raise LogFormatError("gps_week is given but the stamps are not seconds of week "
                                 f"(max {t.max():.3f} >= {SECONDS_PER_WEEK})", path=path)
        t0 = int(np.floor(t[0]))
        return opts.gps_week * SECONDS_PER_WEEK + t0, t - t0, CLOCK_GPST
    t0, rel = split_float_epoch(t)
    return t0, rel, (CLOCK_GPST if float(t.min()) >= SECONDS_PER_WEEK else CLOCK_SOW)


def read_kfgins_imu(path: str | Path, opts: ReadOptions = ReadOptions()) -> ImuStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: _kfgins_imu(path, lines, opts))


def _kfgins_imu(path: Path, lines: list[str], opts: ReadOptions) -> ImuStream:
    nums, data = numeric_table(path, lines, ncols=7, sep=_sep(lines), min_rows=3)
    check_time_range(data[:, 0], path, nums)
    keep = check_increasing(data[:, 0], nums, path, drop_duplicates=True)
    nums, data = nums[keep], data[keep]
    if len(data) < 3:
        raise LogFormatError("needs at least 3 IMU rows with distinct times", path=path)
    t_end = data[:, 0]
    dt = np.diff(t_end)
    with np.errstate(over="ignore", invalid="ignore"):
        gyro = data[1:, 1:4] / dt[:, None]
        accel = data[1:, 4:7] / dt[:, None]
    t_mid = t_end[:-1] + 0.5 * dt
    if not (np.isfinite(gyro).all() and np.isfinite(accel).all()):
        raise LogFormatError("increments over too short intervals", path=path)
    t0, rel, clock = _clock(t_mid, opts, path)
    check_imu_units(gyro, accel, str(path), nums[1:])
    return ImuStream(t0_s=t0, t=rel, gyro=gyro, accel=accel, clock=clock, source=str(path),
                     axes="frd")


def read_kfgins_gnss(path: str | Path, opts: ReadOptions = ReadOptions()) -> GnssStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: _kfgins_gnss(path, lines, opts))


def _kfgins_gnss(path: Path, lines: list[str], opts: ReadOptions) -> GnssStream:
    nums, data = numeric_table(path, lines, ncols=(7, 13), sep=_sep(lines))
    check_time_range(data[:, 0], path, nums)
    for k in range(len(data)):
        check_latlon_range(data[k, 1], data[k, 2], path, int(nums[k]))
    sig_cols = [4, 5, 6] + ([10, 11, 12] if data.shape[1] == 13 else [])
    neg = (data[:, sig_cols] < 0).any(axis=1)
    if neg.any():
        raise LogFormatError("negative sigma", path=path, line=int(nums[np.argmax(neg)]))
    keep = check_increasing(data[:, 0], nums, path)
    data, nums = data[keep], nums[keep]
    n = len(data)
    sig = data[:, 4:7].copy()
    sig[sig == 0] = np.nan
    if data.shape[1] == 13:
        vel = data[:, 7:10].copy()
        vsig = data[:, 10:13].copy()
        vsig[vsig == 0] = np.nan
    else:
        vel = np.full((n, 3), np.nan)
        vsig = np.full((n, 3), np.nan)
    check_gnss_units(data[:, 1:4], vel, str(path), nums, (sig, vsig))
    t0, rel, clock = _clock(data[:, 0], opts, path)
    lla = np.column_stack([np.radians(data[:, 1:3]), data[:, 3]])
    return GnssStream(t0_s=t0, t=rel, lla=lla, pos_sigma_n=sig, vel_n=vel, vel_sigma_n=vsig,
                      quality=np.ones(n, np.int64), clock=clock, source=str(path))
