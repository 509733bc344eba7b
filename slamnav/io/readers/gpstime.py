"""GPS time (GPST) arithmetic for the readers and exporters.

slamnav's clock for real logs is *GPS seconds*: seconds since the GPS epoch 1980-01-06 00:00:00
GPST, continuous, leap seconds NOT applied (GPST runs ahead of UTC by the leap seconds inserted
since 1980: 18 s since 2017-01-01). Conversions here keep whole seconds as Python ints and the
fraction apart, so a 1.4e9-second stamp never loses sub-microsecond precision.

- GPST calendar ``YYYY/MM/DD hh:mm:ss.sss`` (RTKLIB's default) <-> GPS seconds: pure calendar
  arithmetic, no leap seconds.
- UTC calendar -> GPS seconds: add the leap seconds in force at that UTC instant (table below,
  IERS Bulletin C; valid until the next announced leap second).
- GPS week + seconds of week -> GPS seconds: ``week * 604800 + sow``.
"""

from __future__ import annotations

import datetime as _dt
import math

GPS_EPOCH = _dt.datetime(1980, 1, 6)
SECONDS_PER_WEEK = 604800
_EPOCH_ORD = GPS_EPOCH.toordinal()

#: UTC instants (start of day) from which GPST - UTC took the given value (seconds)
_LEAPS = (
    ((1981, 7, 1), 1), ((1982, 7, 1), 2), ((1983, 7, 1), 3), ((1985, 7, 1), 4),
    ((1988, 1, 1), 5), ((1990, 1, 1), 6), ((1991, 1, 1), 7), ((1992, 7, 1), 8),
    ((1993, 7, 1), 9), ((1994, 7, 1), 10), ((1996, 1, 1), 11), ((1997, 7, 1), 12),
    ((1999, 1, 1), 13), ((2006, 1, 1), 14), ((2009, 1, 1), 15), ((2012, 7, 1), 16),
    ((2015, 7, 1), 17), ((2017, 1, 1), 18),
)
_LEAP_UTC_S = tuple(((_dt.date(*d).toordinal() - _EPOCH_ORD) * 86400, n) for d, n in _LEAPS)


def calendar_to_gps_seconds(year: int, month: int, day: int, hour: int, minute: int,
                            second: int) -> int:
    """Whole GPS seconds of a GPST calendar time (no leap seconds). Raises ValueError on an
    impossible date or time (second may be 60 only as a UTC leap second; rejected here)."""
    if not (0 <= hour < 24 and 0 <= minute < 60 and 0 <= second < 60):
        raise ValueError(f"time of day {hour:02d}:{minute:02d}:{second:02d} out of range")
    days = _dt.date(year, month, day).toordinal() - _EPOCH_ORD
    return days * 86400 + hour * 3600 + minute * 60 + second


def gps_minus_utc(utc_seconds_since_gps_epoch: float) -> int:
    """Leap seconds GPST - UTC in force at a UTC instant (given as UTC seconds since
    1980-01-06 00:00:00 UTC)."""
    n = 0
    for start, value in _LEAP_UTC_S:
        if utc_seconds_since_gps_epoch >= start:
            n = value
    return n


def utc_calendar_to_gps_seconds(year: int, month: int, day: int, hour: int, minute: int,
                                second: int) -> int:
    """Whole GPS seconds of a UTC calendar time (leap seconds added)."""
    utc = calendar_to_gps_seconds(year, month, day, hour, minute, second)
    return utc + gps_minus_utc(utc)


def unix_utc_to_gps_seconds(unix_s: float) -> float:
    """UTC Unix time (seconds since 1970-01-01 UTC) -> GPS seconds."""
    utc = unix_s - 315964800.0  # 1970-01-01 -> 1980-01-06
    return utc + gps_minus_utc(utc)


def split_seconds(text: str) -> tuple[int, float]:
    """``"39.749"`` -> ``(39, 0.749)`` exactly as written (no binary rounding of the whole part).
    Raises ValueError for anything but a plain non-negative decimal."""
    s = text.strip()
    digits = s.replace(".", "", 1)
    if not s or not (digits.isascii() and digits.isdigit()):
        raise ValueError(f"not a seconds field: {text!r}")
    whole, _, frac = s.partition(".")
    return int(whole), (float("0." + frac) if frac else 0.0)


def gps_seconds_to_calendar(gps_s: float, decimals: int = 3) -> str:
    """GPS seconds -> GPST calendar ``YYYY/MM/DD hh:mm:ss.sss`` rounded to ``decimals``
    (the rounding carries into minutes, hours and days correctly)."""
    if not math.isfinite(gps_s):
        raise ValueError("non-finite GPS time")
    scale = 10 ** decimals
    ticks = round(gps_s * scale)
    whole, frac = divmod(ticks, scale)
    days, sod = divmod(whole, 86400)
    d = _dt.date.fromordinal(_EPOCH_ORD + days)
    hh, rem = divmod(sod, 3600)
    mm, ss = divmod(rem, 60)
    sec = f"{ss:02d}" + (f".{frac:0{decimals}d}" if decimals > 0 else "")
    return f"{d.year:04d}/{d.month:02d}/{d.day:02d} {hh:02d}:{mm:02d}:{sec}"


def describe_span(t0_abs: float, t1_abs: float, clock: str) -> str:
    """A human-readable span: GPS seconds plus the GPST calendar for GPS clocks."""
    text = f"[{t0_abs:.3f}, {t1_abs:.3f}] s"
    if clock == "gpst" and 0 <= t0_abs < 1e10 and 0 <= t1_abs < 1e10:
        text += f" (GPST {gps_seconds_to_calendar(t0_abs)} .. {gps_seconds_to_calendar(t1_abs)})"
    return text
