"""Which aircraft sensors the EKF fuses, their state blocks and their aids (called by
:mod:`slamnav.ekf.estimator`): a sensor is fused when the log has samples of it and its switch
in ``[aircraft]`` is on (``slamnav run --ignore-sensor`` removes it from the log before)."""

from __future__ import annotations

from ..config.aircraft import AircraftConfig, fused_sensors
from ..geomag import flight_year, wmm_declination_rad
from ..types import FlightLog
from .aircraft_aids import AirspeedAid, BaroAid, MagAid
from .aircraft_states import with_aircraft_blocks
from .states import StateLayout

def aircraft_layout(layout: StateLayout, flight: FlightLog, cfg: AircraftConfig) -> StateLayout:
    blocks = {"baro": "baro_bias", "airspeed": "wind"}
    names = [blocks[s] for s in fused_sensors(flight, cfg) if s in blocks]
    return with_aircraft_blocks(layout, names, cfg)


def aircraft_aids(flight: FlightLog, t, align, cfg: AircraftConfig, layout: StateLayout) -> tuple:
    """The aids of the fused sensors, after the alignment at ``align.k0``."""
    aids = []
    used = fused_sensors(flight, cfg)
    if "baro" in used:
        aids.append(BaroAid(t, align.k0, flight.baro, cfg, layout))
    if "mag" in used:
        lat, lon, h = align.lla
        decl = wmm_declination_rad(lat, lon, h, flight_year(flight, cfg.mag_date_year))
        aids.append(MagAid(t, align.k0, flight.mag, decl, cfg, layout))
    if "airspeed" in used:
        aids.append(AirspeedAid(t, align.k0, flight.airspeed, cfg, layout))
    return tuple(aids)
