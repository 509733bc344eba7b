"""EuRoC / ASL IMU CSV (``imu0/data.csv``).

Layout: a header line starting with ``#``, then rows
``timestamp_ns, w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]`` in the IMU's *own* axes (the
manifest's ``axes`` or ``R_body_imu`` says how they sit in the body).

Time system: ``timestamp_ns`` is taken as GPS time in nanoseconds since the GPS epoch
(1980-01-06 00:00:00 GPST, no leap seconds), the convention of slamnav's real logs. Files on
another clock (the original EuRoC sequences use a UTC Unix clock) need ``time_offset_s`` in the
manifest to be combined with GNSS: the manifest refuses streams whose spans do not overlap.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from .streams import CLOCK_GPST, ImuStream, ReadOptions, check_imu_units, check_increasing
from .text import iter_data_lines, parse_floats, parse_text_file, split_fields

NS = 1_000_000_000


def read_euroc_imu(path: str | Path, opts: ReadOptions = ReadOptions()) -> ImuStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: _euroc_imu(path, lines, opts))


def _euroc_imu(path: Path, lines: list[str], opts: ReadOptions) -> ImuStream:
    nums, whole, frac, vals = [], [], [], []
    for lineno, s in iter_data_lines(lines, ("#",)):
        f = split_fields(s, ",")
        if len(f) != 7:
            raise LogFormatError(f"expected 7 fields (timestamp_ns, 3 gyro, 3 accel), got {len(f)}",
                                 path=path, line=lineno)
        ts = f[0]
        if not (ts.isascii() and ts.isdigit()):
            raise LogFormatError(f"timestamp must be integer nanoseconds, got {ts[:30]!r}",
                                 path=path, line=lineno)
        ns = int(ts)
        vals.append(parse_floats(f[1:], path, lineno))
        whole.append(ns // NS)
        frac.append((ns % NS) / NS)
        nums.append(lineno)
    if len(nums) < 2:
        raise LogFormatError(f"needs at least 2 IMU rows, found {len(nums)}", path=path)
    if max(whole) > 2**62 // NS:
        raise LogFormatError("timestamp out of range", path=path)
    w = np.asarray(whole, np.int64)
    t0 = int(w[0])
    t = (w - t0).astype(float) + np.asarray(frac)
    lines_a = np.asarray(nums)
    keep = check_increasing(t, lines_a, path)
    data = np.asarray(vals)[keep]
    gyro, accel = data[:, 0:3], data[:, 3:6]
    check_imu_units(gyro, accel, str(path), lines_a[keep])
    return ImuStream(t0_s=t0, t=t[keep], gyro=gyro, accel=accel, clock=CLOCK_GPST,
                     source=str(path), axes=None)
