"""NMEA 0183 GNSS logs (via pynmea2): positions from GGA, dates from RMC/ZDA, sigmas from GST.

- GGA: UTC time of day, latitude/longitude (ddmm.mmmm, hemisphere), fix quality, MSL altitude and
  the geoid separation (ellipsoidal height = altitude + separation; a warning when the
  separation is missing). Quality -> RTKLIB Q: 4 RTK fixed -> 1, 5 RTK float -> 2, 9 SBAS -> 3,
  2 DGPS -> 4, 1 and 3 -> 5; 0 invalid, 6 dead reckoning, 7 manual and 8 simulated are dropped.
- GST at the same time of day: the latitude, longitude and altitude error 1-sigmas (m) as the
  north, east and down sigmas; without GST the sigmas are "not given" (the manifest's
  ``sigma_m`` or its per-Q default).
- RMC or ZDA: the UTC date; every GGA takes the date of the latest dated sentence before it (the
  first one when none precedes), and the time of day rolling over midnight advances it.
- Velocity: NMEA has only horizontal speed and course (RMC/VTG), no vertical velocity: none is
  imported.

Talker ids (GP, GN, GL, ...) are ignored; other sentence types are skipped. Every line must be a
valid sentence with a correct checksum (a bad one raises LogFormatError with its line).

Time system: UTC, converted to GPS seconds by adding the leap seconds in force.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from . import gpstime
from .streams import (CLOCK_GPST, GnssStream, ReadOptions, check_gnss_units, check_increasing,
                      check_latlon_range, split_epoch)
from .text import iter_data_lines, parse_text_file

log = logging.getLogger(__name__)

_GGA_Q = {4: 1, 5: 2, 9: 3, 2: 4, 1: 5, 3: 5}


def _tod(s: str, path, line) -> tuple[int, float]:
    """``hhmmss.sss`` -> (whole seconds of day, fraction)."""
    if len(s) < 6 or not (s[:6].isascii() and s[:6].isdigit()):
        raise LogFormatError(f"bad UTC time {s[:20]!r}", path=path, line=line)
    hh, mm, ss = int(s[0:2]), int(s[2:4]), s[4:]
    try:
        sec, frac = gpstime.split_seconds(ss)
    except ValueError:
        raise LogFormatError(f"bad UTC time {s[:20]!r}", path=path, line=line) from None
    if not (hh < 24 and mm < 60 and sec < 61):
        raise LogFormatError(f"UTC time {s[:20]!r} out of range", path=path, line=line)
    return hh * 3600 + mm * 60 + sec, frac


def _angle(v: str, hemi: str, width: int, path, line) -> float:
    """``dddmm.mmmm`` + hemisphere -> signed degrees."""
    try:
        x = float(v)
    except ValueError:
        raise LogFormatError(f"bad coordinate {v[:20]!r}", path=path, line=line) from None
    if not (0 <= x < 100 * (90 if width == 2 else 180) + 60) or hemi not in ("N", "S", "E", "W"):
        raise LogFormatError(f"bad coordinate {v[:20]!r} {hemi[:3]!r}", path=path, line=line)
    deg = int(x // 100)
    minutes = x - 100 * deg
    if minutes >= 60:
        raise LogFormatError(f"minutes >= 60 in {v[:20]!r}", path=path, line=line)
    d = deg + minutes / 60.0
    return -d if hemi in ("S", "W") else d


def _num(v: str, what: str, path, line) -> float:
    try:
        x = float(v)
    except ValueError:
        raise LogFormatError(f"bad {what} {v[:20]!r}", path=path, line=line) from None
    if not np.isfinite(x):
        raise LogFormatError(f"non-finite {what}", path=path, line=line)
    return x


def read_nmea(path: str | Path, opts: ReadOptions = ReadOptions()) -> GnssStream:
    path = Path(path)
    return parse_text_file(path, lambda lines: _nmea(path, lines, opts))


def _nmea(path: Path, lines: list[str], opts: ReadOptions) -> GnssStream:
    import pynmea2

    dates: list[tuple[int, int]] = []  # (line, days since the GPS epoch)
    ggas: list[tuple[int, int, float, float, float, float, int, bool]] = []
    gst: dict[int, tuple[float, float, float]] = {}
    for lineno, s in iter_data_lines(lines, ("#", "%")):
        try:
            msg = pynmea2.parse(s, check=True)
        except (pynmea2.ParseError, ValueError, TypeError, AttributeError, IndexError) as e:
            raise LogFormatError(f"not a valid NMEA sentence ({type(e).__name__})", path=path,
                                 line=lineno) from None
        kind, f = msg.sentence_type, list(msg.data)
        if kind == "GGA":
            if len(f) < 11:
                raise LogFormatError("GGA with too few fields", path=path, line=lineno)
            if not f[5].strip() or not f[5].isdigit() or int(f[5]) not in _GGA_Q:
                continue  # invalid / dead-reckoning / manual / simulated fix
            if not f[1] or not f[3]:
                continue
            tod, frac = _tod(f[0], path, lineno)
            lat = _angle(f[1], f[2], 2, path, lineno)
            lon = _angle(f[3], f[4], 3, path, lineno)
            check_latlon_range(lat, lon, path, lineno)
            alt = _num(f[8], "altitude", path, lineno)
            has_sep = bool(f[10].strip())
            sep = _num(f[10], "geoid separation", path, lineno) if has_sep else 0.0
            ggas.append((lineno, tod, frac, lat, lon, alt + sep, _GGA_Q[int(f[5])], has_sep))
        elif kind == "GST" and len(f) >= 8 and all(x.strip() for x in f[5:8]):
            tod, frac = _tod(f[0], path, lineno)
            sig = tuple(_num(x, "GST sigma", path, lineno) for x in f[5:8])
            if min(sig) < 0:
                raise LogFormatError("negative GST sigma", path=path, line=lineno)
            gst[round((tod + frac) * 1000)] = sig
        elif kind in ("RMC", "ZDA"):
            try:
                if kind == "RMC":
                    if len(f) < 9 or not f[8].strip():
                        continue
                    d = f[8]
                    day, month, year = int(d[0:2]), int(d[2:4]), 2000 + int(d[4:6])
                    if year >= 2080:
                        year -= 100
                else:
                    if len(f) < 4 or not f[3].strip():
                        continue
                    day, month, year = int(f[1]), int(f[2]), int(f[3])
                days = gpstime.calendar_to_gps_seconds(year, month, day, 0, 0, 0) // 86400
            except (ValueError, IndexError, OverflowError):
                raise LogFormatError(f"bad {kind} date", path=path, line=lineno) from None
            dates.append((lineno, days))
    if not ggas:
        raise LogFormatError("no GGA sentence with a valid fix", path=path)
    if not dates:
        raise LogFormatError("no date: the log needs RMC or ZDA sentences", path=path)
    whole, frac, nums, lla, q, sig = [], [], [], [], [], []
    di, day = 0, dates[0][1]
    prev_tod = None
    for lineno, tod, fr, lat, lon, h, qq, has_sep in ggas:
        advanced = False
        while di < len(dates) and dates[di][0] < lineno:
            advanced = advanced or dates[di][1] != day
            day = dates[di][1]
            di += 1
        if prev_tod is not None and tod < prev_tod - 43200 and not advanced:
            day += 1  # midnight without a dated sentence in between
        prev_tod = tod
        utc = day * 86400 + tod
        whole.append(utc + gpstime.gps_minus_utc(utc))
        frac.append(fr)
        nums.append(lineno)
        lla.append((lat, lon, h))
        q.append(qq)
        sig.append(gst.get(round((tod + fr) * 1000), (np.nan, np.nan, np.nan)))
    if not all(g[7] for g in ggas):
        log.warning("%s: GGA without geoid separation: heights are above the geoid (MSL), not "
                    "the ellipsoid", path)
    t0, t = split_epoch(np.asarray(whole), np.asarray(frac))
    keep = check_increasing(t, np.asarray(nums), path)
    lla_deg = np.asarray(lla)[keep]
    n = len(keep)
    s = np.asarray(sig, float)[keep]
    s[~(s > 0)] = np.nan
    check_gnss_units(lla_deg, None, str(path), np.asarray(nums)[keep], (s,))
    return GnssStream(t0_s=t0, t=t[keep],
                      lla=np.column_stack([np.radians(lla_deg[:, :2]), lla_deg[:, 2]]),
                      pos_sigma_n=s, vel_n=np.full((n, 3), np.nan),
                      vel_sigma_n=np.full((n, 3), np.nan),
                      quality=np.asarray(q, np.int64)[keep], clock=CLOCK_GPST, source=str(path))
