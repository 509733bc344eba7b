"""Settings of the aircraft-sensor aiding (section ``[aircraft]``): barometer, magnetometer,
airspeed and wind, for the EKF (:mod:`slamnav.ekf.aircraft_aids`) and the factor graph
(:mod:`slamnav.graph.aircraft_factors`). Plain dataclass: no numpy needed. A sensor is fused only
when the log has it, its switch here is on, and ``slamnav run --ignore-sensor`` does not drop it.
"""

from __future__ import annotations

from dataclasses import dataclass

from .checks import SectionChecker


@dataclass(frozen=True)
class AircraftConfig:
    #: chi-square gate probability of every aircraft-sensor update (0 disables gating)
    gate_probability: float = 0.9999
    # ---- barometer
    baro: bool = True
    baro_interval_s: float = 0.2  #: fuse one baro sample every this many seconds
    baro_sigma_floor_m: float = 0.5  #: floor on the sample's 1-sigma (lag, port errors)
    baro_bias_sigma0_m: float = 100.0  #: prior 1-sigma of the baro offset state
    baro_bias_rw_m_per_sqrt_s: float = 0.02  #: random-walk density of the offset state
    # ---- magnetometer (heading from the tilt-compensated field, WMM declination)
    mag: bool = True
    mag_interval_s: float = 0.5
    #: 1-sigma of the magnetic heading: noise and the residual hard/soft iron
    mag_heading_sigma_deg: float = 1.0
    #: decimal year of the flight for the WMM when the log does not give it (0: the log's)
    mag_date_year: float = 0.0
    # ---- airspeed and wind
    airspeed: bool = True
    airspeed_interval_s: float = 0.2
    airspeed_sigma_floor_mps: float = 0.5
    wind_sigma0_mps: float = 10.0  #: prior 1-sigma of each wind state (N, E)
    wind_rw_mps_per_sqrt_s: float = 0.05  #: random-walk density of each wind state
    #: fuse the fixed-wing zero-sideslip pseudo-measurement with each airspeed sample
    sideslip: bool = True
    sideslip_sigma_mps: float = 0.5  #: 1-sigma of the body-y air velocity
    # ---- factor graph (slamnav/graph/air_window.py)
    #: the graph stacks every magnetometer / airspeed sample of this span into one factor
    graph_window_s: float = 1.0
    #: share of each sample's sigma common to the samples of one window (iron, pitot scale and
    #: lag, gust sideslip); the rest is white
    graph_correlated_fraction: float = 0.7

    def __post_init__(self):
        c = SectionChecker(self, "aircraft")
        c.positive("graph_window_s")
        f = self.graph_correlated_fraction
        if not (isinstance(f, (int, float)) and 0.0 <= f < 1.0):
            c.fail("graph_correlated_fraction", f"must be in [0, 1), got {f!r}")


def fused_sensors(flight, cfg: AircraftConfig) -> tuple[str, ...]:
    """The aircraft sensors an estimator fuses: in the log (with samples) and switched on."""
    out = []
    for name in ("baro", "mag", "airspeed"):
        s = getattr(flight, name, None)  # a duck-typed log may lack the aircraft streams
        if s is not None and len(s) > 0 and getattr(cfg, name):
            out.append(name)
    return tuple(out)
