"""Which aircraft sensors the EKF fuses, their state blocks and their aids (called by
:mod:`slamnav.ekf.estimator`): a sensor is fused when the log has samples of it and its switch
in ``[aircraft]`` is on (``slamnav run --ignore-sensor`` removes it from the log before)."""

from __future__ import annotations

import logging

from ..aircraft_config import AircraftConfig
from ..geomag import gps_seconds_to_year, wmm_declination_rad
from ..types import FlightLog
from .aircraft_aids import AirspeedAid, BaroAid, MagAid
from .aircraft_states import with_aircraft_blocks
from .states import StateLayout

log = logging.getLogger(__name__)

#: the year assumed for the WMM when neither the configuration nor the log gives a date
DEFAULT_YEAR = 2025.5


def fused_sensors(flight: FlightLog, cfg: AircraftConfig) -> tuple[str, ...]:
    out = []
    for name in ("baro", "mag", "airspeed"):
        s = getattr(flight, name, None)  # a duck-typed log without the aircraft streams
        if s is not None and len(s) > 0 and getattr(cfg, name):
            out.append(name)
    return tuple(out)


def aircraft_layout(layout: StateLayout, flight: FlightLog, cfg: AircraftConfig) -> StateLayout:
    blocks = {"baro": "baro_bias", "airspeed": "wind"}
    names = [blocks[s] for s in fused_sensors(flight, cfg) if s in blocks]
    return with_aircraft_blocks(layout, names, cfg)


def flight_year(flight: FlightLog, cfg: AircraftConfig) -> float:
    """The decimal year for the WMM: the configuration's, the log's ``mag_date_year``, its GPS
    time, or :data:`DEFAULT_YEAR` (with a warning)."""
    if cfg.mag_date_year > 0:
        return float(cfg.mag_date_year)
    extra = flight.meta.extra
    if "mag_date_year" in extra:
        return float(extra["mag_date_year"])
    if flight.meta.time_system == "gpst":
        return gps_seconds_to_year(flight.meta.time_ref_s + float(flight.imu.t[0]))
    log.warning("magnetometer: the log gives no date; the WMM declination is for %.1f "
                "(set aircraft.mag_date_year)", DEFAULT_YEAR)
    return DEFAULT_YEAR


def aircraft_aids(flight: FlightLog, t, align, cfg: AircraftConfig, layout: StateLayout) -> tuple:
    """The aids of the fused sensors, after the alignment at ``align.k0``."""
    aids = []
    used = fused_sensors(flight, cfg)
    if "baro" in used:
        aids.append(BaroAid(t, align.k0, flight.baro, cfg, layout))
    if "mag" in used:
        lat, lon, h = align.lla
        decl = wmm_declination_rad(lat, lon, h, flight_year(flight, cfg))
        aids.append(MagAid(t, align.k0, flight.mag, decl, cfg, layout))
    if "airspeed" in used:
        aids.append(AirspeedAid(t, align.k0, flight.airspeed, cfg, layout))
    return tuple(aids)
