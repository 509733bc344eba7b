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
from ..csv_table import read_float_table
from .streams import CLOCK_GPST, ImuStream, ReadOptions, check_imu_units, check_increasing
from .text import (iter_data_lines, parse_floats, parse_text_file, read_text_bytes,
                   split_comment_header, split_fields)

NS = 1_000_000_000


def read_euroc_imu(path: str | Path, opts: ReadOptions = ReadOptions()) -> ImuStream:
    path = Path(path)
    raw = read_text_bytes(path)
    rows = _fast_rows(raw)
    if rows is None:
        rows = parse_text_file(path, lambda lines: parse_rows(lines, path), raw=raw)
    nums, ns, data = rows
    if len(nums) < 2:
        raise LogFormatError(f"needs at least 2 IMU rows, found {len(nums)}", path=path)
    whole, rem = np.divmod(ns, NS)
    if int(whole.max()) > 2**62 // NS:
        raise LogFormatError("timestamp out of range", path=path)
    t0 = int(whole[0])
    t = (whole - t0).astype(float) + rem / NS
    keep = check_increasing(t, nums, path)
    data = data[keep]
    gyro, accel = data[:, 0:3], data[:, 3:6]
    check_imu_units(gyro, accel, str(path), nums[keep])
    return ImuStream(t0_s=t0, t=t[keep], gyro=gyro, accel=accel, clock=CLOCK_GPST,
                     source=str(path), axes=None)


def _fast_rows(raw: bytes):
    """(line numbers, int64 ns, (N, 6) values) by pyarrow for a clean file, else ``None``."""
    split = split_comment_header(raw, b"#")
    if split is None:
        return None
    n_header, body = split
    ns, vals = read_float_table(body, 7, first_int64=True)
    if ns is None or (ns < 0).any():
        return None
    return np.arange(len(ns), dtype=np.int64) + n_header + 1, ns, vals


def parse_rows(lines: list[str], path: Path):
    nums, stamps, vals = [], [], []
    for lineno, s in iter_data_lines(lines, ("#",)):
        f = split_fields(s, ",")
        if len(f) != 7:
            raise LogFormatError(f"expected 7 fields (timestamp_ns, 3 gyro, 3 accel), got {len(f)}",
                                 path=path, line=lineno)
        ts = f[0]
        if not (ts.isascii() and ts.isdigit()):
            raise LogFormatError(f"timestamp must be integer nanoseconds, got {ts[:30]!r}",
                                 path=path, line=lineno)
        if len(ts) > 19 or int(ts) >= 2**63:
            raise LogFormatError("timestamp out of range", path=path, line=lineno)
        vals.append(parse_floats(f[1:], path, lineno))
        stamps.append(int(ts))
        nums.append(lineno)
    return (np.asarray(nums, np.int64), np.asarray(stamps, np.int64),
            np.asarray(vals, float).reshape(len(vals), 6))
