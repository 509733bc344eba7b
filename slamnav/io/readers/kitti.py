"""The KITTI IMU and GPS text files shipped in the gtsam wheel (``gtsam/Data``).

- IMU ``KittiEquivBiasedImu.txt``: a header line ``Time dt accelX accelY accelZ omegaX omegaY
  omegaZ`` then space-separated rows: time (s), dt (s), specific force (m/s^2), angular rate
  (rad/s), in FLU axes (x forward, y left, z up). A row's ``dt`` is the time since the row above
  (``t_k - t_{k-1}`` to 1e-11 s in the wheel's file; the first row's is garbage): gtsam's
  ``IMUKittiExampleGPS`` integrates the row over the interval that ENDS at its stamp. The reader
  keeps each row at its own stamp (a point sample, the EKF's trapezoid convention). Measured on
  the graph's KITTI check (docs/graph.md): stamped at its interval's start (the graph's
  zero-order hold over ``[t_i, t_{i+1})``) the batch scores 0.7631 m instead of 0.7657 m, but the
  EKF on the whole log 14.2 m instead of 1.86 m (interval midpoints: 2.31 m), so the row stamp
  stays until that sensitivity of the EKF is understood.
- GPS ``KittiGps_converted.txt``: a header ``Time,X,Y,Z`` then comma-separated rows: X, Y, Z are
  local metres taken as east, north, up about ``origin_lla`` (manifest ``[gnss] origin_lla``,
  degrees/metres; default :data:`DEFAULT_ORIGIN_LLA_DEG`, Karlsruhe where KITTI was recorded: the
  file carries no geodetic origin, and the choice changes gravity and Earth rate by ~1e-5
  relative). The wheel's file has no sigmas: ``sigma_m`` (default :data:`DEFAULT_SIGMA_M`, the
  sqrt(0.07) m of gtsam's own ``IMUKittiExampleGPS.py``) is used for all three axes; no velocity.
  A file whose header is ``Time,X,Y,Z,sigma`` gives each fix its own 1-sigma (m, all three
  axes; > 0), which takes precedence over ``sigma_m`` (the files
  :func:`slamnav.eval.kitti_example.write_example_files` writes: the example's start-up
  position prior is a fix with 1 m).

Time system: the files' own seconds (the same clock in both files; not GPS time). Q is reported as
1 (the default of GnssFixes for files without a quality flag).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...geo import enu_to_lla
from .streams import (GnssStream, ImuStream, ReadOptions, check_imu_units, check_increasing,
                      check_time_range, split_float_epoch)
from .text import numeric_table, parse_text_file

CLOCK_KITTI = "kitti-gtsam-seconds"
DEFAULT_ORIGIN_LLA_DEG = (49.011, 8.424, 112.0)
DEFAULT_SIGMA_M = math.sqrt(0.07)


def _skip_header(lines: list[str], path, starts: str) -> int:
    for i, s in enumerate(lines):
        if s.strip():
            if s.strip().startswith(starts):
                return i + 1
            return i
    raise LogFormatError("empty file", path=path)


def read_kitti_imu(path: str | Path, opts: ReadOptions = ReadOptions()) -> ImuStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: _kitti_imu(path, lines, opts))


def _kitti_imu(path: Path, lines: list[str], opts: ReadOptions) -> ImuStream:
    start = _skip_header(lines, path, "Time")
    nums, data = numeric_table(path, lines, ncols=8, sep=None, start=start, min_rows=2)
    check_time_range(data[:, 0], path, nums)
    keep = check_increasing(data[:, 0], nums, path)
    data = data[keep]
    accel, gyro = data[:, 2:5], data[:, 5:8]
    check_imu_units(gyro, accel, str(path), nums[keep])
    t0, rel = split_float_epoch(data[:, 0])
    return ImuStream(t0_s=t0, t=rel, gyro=gyro, accel=accel, clock=CLOCK_KITTI,
                     source=str(path), axes="flu")


def read_kitti_gnss(path: str | Path, opts: ReadOptions = ReadOptions()) -> GnssStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: _kitti_gnss(path, lines, opts))


#: the header of a GPS file with a per-fix 1-sigma column
SIGMA_HEADER = "Time,X,Y,Z,sigma"


def _fix_sigmas(data: np.ndarray, nums: np.ndarray, path: Path, opts: ReadOptions) -> np.ndarray:
    """Per-fix position 1-sigma (m, n x 3): the file's ``sigma`` column, else one value."""
    n = len(data)
    if data.shape[1] == 5:
        bad = ~(np.isfinite(data[:, 4]) & (data[:, 4] > 0))
        if bad.any():
            raise LogFormatError(f"sigma must be > 0 m, got {data[bad, 4][0]!r}", path=path,
                                 line=int(nums[bad][0]))
        return np.repeat(data[:, 4:5], 3, axis=1)
    sigma = opts.sigma_m if opts.sigma_m is not None else DEFAULT_SIGMA_M
    return np.full((n, 3), float(sigma))


def _kitti_gnss(path: Path, lines: list[str], opts: ReadOptions) -> GnssStream:
    start = _skip_header(lines, path, "Time")
    has_sigma = start > 0 and lines[start - 1].strip().replace(" ", "") == SIGMA_HEADER
    nums, data = numeric_table(path, lines, ncols=5 if has_sigma else 4, sep=",", start=start)
    check_time_range(data[:, 0], path, nums)
    keep = check_increasing(data[:, 0], nums, path)
    data = data[keep]
    o = opts.origin_lla_deg or DEFAULT_ORIGIN_LLA_DEG
    if np.max(np.abs(data[:, 1:4])) > 1e6:
        raise LogFormatError("local coordinates beyond 1000 km from the origin", path=path)
    origin = np.array([math.radians(o[0]), math.radians(o[1]), float(o[2])])
    lla = enu_to_lla(data[:, 1:4], origin)
    n = len(data)
    t0, rel = split_float_epoch(data[:, 0])
    return GnssStream(t0_s=t0, t=rel, lla=lla, pos_sigma_n=_fix_sigmas(data, nums[keep], path, opts),
                      vel_n=np.full((n, 3), np.nan), vel_sigma_n=np.full((n, 3), np.nan),
                      quality=np.ones(n, np.int64), clock=CLOCK_KITTI, source=str(path))
