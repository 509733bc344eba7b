"""Scenario sections of the aircraft sensors and the wind: ``[baro]``, ``[mag]``,
``[airspeed]``, ``[wind]`` (all optional; absent = the sensor is not carried, no wind).

Each sensor section names a datasheet-style ``preset`` (:data:`BARO_PRESETS`,
:data:`MAG_PRESETS`, :data:`AIRSPEED_PRESETS`) and may override any of its figures; :func:`resolve`
merges the two into the frozen parameter set the sensor model reads.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import ConfigError


@dataclass(frozen=True)
class BaroParams:
    rate_hz: float  #: output rate
    noise_m: float  #: 1-sigma white noise of the height
    bias_m: float  #: 1-sigma of the turn-on offset (pressure altitude vs ellipsoid height)
    bias_drift_m_per_sqrt_s: float  #: random-walk density of the offset (weather, temperature)
    lag_s: float  #: time constant of the first-order lag (port + filter), 0: none
    #: static-pressure (position) error coefficient C_pe: height error ``-C_pe V_air^2 / (2 g)``
    static_error_coeff: float


@dataclass(frozen=True)
class MagParams:
    rate_hz: float
    noise_gauss: float  #: 1-sigma white noise per axis
    hard_iron_gauss: float  #: 1-sigma per axis of the residual (post-calibration) hard iron
    soft_iron: float  #: 1-sigma of each element of the residual soft-iron matrix (I + S)
    date_year: float  #: decimal year of the flight, for the WMM field


@dataclass(frozen=True)
class AirspeedParams:
    rate_hz: float
    noise_mps: float  #: 1-sigma white noise of the true airspeed
    scale_sigma: float  #: 1-sigma of the residual scale-factor error (ratio)
    min_speed_mps: float  #: below this the differential pressure is too small: no output


#: MS5611-class MEMS barometer (0.012 mbar RMS at the highest oversampling ~ 0.1 m; a flight
#: controller's port and filter add noise and lag)
BARO_PRESETS = {
    "ms5611": BaroParams(rate_hz=25.0, noise_m=0.3, bias_m=20.0, bias_drift_m_per_sqrt_s=0.01,
                         lag_s=0.1, static_error_coeff=0.0),
}
#: RM3100-class magnetometer after a hard/soft-iron calibration (residuals a few mgauss / 0.5 %)
MAG_PRESETS = {
    "rm3100": MagParams(rate_hz=25.0, noise_gauss=1.5e-3, hard_iron_gauss=1.0e-3,
                        soft_iron=3.0e-3, date_year=2025.5),
}
#: MS4525DO-class differential-pressure pitot (after the usual ratio calibration)
AIRSPEED_PRESETS = {
    "ms4525do": AirspeedParams(rate_hz=20.0, noise_mps=0.3, scale_sigma=0.005,
                               min_speed_mps=8.0),
}


@dataclass(frozen=True)
class BaroSpec:
    preset: str = "ms5611"
    rate_hz: float | None = None
    noise_m: float | None = None
    bias_m: float | None = None
    bias_drift_m_per_sqrt_s: float | None = None
    lag_s: float | None = None
    static_error_coeff: float | None = None


@dataclass(frozen=True)
class MagSpec:
    preset: str = "rm3100"
    rate_hz: float | None = None
    noise_gauss: float | None = None
    hard_iron_gauss: float | None = None
    soft_iron: float | None = None
    date_year: float | None = None


@dataclass(frozen=True)
class AirspeedSpec:
    preset: str = "ms4525do"
    rate_hz: float | None = None
    noise_mps: float | None = None
    scale_sigma: float | None = None
    min_speed_mps: float | None = None


@dataclass(frozen=True)
class WindSpec:
    """Constant wind plus first-order (Dryden-like) gusts on the north and east axes: each gust
    component is a Gauss-Markov process of 1-sigma ``gust_sigma_mps`` and correlation time
    ``gust_length_m / V`` (``V`` the start airspeed)."""

    north_mps: float = 0.0  #: the air mass moves towards north at this speed
    east_mps: float = 0.0
    gust_sigma_mps: float = 0.0
    gust_length_m: float = 200.0


_PRESETS = {BaroSpec: ("baro", BARO_PRESETS, BaroParams),
            MagSpec: ("mag", MAG_PRESETS, MagParams),
            AirspeedSpec: ("airspeed", AIRSPEED_PRESETS, AirspeedParams)}


def resolve(spec, source: str = ""):
    """The preset's parameters with the section's overrides; every figure must be >= 0 and the
    rate > 0 (a :class:`~slamnav.errors.ConfigError` names the dotted key)."""
    section, presets, cls = _PRESETS[type(spec)]
    if spec.preset not in presets:
        raise ConfigError(f"unknown preset {spec.preset!r} (known: {', '.join(presets)})",
                          source=source, key=f"{section}.preset")
    base = presets[spec.preset]
    over = {f.name: getattr(spec, f.name) for f in dataclasses.fields(cls)
            if getattr(spec, f.name) is not None}
    par = dataclasses.replace(base, **over)
    for f in dataclasses.fields(cls):
        v = float(getattr(par, f.name))
        if not (v == v and abs(v) != float("inf")) or v < 0 or (f.name == "rate_hz" and v == 0):
            raise ConfigError(f"must be {'> 0' if f.name == 'rate_hz' else '>= 0'}, got {v}",
                              source=source, key=f"{section}.{f.name}")
    return par
