"""Typed, immutable data of slamnav: sensor streams, the flight log, trajectories, maps.

Everything is on ONE clock: ``t`` arrays are float64 seconds *relative to*
``FlightMeta.time_ref_s`` (0 for simulated logs, a GPS-time epoch for real logs), so numerical code
never handles 1.4e9-second stamps. Add ``time_ref_s`` back at the boundary (output files).

Units: SI, angles in radians, geodetic positions ``lla = (lat_rad, lon_rad, h_m)``, velocities in
NED m/s, body vectors in FRD. Arrays are made read-only at construction; construction validates
(non-finite values, time going backwards, duplicates, shape mismatches) and raises
:class:`~slamnav.errors.DataValidationError` naming the stream and the index/time.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from . import units
from .errors import ConfigError, DataValidationError

# ----------------------------------------------------------------- helpers


def _ro(a, dtype=float, shape_tail: tuple[int, ...] | None = None, *, stream: str, name: str,
        n: int | None = None, allow_nan: bool = False) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    if shape_tail is not None:
        if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
            raise DataValidationError(
                f"{name} must have shape (N, {', '.join(map(str, shape_tail))}), got {arr.shape}",
                stream=stream)
    if n is not None and arr.shape[0] != n:
        raise DataValidationError(f"{name} has {arr.shape[0]} rows but t has {n}", stream=stream)
    if not allow_nan and np.issubdtype(arr.dtype, np.floating):
        bad = ~np.isfinite(arr)
        if bad.any():
            idx = int(np.argwhere(bad.reshape(arr.shape[0], -1).any(axis=1))[0, 0])
            raise DataValidationError(f"non-finite value in {name}", stream=stream, index=idx)
    arr.setflags(write=False)
    return arr


def _missing_rows(arr: np.ndarray, stream: str, name: str) -> np.ndarray:
    """A partial trajectory's ``arr`` (validated, read-only): NaN allowed, but a row is either
    complete or wholly missing (a NaN anywhere in it makes it all NaN); infinities refused."""
    if np.isinf(arr).any():
        idx = int(np.argwhere(np.isinf(arr).any(axis=1))[0, 0])
        raise DataValidationError(f"infinite value in {name}", stream=stream, index=idx)
    if not np.isnan(arr).any():
        return arr
    out = np.array(arr)
    out[np.isnan(out).any(axis=1)] = np.nan
    out.setflags(write=False)
    return out


def _check_time(t: np.ndarray, stream: str, *, strict: bool = True) -> None:
    if t.ndim != 1:
        raise DataValidationError(f"t must be 1-D, got shape {t.shape}", stream=stream)
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise DataValidationError("non-finite time stamp", stream=stream, index=i)
    if t.size > 1:
        d = np.diff(t)
        if (d < 0).any():
            i = int(np.argmax(d < 0)) + 1
            raise DataValidationError(
                f"time goes backwards ({t[i - 1]:.6f} -> {t[i]:.6f})", stream=stream, index=i,
                t=float(t[i]))
        if strict and (d == 0).any():
            i = int(np.argmax(d == 0)) + 1
            raise DataValidationError("duplicated time stamp", stream=stream, index=i,
                                      t=float(t[i]))


def _freeze_mapping(m: Mapping | None) -> Mapping:
    from types import MappingProxyType
    return MappingProxyType(dict(m or {}))


# ----------------------------------------------------------------- IMU noise specification

@dataclass(frozen=True, eq=False)
class ImuNoiseSpec:
    """Stochastic model of an IMU in SI units (the filter's and the graph's belief).

    The boundary units of docs/conventions.md (deg/sqrt(h), m/s/sqrt(h), deg/h, mg, ppm) are converted
    by :meth:`from_boundary_units`; presets live in :mod:`slamnav.imu_presets`.
    """

    gyro_arw: float  #: angle random walk, rad/s/sqrt(Hz) (= rad/sqrt(s))
    accel_vrw: float  #: velocity random walk, m/s^2/sqrt(Hz) (= m/s/sqrt(s))
    gyro_bias_sigma: float  #: in-run bias instability 1-sigma (the Gauss-Markov part), rad/s
    accel_bias_sigma: float  #: in-run bias instability 1-sigma (the Gauss-Markov part), m/s^2
    bias_corr_time_s: float  #: first-order Gauss-Markov correlation time (inf: random walk)
    gyro_scale_sigma: float = 0.0  #: scale-factor 1-sigma, unitless (ppm * 1e-6)
    accel_scale_sigma: float = 0.0  #: scale-factor 1-sigma, unitless
    preset: str | None = None  #: name of the preset this came from, if any
    #: turn-on bias (bias repeatability) 1-sigma, rad/s: a random constant per power-up on top
    #: of the Gauss-Markov part; 0: no separate constant part (the bias is the Gauss-Markov
    #: process of ``gyro_bias_sigma`` alone, the meaning of logs written before this field)
    gyro_bias_turn_on_sigma: float = 0.0
    #: turn-on bias 1-sigma of the accelerometers, m/s^2 (0: see gyro_bias_turn_on_sigma)
    accel_bias_turn_on_sigma: float = 0.0
    #: misalignment / non-orthogonality 1-sigma of the gyro triad (off-diagonal terms), rad;
    #: NaN: unknown (the estimator's own default applies)
    gyro_misalign_sigma: float = math.nan
    #: misalignment 1-sigma of the accelerometer triad, rad; NaN: unknown
    accel_misalign_sigma: float = math.nan

    def __post_init__(self):
        for f in ("gyro_arw", "accel_vrw", "gyro_bias_sigma", "accel_bias_sigma",
                  "gyro_scale_sigma", "accel_scale_sigma", "gyro_bias_turn_on_sigma",
                  "accel_bias_turn_on_sigma"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise DataValidationError(f"{f} must be finite and >= 0, got {v}", stream="imu_noise")
        for f in ("gyro_misalign_sigma", "accel_misalign_sigma"):
            v = getattr(self, f)
            if not (math.isnan(v) or (math.isfinite(v) and v >= 0)):
                raise DataValidationError(f"{f} must be NaN (unknown) or finite and >= 0, got {v}",
                                          stream="imu_noise")
        if not (self.bias_corr_time_s > 0):
            raise DataValidationError(
                f"bias_corr_time_s must be > 0, got {self.bias_corr_time_s}", stream="imu_noise")

    def _key(self) -> tuple:
        # NaN (unknown misalignment) equals NaN here, so equal specs compare equal
        return tuple("nan" if isinstance(v, float) and math.isnan(v) else v
                     for v in dataclasses.astuple(self))

    def __eq__(self, other):
        if not isinstance(other, ImuNoiseSpec):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    @staticmethod
    def is_random_walk(tau: float) -> bool:
        """A correlation time ``tau`` (s) infinite or beyond 1e7 s: the bias is a random walk."""
        return math.isinf(tau) or tau > 1e7

    @staticmethod
    def gauss_markov_density(sigma: float, tau: float) -> float:
        """Driving-noise density (unit/sqrt(s)) of a first-order Gauss-Markov process of
        stationary 1-sigma ``sigma`` and correlation time ``tau`` s: ``sigma sqrt(2 / tau)``;
        for a random walk (``tau`` infinite or > 1e7 s) the density that reaches ``sigma`` in
        one hour, ``sigma / 60``."""
        if ImuNoiseSpec.is_random_walk(tau):
            return sigma / math.sqrt(3600.0)
        return sigma * math.sqrt(2.0 / tau)

    @property
    def gyro_bias_rw(self) -> float:
        """Driving noise density of the gyro bias (rad/s/sqrt(s)): the Gauss-Markov density of
        the in-run instability ``gyro_bias_sigma`` (the turn-on part is constant)."""
        return self.gauss_markov_density(self.gyro_bias_sigma, self.bias_corr_time_s)

    @property
    def accel_bias_rw(self) -> float:
        """Driving noise density of the accelerometer bias (m/s^2/sqrt(s)); see gyro_bias_rw."""
        return self.gauss_markov_density(self.accel_bias_sigma, self.bias_corr_time_s)

    @property
    def gyro_bias_total_sigma(self) -> float:
        """1-sigma of the whole gyro bias at power-up, rad/s: sqrt(turn_on^2 + instability^2)
        (the initial covariance of a bias state)."""
        return math.hypot(self.gyro_bias_turn_on_sigma, self.gyro_bias_sigma)

    @property
    def accel_bias_total_sigma(self) -> float:
        """1-sigma of the whole accelerometer bias at power-up, m/s^2 (as gyro_bias_total_sigma)."""
        return math.hypot(self.accel_bias_turn_on_sigma, self.accel_bias_sigma)

    @staticmethod
    def from_boundary_units(*, gyro_arw_deg_per_sqrt_h: float, accel_vrw_mps_per_sqrt_h: float,
                            gyro_bias_sigma_deg_per_h: float, accel_bias_sigma_mg: float,
                            bias_corr_time_s: float, gyro_scale_sigma_ppm: float = 0.0,
                            accel_scale_sigma_ppm: float = 0.0,
                            gyro_bias_turn_on_deg_per_h: float = 0.0,
                            accel_bias_turn_on_mg: float = 0.0,
                            gyro_misalign_sigma_mrad: float = math.nan,
                            accel_misalign_sigma_mrad: float = math.nan,
                            preset: str | None = None) -> "ImuNoiseSpec":
        """From the boundary units of docs/conventions.md: deg/sqrt(h), m/s/sqrt(h), deg/h, mg, ppm,
        mrad (misalignments; NaN = unknown)."""
        d2r = units.DEG_TO_RAD
        return ImuNoiseSpec(
            gyro_arw=gyro_arw_deg_per_sqrt_h * d2r / 60.0,
            accel_vrw=accel_vrw_mps_per_sqrt_h / 60.0,
            gyro_bias_sigma=gyro_bias_sigma_deg_per_h * d2r / 3600.0,
            accel_bias_sigma=accel_bias_sigma_mg * 1e-3 * G0_STD,
            bias_corr_time_s=bias_corr_time_s,
            gyro_scale_sigma=gyro_scale_sigma_ppm * 1e-6,
            accel_scale_sigma=accel_scale_sigma_ppm * 1e-6,
            gyro_bias_turn_on_sigma=gyro_bias_turn_on_deg_per_h * d2r / 3600.0,
            accel_bias_turn_on_sigma=accel_bias_turn_on_mg * 1e-3 * G0_STD,
            gyro_misalign_sigma=gyro_misalign_sigma_mrad * 1e-3,
            accel_misalign_sigma=accel_misalign_sigma_mrad * 1e-3,
            preset=preset,
        )

    def to_boundary_units(self) -> dict[str, float]:
        """The inverse of :meth:`from_boundary_units` (without ``preset``)."""
        r2d = units.RAD_TO_DEG
        return {
            "gyro_arw_deg_per_sqrt_h": self.gyro_arw * r2d * 60.0,
            "accel_vrw_mps_per_sqrt_h": self.accel_vrw * 60.0,
            "gyro_bias_sigma_deg_per_h": self.gyro_bias_sigma * r2d * 3600.0,
            "accel_bias_sigma_mg": self.accel_bias_sigma / G0_STD * 1e3,
            "bias_corr_time_s": self.bias_corr_time_s,
            "gyro_scale_sigma_ppm": self.gyro_scale_sigma * 1e6,
            "accel_scale_sigma_ppm": self.accel_scale_sigma * 1e6,
            "gyro_bias_turn_on_deg_per_h": self.gyro_bias_turn_on_sigma * r2d * 3600.0,
            "accel_bias_turn_on_mg": self.accel_bias_turn_on_sigma / G0_STD * 1e3,
            "gyro_misalign_sigma_mrad": self.gyro_misalign_sigma * 1e3,
            "accel_misalign_sigma_mrad": self.accel_misalign_sigma * 1e3,
        }


#: standard gravity (re-exported from :mod:`slamnav.units`, its home)
G0_STD = units.G0_STD


# ----------------------------------------------------------------- sensor streams

@dataclass(frozen=True, eq=False)
class ImuSamples:
    """IMU samples in the body FRD frame: angular rate ``gyro`` (rad/s) and specific force
    ``accel`` (m/s^2) at times ``t``. Readers rotate sensor axes into FRD at import
    (``FlightMeta.R_body_imu`` records the rotation applied)."""

    t: np.ndarray  #: (N,)
    gyro: np.ndarray  #: (N, 3) rad/s, body FRD
    accel: np.ndarray  #: (N, 3) m/s^2, body FRD

    def __post_init__(self):
        t = _ro(self.t, stream="imu", name="t", allow_nan=True)
        _check_time(t, "imu")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "gyro", _ro(self.gyro, float, (3,), stream="imu", name="gyro", n=t.size))
        object.__setattr__(self, "accel", _ro(self.accel, float, (3,), stream="imu", name="accel", n=t.size))

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def rate_hz(self) -> float:
        """Median sample rate."""
        return float(1.0 / np.median(np.diff(self.t))) if len(self) > 1 else float("nan")

    def gaps(self, factor: float = 3.0) -> list[tuple[float, float]]:
        """Intervals (t_start, t_end) where consecutive samples are more than ``factor`` median
        periods apart. Reported, never filled."""
        if len(self) < 3:
            return []
        d = np.diff(self.t)
        big = np.flatnonzero(d > factor * np.median(d))
        return [(float(self.t[i]), float(self.t[i + 1])) for i in big]

    def slice(self, t0: float, t1: float) -> "ImuSamples":
        m = (self.t >= t0) & (self.t <= t1)
        return ImuSamples(self.t[m], self.gyro[m], self.accel[m])


#: GNSS quality flags (RTKLIB's Q values)
GNSS_FIX, GNSS_FLOAT, GNSS_SBAS, GNSS_DGPS, GNSS_SINGLE, GNSS_PPP = 1, 2, 3, 4, 5, 6


@dataclass(frozen=True, eq=False)
class GnssFixes:
    """GNSS fixes of the antenna: position (``lla``), NED velocity where present, per-fix 1-sigma
    in NED, and a quality flag (RTKLIB's Q: 1 fix, 2 float, 4 DGPS, 5 single, ...).

    ``vel_n`` rows are NaN where the fix has no velocity (``has_vel`` False)."""

    t: np.ndarray  #: (M,)
    lla: np.ndarray  #: (M, 3) antenna lat_rad, lon_rad, h_m
    pos_sigma_n: np.ndarray  #: (M, 3) 1-sigma north, east, down, m
    vel_n: np.ndarray | None = None  #: (M, 3) NED m/s, NaN where absent
    vel_sigma_n: np.ndarray | None = None  #: (M, 3) m/s, NaN where absent
    quality: np.ndarray | None = None  #: (M,) int

    def __post_init__(self):
        t = _ro(self.t, stream="gnss", name="t", allow_nan=True)
        _check_time(t, "gnss")
        m = t.size
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "lla", _ro(self.lla, float, (3,), stream="gnss", name="lla", n=m))
        sig = _ro(self.pos_sigma_n, float, (3,), stream="gnss", name="pos_sigma_n", n=m)
        if (sig <= 0).any():
            i = int(np.argwhere((sig <= 0).any(axis=1))[0, 0])
            raise DataValidationError("pos_sigma_n must be > 0", stream="gnss", index=i, t=float(t[i]))
        object.__setattr__(self, "pos_sigma_n", sig)
        vel = np.full((m, 3), np.nan) if self.vel_n is None else self.vel_n
        vel = _ro(vel, float, (3,), stream="gnss", name="vel_n", n=m, allow_nan=True)
        part = np.isnan(vel).any(axis=1) & ~np.isnan(vel).all(axis=1)
        if part.any() or np.isinf(vel).any():
            i = int(np.argwhere(part | np.isinf(vel).any(axis=1))[0, 0])
            raise DataValidationError("vel_n must be all finite or all NaN per row", stream="gnss",
                                      index=i, t=float(t[i]))
        object.__setattr__(self, "vel_n", vel)
        vs = np.full((m, 3), np.nan) if self.vel_sigma_n is None else self.vel_sigma_n
        vs = _ro(vs, float, (3,), stream="gnss", name="vel_sigma_n", n=m, allow_nan=True)
        hv = ~np.isnan(vel).any(axis=1)
        badvs = hv & ~(np.isfinite(vs).all(axis=1) & (vs > 0).all(axis=1))
        if badvs.any():
            i = int(np.argmax(badvs))
            raise DataValidationError("vel_sigma_n must be finite and > 0 where vel_n is given",
                                      stream="gnss", index=i, t=float(t[i]))
        object.__setattr__(self, "vel_sigma_n", vs)
        q = np.ones(m, dtype=np.int64) if self.quality is None else self.quality
        object.__setattr__(self, "quality", _ro(np.ravel(q), np.int64, None, stream="gnss",
                                                name="quality", n=m))

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def has_vel(self) -> np.ndarray:
        return ~np.isnan(self.vel_n).any(axis=1)

    def select(self, mask) -> "GnssFixes":
        mask = np.asarray(mask)
        return GnssFixes(self.t[mask], self.lla[mask], self.pos_sigma_n[mask], self.vel_n[mask],
                         self.vel_sigma_n[mask], self.quality[mask])


# ----------------------------------------------------------------- aircraft sensors


def _scalar_stream(obj, stream: str, value: str, sigma: str) -> None:
    """Validate a (t, value, sigma) stream in place: strictly increasing finite ``t``, finite
    values, ``sigma > 0``."""
    t = _ro(obj.t, stream=stream, name="t", allow_nan=True)
    _check_time(t, stream)
    object.__setattr__(obj, "t", t)
    object.__setattr__(obj, value, _ro(np.ravel(getattr(obj, value)), float, None, stream=stream,
                                       name=value, n=t.size))
    _positive_sigma(obj, stream, sigma, t, None)


def _positive_sigma(obj, stream: str, sigma: str, t: np.ndarray, tail) -> None:
    raw = getattr(obj, sigma)
    sig = _ro(np.ravel(raw) if tail is None else raw, float, tail, stream=stream, name=sigma,
              n=t.size)
    bad = (sig <= 0) if tail is None else (sig <= 0).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise DataValidationError(f"{sigma} must be > 0", stream=stream, index=i, t=float(t[i]))
    object.__setattr__(obj, sigma, sig)


@dataclass(frozen=True, eq=False)
class BaroSamples:
    """Barometric altitude: ``height_m`` positive up, on the sensor's own datum (pressure
    altitude; its offset from the ellipsoid height is a bias for the estimator to find), with a
    per-sample 1-sigma ``sigma_m``."""

    t: np.ndarray  #: (N,)
    height_m: np.ndarray  #: (N,) m, positive up
    sigma_m: np.ndarray  #: (N,) m, 1-sigma white noise

    def __post_init__(self):
        _scalar_stream(self, "baro", "height_m", "sigma_m")

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True, eq=False)
class MagSamples:
    """3-axis magnetometer in the body FRD frame, in gauss (1 G = 100 uT = 1e5 nT), with a
    per-axis 1-sigma. Readers rotate sensor axes into FRD, as for the IMU."""

    t: np.ndarray  #: (N,)
    field_b: np.ndarray  #: (N, 3) gauss, body FRD
    sigma: np.ndarray  #: (N, 3) gauss, 1-sigma per axis

    def __post_init__(self):
        t = _ro(self.t, stream="mag", name="t", allow_nan=True)
        _check_time(t, "mag")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "field_b", _ro(self.field_b, float, (3,), stream="mag",
                                                name="field_b", n=t.size))
        _positive_sigma(self, "mag", "sigma", t, (3,))

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True, eq=False)
class AirspeedSamples:
    """Pitot airspeed: true airspeed ``tas_mps`` along the body x axis (the air-relative
    velocity's norm for a sensor aligned with x), with a per-sample 1-sigma."""

    t: np.ndarray  #: (N,)
    tas_mps: np.ndarray  #: (N,) m/s, true airspeed
    sigma_mps: np.ndarray  #: (N,) m/s, 1-sigma

    def __post_init__(self):
        _scalar_stream(self, "airspeed", "tas_mps", "sigma_mps")

    def __len__(self) -> int:
        return int(self.t.size)


#: landmark measurement kinds
LM_RANGE_BEARING = "range_bearing"  #: values (range_m, azimuth_rad, elevation_rad) in the sensor frame
LM_PIXEL = "pixel"  #: values (u_px, v_px) of a pinhole camera
LANDMARK_KINDS = (LM_RANGE_BEARING, LM_PIXEL)
ANONYMOUS = -1


@dataclass(frozen=True)
class LandmarkSensorSpec:
    """Geometry of a landmark sensor.

    ``range_bearing``: sensor axes like FRD (x boresight); for a target at ``p_s = (x, y, z)``:
    range ``|p_s|``, azimuth ``atan2(y, x)``, elevation ``atan2(-z, hypot(x, y))`` (up positive).
    ``pixel``: camera axes as OpenCV (x right, y down, z optical axis), ``u = fx x/z + cx``,
    ``v = fy y/z + cy``.
    """

    kind: str
    R_body_sensor: np.ndarray = field(default_factory=lambda: np.eye(3))
    lever_arm_b: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: sensor origin, FRD m
    fx: float = 0.0
    fy: float = 0.0
    cx: float = 0.0
    cy: float = 0.0
    width: int = 0
    height: int = 0
    max_range_m: float = math.inf

    def __post_init__(self):
        if self.kind not in LANDMARK_KINDS:
            raise DataValidationError(f"unknown landmark kind {self.kind!r}", stream="landmarks")
        R = _ro(np.asarray(self.R_body_sensor, float).reshape(1, 3, 3), float, (3, 3),
                stream="landmarks", name="R_body_sensor")[0]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise DataValidationError("R_body_sensor is not a rotation", stream="landmarks")
        object.__setattr__(self, "R_body_sensor", R)
        la = np.array(self.lever_arm_b, float).reshape(3)
        la.setflags(write=False)
        object.__setattr__(self, "lever_arm_b", la)
        if self.kind == LM_PIXEL and not (self.fx > 0 and self.fy > 0):
            raise DataValidationError("a pixel sensor needs fx, fy > 0", stream="landmarks")


@dataclass(frozen=True, eq=False)
class LandmarkObs:
    """Observations of landmarks by one sensor. ``landmark_id`` is ANONYMOUS (-1) where the
    detection carries no identity. ``values``/``sigma`` columns depend on ``sensor.kind``."""

    sensor: LandmarkSensorSpec
    t: np.ndarray  #: (K,) non-decreasing (several detections share an epoch)
    landmark_id: np.ndarray  #: (K,) int
    values: np.ndarray  #: (K, d)
    sigma: np.ndarray  #: (K, d) 1-sigma

    def __post_init__(self):
        name = f"landmarks[{self.sensor.kind}]"
        t = _ro(self.t, stream=name, name="t", allow_nan=True)
        _check_time(t, name, strict=False)
        d = 3 if self.sensor.kind == LM_RANGE_BEARING else 2
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "landmark_id", _ro(np.ravel(self.landmark_id), np.int64, None,
                                                    stream=name, name="landmark_id", n=t.size))
        object.__setattr__(self, "values", _ro(np.reshape(self.values, (-1, d)), float, (d,),
                                               stream=name, name="values", n=t.size))
        s = _ro(np.reshape(self.sigma, (-1, d)), float, (d,), stream=name, name="sigma", n=t.size)
        if (s <= 0).any():
            raise DataValidationError("sigma must be > 0", stream=name,
                                      index=int(np.argwhere((s <= 0).any(axis=1))[0, 0]))
        object.__setattr__(self, "sigma", s)

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def kind(self) -> str:
        return self.sensor.kind


# ----------------------------------------------------------------- trajectories and maps

@dataclass(frozen=True, eq=False)
class Trajectory:
    """A navigation solution or the truth: position, NED velocity, attitude ``q_nb``
    (body FRD -> NED, scalar-first) at times ``t``, with optional uncertainty and IMU biases.

    Optional per-epoch arrays are ``None`` when the estimator does not have them. ``nav_cov`` is
    the full 9x9 covariance of the error state ``[dp_n (m), dv_n (m/s), dtheta_n (rad)]`` at the
    (possibly sparser) epochs ``cov_t``, for NEES; ``*_sigma`` are per-epoch 1-sigmas.
    ``att_sigma`` is the 1-sigma of (roll, pitch, yaw) in rad.

    ``partial``: a reference (truth) that may lack velocity or attitude at some or all epochs
    (e.g. RTK positions only): there, rows of ``vel_n`` / ``q_nb`` are NaN and are not scored.
    Positions are always required; estimates are never partial.
    """

    t: np.ndarray
    lla: np.ndarray  #: (N, 3) lat_rad, lon_rad, h_m of the body origin (the IMU)
    vel_n: np.ndarray  #: (N, 3)
    q_nb: np.ndarray  #: (N, 4)
    pos_sigma_n: np.ndarray | None = None
    vel_sigma_n: np.ndarray | None = None
    att_sigma: np.ndarray | None = None
    gyro_bias: np.ndarray | None = None  #: (N, 3) rad/s, body FRD
    accel_bias: np.ndarray | None = None  #: (N, 3) m/s^2, body FRD
    gyro_bias_sigma: np.ndarray | None = None
    accel_bias_sigma: np.ndarray | None = None
    cov_t: np.ndarray | None = None  #: (K,)
    nav_cov: np.ndarray | None = None  #: (K, 9, 9)
    label: str = ""
    partial: bool = False

    def __post_init__(self):
        s = f"trajectory{'[' + self.label + ']' if self.label else ''}"
        t = _ro(self.t, stream=s, name="t", allow_nan=True)
        _check_time(t, s)
        n = t.size
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "lla", _ro(self.lla, float, (3,), stream=s, name="lla", n=n))
        nan_ok = bool(self.partial)
        v = _ro(self.vel_n, float, (3,), stream=s, name="vel_n", n=n, allow_nan=nan_ok)
        object.__setattr__(self, "vel_n", _missing_rows(v, s, "vel_n"))
        q = np.asarray(self.q_nb, float)
        if q.ndim == 2 and q.shape[1] == 4:
            nq = np.linalg.norm(q, axis=1, keepdims=True)
            q = q / np.where(nq > 0, nq, 1.0)
        q = _ro(q, float, (4,), stream=s, name="q_nb", n=n, allow_nan=nan_ok)
        object.__setattr__(self, "q_nb", _missing_rows(q, s, "q_nb"))
        for f in ("pos_sigma_n", "vel_sigma_n", "att_sigma", "gyro_bias", "accel_bias",
                  "gyro_bias_sigma", "accel_bias_sigma"):
            v = getattr(self, f)
            if v is not None:
                object.__setattr__(self, f, _ro(v, float, (3,), stream=s, name=f, n=n))
        if (self.cov_t is None) != (self.nav_cov is None):
            raise DataValidationError("cov_t and nav_cov go together", stream=s)
        if self.cov_t is not None:
            ct = _ro(self.cov_t, stream=s, name="cov_t")
            _check_time(ct, s + ".cov_t")
            object.__setattr__(self, "cov_t", ct)
            object.__setattr__(self, "nav_cov", _ro(self.nav_cov, float, (9, 9), stream=s,
                                                    name="nav_cov", n=ct.size))

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def R_nb(self) -> np.ndarray:
        from .frames import quat_to_dcm
        return quat_to_dcm(self.q_nb)

    @property
    def euler(self) -> np.ndarray:
        """(roll, pitch, yaw) in radians, yaw in (-pi, pi]."""
        from .frames import quat_to_euler
        return quat_to_euler(self.q_nb)

    def replace(self, **changes) -> "Trajectory":
        return dataclasses.replace(self, **changes)

    def select(self, mask) -> "Trajectory":
        """Rows where ``mask`` (bool or index array) holds; the covariance epochs are kept
        inside the new time span."""
        idx = np.asarray(mask)
        ch = {}
        for f in ("t", "lla", "vel_n", "q_nb", "pos_sigma_n", "vel_sigma_n", "att_sigma",
                  "gyro_bias", "accel_bias", "gyro_bias_sigma", "accel_bias_sigma"):
            v = getattr(self, f)
            ch[f] = None if v is None else v[idx]
        if self.cov_t is not None and ch["t"].size:
            k = (self.cov_t >= ch["t"][0]) & (self.cov_t <= ch["t"][-1])
            ch["cov_t"], ch["nav_cov"] = self.cov_t[k], self.nav_cov[k]
        return dataclasses.replace(self, **ch)


@dataclass(frozen=True, eq=False)
class LandmarkMap:
    """Estimated (or true) landmark positions with optional NED 1-sigma and full covariance."""

    landmark_id: np.ndarray  #: (L,) int
    lla: np.ndarray  #: (L, 3)
    sigma_n: np.ndarray | None = None  #: (L, 3) m
    cov_n: np.ndarray | None = None  #: (L, 3, 3) NED m^2

    def __post_init__(self):
        ids = _ro(np.ravel(self.landmark_id), np.int64, None, stream="map", name="landmark_id")
        object.__setattr__(self, "landmark_id", ids)
        object.__setattr__(self, "lla", _ro(self.lla, float, (3,), stream="map", name="lla", n=ids.size))
        if self.sigma_n is not None:
            object.__setattr__(self, "sigma_n", _ro(self.sigma_n, float, (3,), stream="map",
                                                    name="sigma_n", n=ids.size))
        if self.cov_n is not None:
            object.__setattr__(self, "cov_n", _ro(self.cov_n, float, (3, 3), stream="map",
                                                  name="cov_n", n=ids.size))
        if len(set(ids.tolist())) != ids.size:
            raise DataValidationError("duplicated landmark id", stream="map")

    def __len__(self) -> int:
        return int(self.landmark_id.size)


# ----------------------------------------------------------------- flight log

#: "file": a real log on its files' own clock (not GPS time, e.g. the gtsam KITTI files)
TIME_SYSTEMS = ("sim", "gpst", "file")


@dataclass(frozen=True, eq=False)
class FlightMeta:
    """What is known about a flight besides its samples."""

    name: str
    imu_noise: ImuNoiseSpec
    lever_arm_b: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: GNSS antenna, FRD m
    R_body_imu: np.ndarray = field(default_factory=lambda: np.eye(3))  #: rotation applied at import
    time_system: str = "sim"  #: "sim" (t=0 at start), "gpst" (GPS seconds, no leap seconds), "file"
    time_ref_s: float = 0.0  #: add to every t to get the log's clock
    provenance: str = ""
    scenario: str = ""  #: the scenario TOML text, for simulated logs
    seed: int | None = None
    extra: Mapping[str, str] = field(default_factory=dict)  #: free-form string attributes

    def __post_init__(self):
        la = np.array(self.lever_arm_b, float).reshape(3)
        if not np.isfinite(la).all():
            raise DataValidationError("lever_arm_b must be finite", stream="meta")
        la.setflags(write=False)
        object.__setattr__(self, "lever_arm_b", la)
        R = np.array(self.R_body_imu, float).reshape(3, 3)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise DataValidationError("R_body_imu is not a rotation matrix", stream="meta")
        R.setflags(write=False)
        object.__setattr__(self, "R_body_imu", R)
        if self.time_system not in TIME_SYSTEMS:
            raise DataValidationError(f"time_system must be one of {TIME_SYSTEMS}", stream="meta")
        if not math.isfinite(self.time_ref_s):
            raise DataValidationError("time_ref_s must be finite", stream="meta")
        object.__setattr__(self, "extra", _freeze_mapping(self.extra))


@dataclass(frozen=True, eq=False)
class FlightLog:
    """One flight on one clock: IMU, GNSS, landmark observations, the aircraft sensors (barometer,
    magnetometer, airspeed) where present, and truth (simulation, or a log's ground truth).

    Truth and the autopilot's ``onboard`` estimate are for evaluation only; estimators never read
    ``truth``, ``landmarks_truth``, ``imu_errors_truth`` or ``onboard``.
    """

    meta: FlightMeta
    imu: ImuSamples
    gnss: GnssFixes | None = None
    landmarks: tuple[LandmarkObs, ...] = ()
    truth: Trajectory | None = None
    landmarks_truth: LandmarkMap | None = None
    imu_errors_truth: Mapping[str, object] | None = None  #: JSON-able, the drawn IMU errors
    baro: BaroSamples | None = None
    mag: MagSamples | None = None
    airspeed: AirspeedSamples | None = None
    #: the autopilot's own in-flight estimate (PX4 EKF2, ArduPilot EKF3), for comparison only
    onboard: Trajectory | None = None

    def __post_init__(self):
        if len(self.imu) < 2:
            raise DataValidationError("a flight log needs at least 2 IMU samples", stream="imu")
        object.__setattr__(self, "landmarks", tuple(self.landmarks))
        t0, t1 = float(self.imu.t[0]), float(self.imu.t[-1])
        streams = [("gnss", self.gnss), ("baro", self.baro), ("mag", self.mag),
                   ("airspeed", self.airspeed)]
        streams += [(f"landmarks[{o.kind}]", o) for o in self.landmarks]
        for name, s in streams:
            if s is None or len(s) == 0:
                continue
            if s.t[-1] < t0 or s.t[0] > t1:
                raise DataValidationError(
                    f"time span [{s.t[0]:.3f}, {s.t[-1]:.3f}] does not overlap the IMU's "
                    f"[{t0:.3f}, {t1:.3f}] (times relative to {self.meta.time_ref_s:.3f})",
                    stream=name)

    @property
    def t_span(self) -> tuple[float, float]:
        return float(self.imu.t[0]), float(self.imu.t[-1])

    @property
    def duration_s(self) -> float:
        return float(self.imu.t[-1] - self.imu.t[0])

    def replace(self, **changes) -> "FlightLog":
        return dataclasses.replace(self, **changes)

    def without_truth(self) -> "FlightLog":
        """The log as an estimator may see it."""
        return dataclasses.replace(self, truth=None, landmarks_truth=None, imu_errors_truth=None,
                                   onboard=None)


# ----------------------------------------------------------------------------- vehicle

VEHICLE_KINDS = ("car",)


@dataclass(frozen=True)
class VehicleSpec:
    """What the manifest's ``[vehicle]`` says about the platform (``FlightMeta.extra`` holds it
    as strings, :meth:`to_extra` / :meth:`from_extra`): a ``"car"`` gets the EKF's
    non-holonomic constraint (slamnav/ekf/nhc.py)."""

    kind: str  #: "car"
    #: the IMU's (roll, pitch, yaw) in the vehicle frame, deg: R_vb = euler_to_dcm(...), as
    #: R_nb is the body's attitude in NED
    mounting_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in VEHICLE_KINDS:
            raise ConfigError(f"must be one of {', '.join(VEHICLE_KINDS)}, got {self.kind!r}",
                              key="vehicle.kind")
        a = self.mounting_rpy_deg
        if len(a) != 3 or not all(math.isfinite(x) and abs(x) <= 180.0 for x in a):
            raise ConfigError("must be [roll, pitch, yaw] in degrees, each within +-180",
                              key="vehicle.mounting_rpy_deg")

    @property
    def R_vb(self) -> np.ndarray:
        """Rotation IMU body FRD -> vehicle frame (``v_v = R_vb v_b``)."""
        from .frames import euler_to_dcm
        return euler_to_dcm(np.radians(np.asarray(self.mounting_rpy_deg, float)))

    def to_extra(self) -> dict[str, str]:
        """As ``FlightMeta.extra`` strings (kept by the native log)."""
        return {"vehicle_kind": self.kind,
                "vehicle_mounting_rpy_deg": json.dumps(list(self.mounting_rpy_deg))}

    @staticmethod
    def from_extra(extra) -> "VehicleSpec | None":
        if "vehicle_kind" not in extra:
            return None
        rpy = json.loads(extra.get("vehicle_mounting_rpy_deg", "[0, 0, 0]"))
        return VehicleSpec(str(extra["vehicle_kind"]), tuple(float(a) for a in rpy))
