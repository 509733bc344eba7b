"""Scenario files (TOML) of the flight simulator: the frozen dataclasses (the loader is
:mod:`slamnav.sim.scenario_io`).

A scenario describes a flight plan (``[start]``, ``[airframe]``, ``[[segment]]`` ...), the IMU
(``[imu]``, ``[imu.errors]``), the GNSS receiver (``[gnss]``) and the landmark field and sensors
(``[landmarks]``, ``[[landmarks.sensor]]``), the aircraft sensors ``[baro]``, ``[mag]``,
``[airspeed]`` and the wind ``[wind]`` (optional). The full reference is ``docs/simulator.md``.

:func:`~slamnav.sim.scenario_io.load_scenario` rejects unknown keys (via :func:`slamnav.configtools.from_dict`) and
impossible values (negative rates, outages outside the flight, turns beyond the load limit, ...)
with a :class:`~slamnav.errors.ConfigError` naming the dotted key, e.g. ``segment[2].rate_dps``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ..resources import datasets_dir
from .aircraft_specs import AirspeedSpec, BaroSpec, MagSpec, WindSpec

#: the folder of the shipped scenarios (kept for callers of the old name; :mod:`slamnav.resources`)
DATASETS_DIR = datasets_dir()

SEGMENT_KINDS = ("straight", "climb", "turn", "accelerate", "waypoint", "loiter", "terminal")


@dataclass(frozen=True)
class StartSpec:
    """Initial state: geodetic position of the IMU, airspeed (= ground speed, no wind), heading
    (deg clockwise from true north) and flight-path angle (deg, climb positive)."""

    lat_deg: float = 55.75
    lon_deg: float = 37.62
    h_m: float = 300.0
    speed_mps: float = 40.0
    heading_deg: float = 0.0
    flight_path_deg: float = 0.0


@dataclass(frozen=True)
class AirframeSpec:
    """Limits and response of the point-mass airframe and its autopilot."""

    max_load_g: float = 3.0  #: limit of |specific force| in g (level flight is 1 g)
    max_bank_deg: float = 60.0
    min_speed_mps: float = 15.0
    max_speed_mps: float = 90.0
    max_accel_mps2: float = 1.5  #: along-track acceleration used by "accelerate" segments
    transition_s: float = 3.0  #: length of the smooth ramps of commanded rates
    response_time_s: float = 0.3  #: time constant of each of the two autopilot lags


@dataclass(frozen=True)
class Segment:
    """One leg of the flight plan; which keys a kind takes is listed in ``SEGMENT_KEYS``."""

    kind: Literal["straight", "climb", "turn", "accelerate", "waypoint", "loiter", "terminal"]
    duration_s: float | None = None
    distance_m: float | None = None
    climb_m: float | None = None
    flight_path_deg: float | None = None
    turn_deg: float | None = None
    rate_dps: float | None = None
    radius_m: float | None = None
    turns: float | None = None
    direction: Literal["right", "left"] | None = None
    speed_mps: float | None = None
    accel_mps2: float | None = None
    speed_range_mps: tuple[float, float] | None = None
    north_m: float | None = None
    east_m: float | None = None
    h_m: float | None = None
    heading_deg: float | None = None


#: kind -> (required keys, optional keys); "a|b" means exactly one of a, b
SEGMENT_KEYS = {
    "straight": (("duration_s|distance_m",), ()),
    "climb": (("climb_m",), ("flight_path_deg",)),
    "turn": (("turn_deg",), ("rate_dps|radius_m",)),
    "accelerate": (("speed_mps",), ("accel_mps2",)),
    "waypoint": (("north_m", "east_m"), ("rate_dps|radius_m",)),
    "loiter": (("turns",), ("rate_dps|radius_m", "direction")),
    "terminal": (("north_m", "east_m", "h_m", "flight_path_deg"),
                 ("heading_deg", "speed_mps", "speed_range_mps", "duration_s")),
}


@dataclass(frozen=True)
class ImuErrorsSpec:
    """Overrides of the grade's error magnitudes (1-sigma of the drawn values); see
    :mod:`slamnav.sim.imu_errors` for the meaning and units of each key."""

    gyro_bias_dph: float | None = None
    accel_bias_mg: float | None = None
    gyro_bias_instability_dph: float | None = None
    accel_bias_instability_mg: float | None = None
    bias_corr_time_s: float | None = None
    gyro_arw_deg_per_sqrt_h: float | None = None
    accel_vrw_mps_per_sqrt_h: float | None = None
    gyro_scale_ppm: float | None = None
    accel_scale_ppm: float | None = None
    gyro_misalignment_mrad: float | None = None
    accel_misalignment_mrad: float | None = None
    gyro_g_sensitivity_dph_per_g: float | None = None
    gyro_anisoelastic_dph_per_g2: float | None = None
    gyro_range_dps: float | None = None
    accel_range_g: float | None = None
    gyro_lsb_dps: float | None = None
    accel_lsb_mps2: float | None = None


@dataclass(frozen=True)
class ImuSpec:
    rate_hz: float = 200.0
    #: error-magnitude preset: navigation | tactical | industrial-mems | consumer-mems | perfect
    grade: str = "tactical"
    #: noise preset the estimators are told (slamnav.imu_presets); default: same as grade
    belief: str | None = None
    bias_model: Literal["gauss-markov", "random-walk"] = "gauss-markov"
    quantization: bool = False
    saturation: bool = True
    jitter_s: float = 0.0  #: 1-sigma of the true sample instant about its time stamp
    errors: ImuErrorsSpec = field(default_factory=ImuErrorsSpec)


@dataclass(frozen=True)
class PeriodicOutageSpec:
    first_s: float = 180.0
    length_s: float = 60.0
    period_s: float = 180.0


@dataclass(frozen=True)
class GnssSpec:
    enabled: bool = True
    rate_hz: float = 5.0
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, -0.2)
    pos_sigma_m: tuple[float, float, float] = (1.5, 1.5, 3.0)
    vel_sigma_mps: tuple[float, float, float] = (0.05, 0.05, 0.1)
    velocity: bool = True
    latency_s: float = 0.0
    outages: tuple[tuple[float, float], ...] = ()
    periodic_outage: PeriodicOutageSpec | None = None
    float_periods: tuple[tuple[float, float], ...] = ()
    float_sigma_scale: float = 5.0
    outlier_prob: float = 0.0
    outlier_sigma_m: float = 30.0


@dataclass(frozen=True)
class TerrainSpec:
    """Analytic terrain: ``base_h_m + amplitude_m * sin(2 pi n / wavelength_m) *
    cos(2 pi e / (1.3 wavelength_m))`` over the start's tangent plane (n, e in metres)."""

    base_h_m: float = 150.0
    amplitude_m: float = 20.0
    wavelength_m: float = 2000.0


@dataclass(frozen=True)
class LandmarkSensorConfig:
    kind: Literal["range_bearing", "pixel"] = "pixel"
    rate_hz: float = 5.0
    mount_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.1)
    max_range_m: float = 400.0
    fov_deg: float = 180.0  #: range_bearing: half-angle of the cone about the boresight
    range_sigma_m: float = 0.5
    bearing_sigma_deg: float = 0.2
    pixel_sigma_px: float = 1.0
    fx: float = 400.0
    fy: float = 400.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480
    detection_prob: float = 0.9
    anonymous: bool = False


@dataclass(frozen=True)
class LandmarksSpec:
    count: int = 0
    #: [n_min, n_max, e_min, e_max] about the start (m); empty: the flight's ground track + margin
    area_m: tuple[float, ...] = ()
    margin_m: float = 300.0
    post_height_m: float = 5.0  #: landmarks stand 0..post_height_m above the terrain
    sensor: tuple[LandmarkSensorConfig, ...] = ()


@dataclass(frozen=True)
class Scenario:
    name: str = "unnamed"
    description: str = ""
    start: StartSpec = field(default_factory=StartSpec)
    airframe: AirframeSpec = field(default_factory=AirframeSpec)
    segment: tuple[Segment, ...] = ()
    imu: ImuSpec = field(default_factory=ImuSpec)
    gnss: GnssSpec = field(default_factory=GnssSpec)
    terrain: TerrainSpec = field(default_factory=TerrainSpec)
    landmarks: LandmarksSpec = field(default_factory=LandmarksSpec)
    #: aircraft sensors and the wind (:mod:`slamnav.sim.aircraft_specs`); None: not carried
    baro: BaroSpec | None = None
    mag: MagSpec | None = None
    airspeed: AirspeedSpec | None = None
    wind: WindSpec | None = None
    #: the TOML text this came from (set by the loader, not a file key)
    toml_text: str = ""
    source: str = ""
