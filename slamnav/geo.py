"""WGS-84 geodesy: ellipsoid constants, LLA/ECEF/local-frame conversions, radii of curvature,
normal gravity, Earth rate and transport rate.

Internal angles are radians. Positions ``lla`` are arrays ``(..., 3)`` of
``(lat_rad, lon_rad, h_m)`` (ellipsoidal height). Vectors written ``*_n`` are in local NED.
LLA <-> ECEF and the local tangent frames go through pymap3d; the formulas of navigation
(radii, gravity, rates) are written here because the mechanization needs them vectorised.
"""

from __future__ import annotations

import functools

import numpy as np

# WGS-84 defining constants (NIMA TR8350.2, 3rd ed., table 3.1)
A = 6378137.0  # semi-major axis, m
F = 1.0 / 298.257223563  # flattening
GM = 3.986004418e14  # m^3/s^2
OMEGA_E = 7.292115e-5  # Earth rotation rate, rad/s
# derived
B = A * (1.0 - F)  # semi-minor axis
E2 = F * (2.0 - F)  # first eccentricity squared
# Normal gravity (TR8350.2 eq. 4-1, Somigliana) constants
GAMMA_E = 9.7803253359  # normal gravity at the equator, m/s^2
GAMMA_P = 9.8321849378  # normal gravity at the poles, m/s^2
K_SOMIGLIANA = 0.00193185265241  # (b gamma_p)/(a gamma_e) - 1, as published in TR8350.2
M_GRAV = 0.00344978650684  # omega^2 a^2 b / GM, as published in TR8350.2



@functools.cache
def _pymap3d_wgs84():
    """pymap3d and its WGS-84 ellipsoid, imported at the first conversion (its import, with
    dateutil's parser, is ~0.05-0.1 s that an ``ekf`` run, which converts nothing, never needs)."""
    import pymap3d

    return pymap3d, pymap3d.Ellipsoid.from_name("wgs84")


def radii(lat_rad):
    """Meridian (R_M, north-south) and prime-vertical (R_N, east-west) radii of curvature, m."""
    s2 = np.sin(lat_rad) ** 2
    w = np.sqrt(1.0 - E2 * s2)
    r_n = A / w
    r_m = A * (1.0 - E2) / w**3
    return r_m, r_n


def normal_gravity(lat_rad, h_m):
    """Magnitude of WGS-84 normal gravity (Somigliana) with the second-order height correction.

    TR8350.2 eqs. (4-1) and (4-3). Includes the centrifugal part (an Earth-fixed quantity).
    """
    s2 = np.sin(lat_rad) ** 2
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / np.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_GRAV - 2.0 * F * s2) * h_m + 3.0 / A**2 * h_m**2)


def gravity_n(lat_rad, h_m):
    """Normal gravity vector in NED (points down: ``[0, 0, g]``). Deflection of the normal-gravity
    direction from the ellipsoid normal with height (< 1e-5 rad below 10 km) is neglected."""
    g = np.asarray(normal_gravity(lat_rad, h_m), dtype=float)
    out = np.zeros(g.shape + (3,))
    out[..., 2] = g
    return out


def earth_rate_n(lat_rad):
    """Earth rotation rate omega_ie expressed in NED, rad/s."""
    lat = np.asarray(lat_rad, dtype=float)
    out = np.zeros(lat.shape + (3,))
    out[..., 0] = OMEGA_E * np.cos(lat)
    out[..., 2] = -OMEGA_E * np.sin(lat)
    return out


def transport_rate_n(lat_rad, h_m, v_n):
    """Transport rate omega_en (rotation of NED relative to the Earth) in NED, rad/s."""
    v_n = np.asarray(v_n, dtype=float)
    r_m, r_n = radii(lat_rad)
    out = np.empty(np.broadcast_shapes(np.shape(lat_rad), v_n.shape[:-1]) + (3,))
    out[..., 0] = v_n[..., 1] / (r_n + h_m)
    out[..., 1] = -v_n[..., 0] / (r_m + h_m)
    out[..., 2] = -v_n[..., 1] * np.tan(lat_rad) / (r_n + h_m)
    return out


def lla_rates(lat_rad, h_m, v_n):
    """Time derivatives (lat_dot, lon_dot, h_dot) of geodetic coordinates from NED velocity."""
    v_n = np.asarray(v_n, dtype=float)
    r_m, r_n = radii(lat_rad)
    lat_dot = v_n[..., 0] / (r_m + h_m)
    lon_dot = v_n[..., 1] / ((r_n + h_m) * np.cos(lat_rad))
    h_dot = -v_n[..., 2]
    return np.stack([lat_dot, lon_dot, h_dot], axis=-1)


def lla_to_ecef(lla):
    """Geodetic (lat_rad, lon_rad, h_m) -> ECEF metres, ``(..., 3)``."""
    return _pymap3d("geodetic2ecef", lla)


def ecef_to_lla(xyz):
    """ECEF metres -> geodetic (lat_rad, lon_rad, h_m), ``(..., 3)``."""
    return _pymap3d("ecef2geodetic", xyz)


def _pymap3d(name: str, x, origin_lla=None) -> np.ndarray:
    """pymap3d's conversion ``name`` (WGS-84, radians) on the last axis of ``x`` (``(..., 3)``),
    about ``origin_lla`` for the local-frame ones."""
    pymap3d, ell = _pymap3d_wgs84()
    x = np.asarray(x, dtype=float)
    about = () if origin_lla is None else tuple(np.asarray(origin_lla, dtype=float)[:3])
    a, b, c = getattr(pymap3d, name)(x[..., 0], x[..., 1], x[..., 2], *about, ell=ell, deg=False)
    return _stack3(a, b, c, x.shape[:-1])


def _stack3(a, b, c, shape) -> np.ndarray:
    """Stack pymap3d's outputs, which may come back as scalars for one-element inputs."""
    return np.stack([np.broadcast_to(np.asarray(v, float), shape) for v in (a, b, c)], axis=-1)


def R_en(lat_rad, lon_rad):
    """Rotation matrix from local NED to ECEF at (lat, lon): ``x_e = R_en @ x_n``."""
    sl, cl = np.sin(lat_rad), np.cos(lat_rad)
    so, co = np.sin(lon_rad), np.cos(lon_rad)
    return np.array([
        [-sl * co, -so, -cl * co],
        [-sl * so, co, -cl * so],
        [cl, 0.0 * cl, -sl],
    ]) if np.ndim(lat_rad) == 0 else np.stack([
        np.stack([-sl * co, -so, -cl * co], -1),
        np.stack([-sl * so, co, -cl * so], -1),
        np.stack([cl, np.zeros_like(cl), -sl], -1),
    ], -2)


def lla_to_ned(lla, origin_lla):
    """Geodetic points -> local NED metres about ``origin_lla`` (tangent plane at the origin)."""
    return _pymap3d("geodetic2ned", lla, origin_lla)


def ned_to_lla(ned, origin_lla):
    """Local NED metres about ``origin_lla`` -> geodetic (lat_rad, lon_rad, h_m)."""
    return _pymap3d("ned2geodetic", ned, origin_lla)


def lla_to_enu(lla, origin_lla):
    """Geodetic points -> local ENU metres about ``origin_lla``."""
    ned = lla_to_ned(lla, origin_lla)
    return np.stack([ned[..., 1], ned[..., 0], -ned[..., 2]], axis=-1)


def enu_to_lla(enu, origin_lla):
    """Local ENU metres about ``origin_lla`` -> geodetic (lat_rad, lon_rad, h_m)."""
    enu = np.asarray(enu, dtype=float)
    return ned_to_lla(np.stack([enu[..., 1], enu[..., 0], -enu[..., 2]], axis=-1), origin_lla)


def lla_diff_to_ned(lla, lla_ref):
    """Small geodetic differences ``lla - lla_ref`` as NED metres, using the radii at ``lla_ref``.

    Exact to first order; the usual way to express navigation errors in metres."""
    lla = np.asarray(lla, dtype=float)
    ref = np.asarray(lla_ref, dtype=float)
    r_m, r_n = radii(ref[..., 0])
    dlon = (lla[..., 1] - ref[..., 1] + np.pi) % (2 * np.pi) - np.pi
    dn = (lla[..., 0] - ref[..., 0]) * (r_m + ref[..., 2])
    de = dlon * (r_n + ref[..., 2]) * np.cos(ref[..., 0])
    dd = -(lla[..., 2] - ref[..., 2])
    return np.stack([dn, de, dd], axis=-1)


def ned_offset_to_lla(lla_ref, d_ned):
    """Apply a small NED displacement (metres) to a geodetic position (first order)."""
    ref = np.asarray(lla_ref, dtype=float)
    d = np.asarray(d_ned, dtype=float)
    r_m, r_n = radii(ref[..., 0])
    lat = ref[..., 0] + d[..., 0] / (r_m + ref[..., 2])
    lon = ref[..., 1] + d[..., 1] / ((r_n + ref[..., 2]) * np.cos(ref[..., 0]))
    h = ref[..., 2] - d[..., 2]
    return np.stack([lat, lon, h], axis=-1)
