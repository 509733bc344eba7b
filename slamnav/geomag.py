"""The Earth's magnetic field from the World Magnetic Model (:mod:`pygeomag`): the field vector
in NED and the declination, for the simulator's magnetometer and the estimators' heading."""

from __future__ import annotations

import logging
import math
from datetime import datetime, timedelta, timezone

import numpy as np

log = logging.getLogger(__name__)

NT_TO_GAUSS = 1e-5
#: the year assumed for the WMM when neither the configuration nor the log gives a date
DEFAULT_YEAR = 2025.5
#: GPS time 0 (1980-01-06) in UTC; leap seconds are irrelevant at the field's time scale
_GPS_EPOCH = datetime(1980, 1, 6, tzinfo=timezone.utc)


def wmm_field_n(lat_rad: float, lon_rad: float, h_m: float, date_year: float) -> np.ndarray:
    """The WMM main field (gauss, NED) at a geodetic position and decimal year."""
    from pygeomag import GeoMag
    r = GeoMag().calculate(glat=math.degrees(lat_rad), glon=math.degrees(lon_rad),
                           alt=h_m / 1000.0, time=date_year, allow_date_outside_lifespan=True)
    return np.array([r.x, r.y, r.z]) * NT_TO_GAUSS


def wmm_declination_rad(lat_rad: float, lon_rad: float, h_m: float, date_year: float) -> float:
    """Declination (rad, east of true north positive) of the WMM field."""
    b = wmm_field_n(lat_rad, lon_rad, h_m, date_year)
    return math.atan2(b[1], b[0])


def gps_seconds_to_year(t_gps: float) -> float:
    """Decimal year of a GPS time in seconds."""
    d = _GPS_EPOCH + timedelta(seconds=float(t_gps))
    y0 = datetime(d.year, 1, 1, tzinfo=timezone.utc)
    y1 = datetime(d.year + 1, 1, 1, tzinfo=timezone.utc)
    return d.year + (d - y0).total_seconds() / (y1 - y0).total_seconds()


def flight_year(flight, configured_year: float = 0.0) -> float:
    """The decimal year of a flight for the WMM: ``configured_year`` when > 0, else the log's
    ``mag_date_year`` (simulated logs), its GPS time, or :data:`DEFAULT_YEAR` (with a warning)."""
    if configured_year > 0:
        return float(configured_year)
    meta = flight.meta
    if "mag_date_year" in meta.extra:
        return float(meta.extra["mag_date_year"])
    if meta.time_system == "gpst":
        return gps_seconds_to_year(meta.time_ref_s + float(flight.imu.t[0]))
    log.warning("magnetometer: the log gives no date; the WMM declination is for %.1f "
                "(set aircraft.mag_date_year)", DEFAULT_YEAR)
    return DEFAULT_YEAR
