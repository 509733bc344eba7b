"""The trajectory CSV layout (units of docs/conventions.md) (``trajectory.csv``, ``truth.csv``).

First ten columns ``t,lat_deg,lon_deg,h_m,v_n,v_e,v_d,roll_deg,pitch_deg,yaw_deg``; then the
named extras where the trajectory has them: ``sd_n,sd_e,sd_d`` (m), ``sd_vn,sd_ve,sd_vd`` (m/s),
``sd_roll,sd_pitch,sd_yaw`` (deg), ``bg_x,bg_y,bg_z`` (deg/h), ``ba_x,ba_y,ba_z`` (mg) and their
sigmas ``sd_bg_*``, ``sd_ba_*``. ``t`` is on the log's clock (``t + time_ref_s``). Yaw is written in
[0, 360). Numbers are written in the shortest text that reads back to the same float64
(pyarrow's CSV writer, :mod:`slamnav.io.csv_table`), so a write/read round trip is exact to
float64 apart from the Euler <-> quaternion conversion.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import LogFormatError
from ..frames import euler_to_quat, quat_to_euler, wrap_pi
from ..types import Trajectory
from ..units import MPS2_TO_MG, RAD_TO_DEG, RPS_TO_DPH
from .csv_table import read_float_table, row_slices, write_csv_chunks, write_threads
from ..file_guards import MAX_TEXT_LOG_BYTES, check_regular_file, log_format_error

BASE_COLUMNS = ("t", "lat_deg", "lon_deg", "h_m", "v_n", "v_e", "v_d", "roll_deg", "pitch_deg",
                "yaw_deg")
#: (field of Trajectory, column names, scale from internal units to the column's unit)
EXTRA_GROUPS = (
    ("pos_sigma_n", ("sd_n", "sd_e", "sd_d"), 1.0),
    ("vel_sigma_n", ("sd_vn", "sd_ve", "sd_vd"), 1.0),
    ("att_sigma", ("sd_roll", "sd_pitch", "sd_yaw"), RAD_TO_DEG),
    ("gyro_bias", ("bg_x", "bg_y", "bg_z"), RPS_TO_DPH),
    ("accel_bias", ("ba_x", "ba_y", "ba_z"), MPS2_TO_MG),
    ("gyro_bias_sigma", ("sd_bg_x", "sd_bg_y", "sd_bg_z"), RPS_TO_DPH),
    ("accel_bias_sigma", ("sd_ba_x", "sd_ba_y", "sd_ba_z"), MPS2_TO_MG),
)


def trajectory_columns(tr: Trajectory) -> list[str]:
    """The column names of a trajectory's CSV (the extras it has)."""
    return list(BASE_COLUMNS) + [c for fname, names, _ in EXTRA_GROUPS
                                 if getattr(tr, fname) is not None for c in names]


def _blocks(tr: Trajectory, rows: slice, time_ref_s: float) -> list[np.ndarray]:
    """The values (boundary units) of the rows ``rows``, as (n, k) blocks in column order."""
    eul = quat_to_euler(tr.q_nb[rows])
    lla = tr.lla[rows]
    blocks = [
        (tr.t[rows] + time_ref_s)[:, None],
        np.degrees(lla[:, :2]), lla[:, 2:3], tr.vel_n[rows],
        np.degrees(eul[:, :2]), np.mod(np.degrees(eul[:, 2:3]), 360.0),
    ]
    for fname, _, scale in EXTRA_GROUPS:
        v = getattr(tr, fname)
        if v is not None:
            blocks.append(v[rows] * scale)
    return blocks


def trajectory_table(tr: Trajectory, time_ref_s: float = 0.0) -> tuple[list[str], np.ndarray]:
    """Columns and values (boundary units) of a trajectory, as written to CSV."""
    return trajectory_columns(tr), np.hstack(_blocks(tr, slice(None), time_ref_s))


def _chunk_columns(tr: Trajectory, cols: list[str], rows: slice, time_ref_s: float
                   ) -> dict[str, np.ndarray]:
    data = np.hstack(_blocks(tr, rows, time_ref_s))
    return {c: data[:, j] for j, c in enumerate(cols)}


def write_trajectory_csv(tr: Trajectory, path: str | Path, time_ref_s: float = 0.0) -> Path:
    """Write atomically, in row chunks computed one at a time (a long trajectory's table and
    text are never held whole). Returns the path."""
    cols, n = trajectory_columns(tr), len(tr.t)
    chunks = (_chunk_columns(tr, cols, sl, time_ref_s) for sl in row_slices(n))
    return write_csv_chunks(path, ",".join(cols), chunks, write_threads(n))


def read_trajectory_csv(path: str | Path, time_ref_s: float = 0.0, label: str = "", *,
                        partial: bool = False) -> Trajectory:
    """Read the layout back; ``t`` becomes relative to ``time_ref_s``. Malformed rows raise
    :class:`LogFormatError` with the file and line number. ``partial`` (a truth file): velocity
    and attitude may be ``nan`` (missing, not scored; :attr:`Trajectory.partial`); every other
    value must be finite. Plain numeric text is parsed by
    pyarrow (:func:`slamnav.io.csv_table.read_float_table`, correctly rounded); anything else by
    the line-by-line parser, which names the bad line."""
    path = Path(path)
    check_regular_file(path, MAX_TEXT_LOG_BYTES, log_format_error)
    try:
        with open(path, "rb") as fh:
            header = fh.readline().decode("utf-8")
            body = fh.read()
    except FileNotFoundError:
        raise LogFormatError("file not found", path=path) from None
    except UnicodeDecodeError:
        raise LogFormatError("not a text file", path=path) from None
    cols = [c.strip() for c in header.strip().split(",")]
    if tuple(cols[:10]) != BASE_COLUMNS:
        raise LogFormatError(f"header must start with {','.join(BASE_COLUMNS)}", path=path, line=1)
    ncol = len(cols)
    nan_ok = np.zeros(ncol, bool)
    nan_ok[4:10] = partial  # v_n..yaw_deg
    t_col, rest = read_float_table(body, ncol)  # plain numeric CSV (what the writer makes)
    if t_col is not None:
        data = np.column_stack([t_col, rest])
    else:  # anything else: the checked parser, which names the bad line
        try:
            lines = io.StringIO(body.decode("utf-8"), newline=None).readlines()
        except UnicodeDecodeError:
            raise LogFormatError("not a text file", path=path) from None
        data = _checked_parse(lines, ncol, path, nan_ok)
    n = len(data)
    if n == 0:
        raise LogFormatError("no data rows", path=path, line=2)
    d = np.diff(data[:, 0])
    if (d <= 0).any():
        k = int(np.argmax(d <= 0))
        raise LogFormatError("time does not increase", path=path, line=k + 3)
    idx = {c: j for j, c in enumerate(cols)}
    eul = np.radians(data[:, 7:10])
    eul[:, 2] = wrap_pi(eul[:, 2])
    kw = {}
    for fname, names, scale in EXTRA_GROUPS:
        if all(nm in idx for nm in names):
            kw[fname] = data[:, [idx[nm] for nm in names]] / scale
    return Trajectory(t=data[:, 0] - time_ref_s,
                      lla=np.column_stack([np.radians(data[:, 1:3]), data[:, 3]]),
                      vel_n=data[:, 4:7], q_nb=euler_to_quat(eul), label=label, partial=partial,
                      **kw)


def _values_ok(data: np.ndarray, nan_ok: np.ndarray) -> bool:
    """No infinity anywhere, no NaN outside the columns ``nan_ok`` allows."""
    return not (np.isinf(data).any() or np.isnan(data[:, ~nan_ok]).any())


def _checked_parse(lines: list[str], ncol: int, path: Path, nan_ok: np.ndarray) -> np.ndarray:
    data = np.empty((len(lines), ncol))
    n = 0
    for i, line in enumerate(lines):
        s = line.strip()
        if not s:
            continue
        parts = s.split(",")
        if len(parts) != ncol:
            raise LogFormatError(f"expected {ncol} fields, got {len(parts)}", path=path, line=i + 2)
        try:
            row = [float(p) for p in parts]
        except ValueError:
            raise LogFormatError(f"not a number in {s[:60]!r}", path=path, line=i + 2) from None
        if not _values_ok(np.array([row]), nan_ok):
            raise LogFormatError("non-finite value", path=path, line=i + 2)
        data[n] = row
        n += 1
    return data[:n]
