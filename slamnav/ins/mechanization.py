"""WGS-84 strapdown mechanization in the local NED frame.

Frames and units: body FRD, navigation NED, position geodetic ``(lat_rad, lon_rad, h_m)``,
attitude ``q_nb`` (body -> NED, scalar first), SI units.

Algorithm per IMU interval (t_{k-1}, t_k] (the two-sample scheme of Savage / KF-GINS):

- attitude: body rotation vector ``dth_k + (dth_{k-1} x dth_k) / 12`` (coning correction),
  navigation-frame rotation ``(w_ie + w_en) dt`` at mid-interval position and velocity;
- velocity: ``dv_k + dth_k x dv_k / 2`` (rotation compensation) ``+ (dth_{k-1} x dv_k +
  dv_{k-1} x dth_k) / 12`` (sculling), rotated to NED with the half-interval navigation-frame
  rotation; plus ``(g_n - (2 w_ie + w_en) x v) dt`` with WGS-84 normal gravity (Somigliana with
  height), Earth rate and transport rate;
- position: trapezoidal in latitude, longitude and height with the WGS-84 radii of curvature.

Inputs are increments (``dth`` rad, ``dvel`` m/s over each interval) or rates (rad/s, m/s^2),
which :func:`increments_from_rates` turns into increments. The per-sample loop is compiled with
numba (:mod:`slamnav.ins._kernels`): ~0.2 µs per sample here, the Python/numpy form of the same
loop costs ~100x more.

:func:`nav_derivatives` gives the continuous-time equations the discrete scheme integrates; the
error model's Jacobians are checked against it by central differences.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import geo
from ..errors import DataValidationError
from ..frames import quat_normalize, skew
from . import _kernels

RATE_INTEGRATION = ("trapezoid", "rectangular")


@dataclass(frozen=True, eq=False)
class NavState:
    """One navigation state: position of the IMU, NED velocity, attitude body FRD -> NED."""

    lla: np.ndarray  #: (3,) lat_rad, lon_rad, h_m
    v_n: np.ndarray  #: (3,) m/s NED
    q_nb: np.ndarray  #: (4,) scalar first

    def as_vector(self) -> np.ndarray:
        return np.concatenate([np.asarray(self.lla, float), np.asarray(self.v_n, float),
                               quat_normalize(np.asarray(self.q_nb, float))])

    @staticmethod
    def from_vector(x) -> "NavState":
        x = np.asarray(x, float)
        return NavState(x[0:3].copy(), x[3:6].copy(), x[6:10].copy())


@dataclass(frozen=True, eq=False)
class ImuErrorParams:
    """Instrument errors removed from every sample ("measured minus true"), body FRD.

    See :mod:`slamnav.ins._kernels` for the measurement model they invert."""

    gyro_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: rad/s
    gyro_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: unitless
    accel_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: m/s^2
    accel_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: unitless
    accel_misalign: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: paper's (delta_yx, delta_yz, delta_zx), rad
    gyro_gdep: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: rad/s per g along the gyro's own axis

    def as_vector(self) -> np.ndarray:
        return np.concatenate([np.asarray(v, float).reshape(3) for v in (
            self.gyro_bias, self.gyro_scale, self.accel_bias, self.accel_scale,
            self.accel_misalign, self.gyro_gdep)])

    @staticmethod
    def from_vector(p) -> "ImuErrorParams":
        p = np.asarray(p, float)
        return ImuErrorParams(*(p[3 * i:3 * i + 3].copy() for i in range(6)))


def increments_from_rates(t, gyro, accel, method: str = "trapezoid"):
    """Angle/velocity increments over (t_{k-1}, t_k] from rate samples at t_k.

    ``method="trapezoid"`` averages the two ends (second order for point samples of the rate);
    ``"rectangular"`` uses the sample at t_k (exact for interval-averaged outputs). The first
    sample has no interval: its increments and ``dt`` are 0. Returns ``(dth, dvel, dt)``."""
    if method not in RATE_INTEGRATION:
        raise ValueError(f"method must be one of {RATE_INTEGRATION}, got {method!r}")
    t = np.asarray(t, float)
    w = np.asarray(gyro, float)
    f = np.asarray(accel, float)
    dt = np.zeros_like(t)
    dt[1:] = np.diff(t)
    if method == "trapezoid":
        wm = np.empty_like(w)
        fm = np.empty_like(f)
        wm[0], fm[0] = w[0], f[0]
        wm[1:] = 0.5 * (w[1:] + w[:-1])
        fm[1:] = 0.5 * (f[1:] + f[:-1])
    else:
        wm, fm = w, f
    return wm * dt[:, None], fm * dt[:, None], dt


def mechanize(nav0: NavState, dth, dvel, dt, imu_errors: ImuErrorParams | None = None) -> np.ndarray:
    """Integrate increments from ``nav0``; returns (N, 10) ``[lat, lon, h, vN, vE, vD, qw..qz]``
    after each interval (rows with ``dt == 0`` repeat the state)."""
    dth = np.ascontiguousarray(dth, float)
    dvel = np.ascontiguousarray(dvel, float)
    dt = np.ascontiguousarray(dt, float)
    if dth.shape != dvel.shape or dth.ndim != 2 or dth.shape[1] != 3 or dt.shape != dth.shape[:1]:
        raise DataValidationError(f"increment shapes do not match: {dth.shape}, {dvel.shape}, "
                                  f"{dt.shape}", stream="imu")
    par = (imu_errors or ImuErrorParams()).as_vector()
    out = np.empty((dth.shape[0], _kernels.N_NAV))
    _kernels.mechanize_run(nav0.as_vector(), par, dth, dvel, dt, out)
    return out


def mechanize_rates(nav0: NavState, t, gyro_b, accel_b, imu_errors: ImuErrorParams | None = None,
                    method: str = "trapezoid") -> np.ndarray:
    """:func:`mechanize` on rate samples (rad/s, m/s^2 body FRD); ``nav0`` is the state at
    ``t[0]``; row k of the result is the state at ``t[k]``."""
    dth, dvel, dt = increments_from_rates(t, gyro_b, accel_b, method)
    return mechanize(nav0, dth, dvel, dt, imu_errors)


def nav_derivatives(lla, v_n, R_nb, omega_ib_b, f_b):
    """Continuous-time strapdown equations in NED (the model the discrete scheme integrates):

    ``lla_dot`` from the WGS-84 radii, ``v_dot = R_nb f_b - (2 w_ie + w_en) x v + g_n``,
    ``R_dot = R_nb [w_ib_b x] - [w_in_n x] R_nb``. Returns ``(lla_dot, v_dot, R_dot)``."""
    lla = np.asarray(lla, float)
    v_n = np.asarray(v_n, float)
    R_nb = np.asarray(R_nb, float)
    lat, h = lla[0], lla[2]
    w_ie = geo.earth_rate_n(lat)
    w_en = geo.transport_rate_n(lat, h, v_n)
    lla_dot = geo.lla_rates(lat, h, v_n)
    v_dot = R_nb @ np.asarray(f_b, float) - np.cross(2.0 * w_ie + w_en, v_n) + geo.gravity_n(lat, h)
    R_dot = R_nb @ skew(np.asarray(omega_ib_b, float)) - skew(w_ie + w_en) @ R_nb
    return lla_dot, v_dot, R_dot
