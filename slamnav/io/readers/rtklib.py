"""RTKLIB solution files (``.pos``), position format lat/lon/height in degrees.

Layout: header lines starting with ``%``; the last of them names the columns, e.g.
``%  GPST  latitude(deg) longitude(deg) height(m) Q ns sdn(m) sde(m) sdu(m) sdne(m) sdeu(m)
sdun(m) age(s) ratio [vn(m/s) ve(m/s) vu(m/s) sdvn sdve sdvu sdvne sdveu sdvun]``.
Rows without a column header are taken in that standard order (14 or 23 values after time).

Time systems (the first column's name): ``GPST`` calendar ``YYYY/MM/DD hh:mm:ss.sss`` (RTKLIB's
default) or GPS ``week tow``; ``UTC`` and ``JST`` (UTC+9) calendar times are converted to GPST by
adding the leap seconds. The result is on the GPS-seconds clock.

Used: lat/lon/height (ellipsoidal unless the header says geodetic, then a warning), the quality
flag Q (1 fix, 2 float, 3 SBAS, 4 DGPS, 5 single, 6 PPP) and the 1-sigmas ``sdn, sde, sdu``
(sdu is the down sigma as well); velocities ``vn, ve, vu`` (up: down = -vu) with ``sdvn, sdve,
sdvu`` where present. A zero sigma means "not given" (NaN here; the manifest substitutes a
default per Q). The covariance terms sdne/sdeu/sdun, age and ratio are read but not used.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from . import gpstime
from .streams import (CLOCK_GPST, GnssStream, ReadOptions, check_gnss_units, check_increasing,
                      check_latlon_range)
from .text import iter_data_lines, parse_floats, parse_text_file

log = logging.getLogger(__name__)

_STD_COLS = ("latitude(deg)", "longitude(deg)", "height(m)", "Q", "ns", "sdn(m)", "sde(m)",
             "sdu(m)", "sdne(m)", "sdeu(m)", "sdun(m)", "age(s)", "ratio")
_VEL_COLS = ("vn(m/s)", "ve(m/s)", "vu(m/s)", "sdvn", "sdve", "sdvu", "sdvne", "sdveu", "sdvun")
_TIME_SYSTEMS = ("GPST", "UTC", "JST")
_UNSUPPORTED = {"x-ecef(m)": "ECEF x/y/z", "e-baseline(m)": "ENU baseline",
                "latitude(d'\")": "deg/min/sec"}


def _header(lines: list[str], path) -> tuple[str | None, list[str] | None, bool]:
    """(time system, value column names, geodetic-height flag) from the ``%`` header."""
    tsys, cols, geodetic = None, None, False
    for i, line in enumerate(lines):
        s = line.strip()
        if not s.startswith("%"):
            if s:
                break
            continue
        body = s.lstrip("%").strip()
        if "geodetic" in body.lower() and "height" in body.lower():
            geodetic = True
        toks = body.split()
        if toks and toks[0] in _TIME_SYSTEMS and len(toks) > 1:
            for key, what in _UNSUPPORTED.items():
                if key in toks:
                    raise LogFormatError(f"RTKLIB position format {what} is not supported: "
                                         "write the solution as lat/lon/height in degrees",
                                         path=path, line=i + 1)
            tsys, cols = toks[0], toks[1:]
    return tsys, cols, geodetic


def _time(tok0: str, tok1: str, tsys: str, path, line: int) -> tuple[int, float]:
    """Whole GPS seconds and fraction of a row's time columns."""
    try:
        if "/" in tok0:
            y, mo, d = (int(x) for x in tok0.split("/"))
            hh, mm, ss = tok1.split(":")
            sec, frac = gpstime.split_seconds(ss)
            if tsys == "GPST":
                return gpstime.calendar_to_gps_seconds(y, mo, d, int(hh), int(mm), sec), frac
            whole = gpstime.calendar_to_gps_seconds(y, mo, d, int(hh), int(mm), sec)
            if tsys == "JST":
                whole -= 9 * 3600
            return whole + gpstime.gps_minus_utc(whole), frac
        week = int(tok0)
        sow_whole, frac = gpstime.split_seconds(tok1)
        if not (0 <= week < 10000 and sow_whole < gpstime.SECONDS_PER_WEEK):
            raise ValueError("week/tow out of range")
        return week * gpstime.SECONDS_PER_WEEK + sow_whole, frac
    except (ValueError, OverflowError) as e:
        raise LogFormatError(f"bad time {tok0} {tok1!s}: {e}", path=path, line=line) from None


def read_rtklib_pos(path: str | Path, opts: ReadOptions = ReadOptions()) -> GnssStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: parse_pos_lines(path, lines, opts))


def parse_pos_lines(path: Path, lines: list[str], opts: ReadOptions) -> GnssStream:
    tsys, cols, geodetic = _header(lines, path)
    if tsys is None:
        tsys = "GPST"
    if geodetic:
        log.warning("%s: heights are geodetic (above the geoid), not ellipsoidal: the solution "
                    "will be offset vertically by the geoid undulation", path)
    if cols is not None:
        for need in ("latitude(deg)", "longitude(deg)", "height(m)", "Q"):
            if need not in cols:
                raise LogFormatError(f"column {need!r} missing from the RTKLIB header", path=path)
    idx = None if cols is None else {c: j for j, c in enumerate(cols)}
    nums, whole, frac, rows = [], [], [], []
    for lineno, s in iter_data_lines(lines, ("%", "#")):
        toks = s.split()
        if idx is None:
            if len(toks) - 2 not in (len(_STD_COLS), len(_STD_COLS) + len(_VEL_COLS)):
                raise LogFormatError(f"expected {2 + len(_STD_COLS)} or "
                                     f"{2 + len(_STD_COLS) + len(_VEL_COLS)} fields (no column "
                                     f"header), got {len(toks)}", path=path, line=lineno)
            cols = list(_STD_COLS) + (list(_VEL_COLS) if len(toks) - 2 > len(_STD_COLS) else [])
            idx = {c: j for j, c in enumerate(cols)}
        if len(toks) != 2 + len(cols):
            raise LogFormatError(f"expected {2 + len(cols)} fields as the header names, got "
                                 f"{len(toks)}", path=path, line=lineno)
        w, f = _time(toks[0], toks[1], tsys, path, lineno)
        vals = parse_floats(toks[2:], path, lineno)
        check_latlon_range(vals[idx["latitude(deg)"]], vals[idx["longitude(deg)"]], path, lineno)
        q = vals[idx["Q"]]
        if q != int(q) or not 0 <= q <= 7:
            raise LogFormatError(f"quality flag Q must be an integer 0..7, got {q}", path=path,
                                 line=lineno)
        for c in ("sdn(m)", "sde(m)", "sdu(m)", "sdvn", "sdve", "sdvu"):
            if c in idx and vals[idx[c]] < 0:
                raise LogFormatError(f"negative sigma {c} = {vals[idx[c]]}", path=path, line=lineno)
        nums.append(lineno)
        whole.append(w)
        frac.append(f)
        rows.append(vals)
    if not rows:
        raise LogFormatError("no solution rows", path=path)
    data = np.asarray(rows)
    w = np.asarray(whole, np.int64)
    t0 = int(w[0])
    t = (w - t0).astype(float) + np.asarray(frac)
    q = data[:, idx["Q"]].astype(np.int64)
    keep = q > 0  # Q=0: no solution
    if (~keep).any():
        log.info("%s: %d rows with Q=0 (no solution) skipped", path, int((~keep).sum()))
    lines_a = np.asarray(nums)
    sel = np.flatnonzero(keep)
    sel = sel[check_increasing(t[sel], lines_a[sel], path)]
    data, t, q = data[sel], t[sel], q[sel]

    def col(name):
        return data[:, idx[name]] if name in idx else np.full(len(t), np.nan)

    lla_deg = np.column_stack([col("latitude(deg)"), col("longitude(deg)"), col("height(m)")])
    sig = np.column_stack([col("sdn(m)"), col("sde(m)"), col("sdu(m)")])
    sig[sig == 0] = np.nan
    if all(c in idx for c in _VEL_COLS[:3]):
        vel = np.column_stack([col("vn(m/s)"), col("ve(m/s)"), -col("vu(m/s)")])
        vsig = np.column_stack([col("sdvn"), col("sdve"), col("sdvu")])
        vsig[vsig == 0] = np.nan
    else:
        vel = np.full((len(t), 3), np.nan)
        vsig = np.full((len(t), 3), np.nan)
    check_gnss_units(lla_deg, vel, str(path), lines_a[sel], (sig, vsig))
    lla = np.column_stack([np.radians(lla_deg[:, :2]), lla_deg[:, 2]])
    if not math.isfinite(float(np.abs(lla).sum())):
        raise LogFormatError("non-finite position", path=path)
    return GnssStream(t0_s=t0, t=t, lla=lla, pos_sigma_n=sig, vel_n=vel, vel_sigma_n=vsig,
                      quality=q, clock=CLOCK_GPST, source=str(path))
