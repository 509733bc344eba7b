"""The true trajectory as smooth functions of time.

Speed ``V``, heading ``psi``, flight-path angle ``gamma`` and roll ``phi`` are quintic
interpolating B-splines through the knots of :mod:`slamnav.sim.dynamics` (C4, so the rates and
accelerations the IMU synthesis needs are exact analytic derivatives). The body has no sideslip
and no angle of attack: yaw = ``psi``, pitch = ``gamma``, so ``R_nb = Rz(psi) Ry(gamma) Rx(phi)``
and ``v_air_n = V [cos g cos psi, cos g sin psi, -sin g]``, the velocity relative to the air;
the ground velocity ``v_n`` adds the wind (:mod:`slamnav.sim.wind`; none by default).

Position is the integral of ``geo.lla_rates(v_n)`` on the IMU time grid by composite Simpson
(velocities at the grid points and midpoints; local error O(dt^5)); between grid points it is
a cubic Hermite interpolant with the exact rates as slopes (used for jittered IMU instants and
GNSS latency).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline, make_interp_spline

from .. import geo
from ..frames import euler_to_dcm
from .dynamics import KnotTrack


@dataclass(frozen=True, eq=False)
class TruthState:
    """True state at times ``t``: geodetic position (rad, rad, m), NED velocity (m/s) and its
    time derivative ``a_n`` (m/s^2), Euler (roll, pitch, yaw) rad, ``R_nb`` (body FRD -> NED)
    and the body rate relative to NED ``omega_nb_b`` (rad/s, FRD)."""

    t: np.ndarray
    lla: np.ndarray
    v_n: np.ndarray
    a_n: np.ndarray
    rpy: np.ndarray
    R_nb: np.ndarray
    omega_nb_b: np.ndarray


class TruthModel:
    """``wind`` (a :class:`~slamnav.sim.wind.WindField`, optional): the path is flown in the
    air mass, the ground velocity is the air velocity plus the wind."""

    def __init__(self, knots: KnotTrack, lla0, t_grid: np.ndarray, wind=None):
        self.wind = wind
        ys = (knots.speed, knots.heading, knots.gamma, knots.roll)
        self._spl = [make_interp_spline(knots.t, y, k=5) for y in ys]
        self._dspl = [s.derivative() for s in self._spl]
        self.t_min, self.t_max = float(knots.t[0]), float(knots.t[-1])
        self.t_grid = np.asarray(t_grid, float)
        self.lla_grid = self._integrate_position(np.asarray(lla0, float))
        rates = geo.lla_rates(self.lla_grid[:, 0], self.lla_grid[:, 2],
                              self.velocity(self.t_grid)[0])
        self._pos = CubicHermiteSpline(self.t_grid, self.lla_grid, rates, axis=0)

    # ------------------------------------------------------------ path functions
    def path(self, t):
        """(V, psi, gamma, phi) and their time derivatives at ``t``: two (n, 4) arrays."""
        t = np.asarray(t, float)
        val = np.stack([s(t) for s in self._spl], axis=-1)
        der = np.stack([s(t) for s in self._dspl], axis=-1)
        return val, der

    def velocity(self, t):
        """NED ground velocity and acceleration (m/s, m/s^2) at ``t``."""
        val, der = self.path(t)
        return self._ground(t, *_velocity(val, der))

    def air_velocity(self, t) -> np.ndarray:
        """NED velocity relative to the air mass (m/s) at ``t``."""
        return _velocity(*self.path(t))[0]

    def _ground(self, t, v_air, a_air):
        if self.wind is None:
            return v_air, a_air
        w, dw = self.wind.at(t)
        return v_air + w, a_air + dw

    def _integrate_position(self, lla0):
        t = self.t_grid
        dt = np.diff(t)
        tm = 0.5 * (t[1:] + t[:-1])
        v_k = self.velocity(t)[0]
        v_m = self.velocity(tm)[0]

        def cum(f_k, f_m):
            out = np.zeros(t.size)
            np.cumsum(dt / 6.0 * (f_k[:-1] + 4.0 * f_m + f_k[1:]), out=out[1:])
            return out

        h = lla0[2] + cum(-v_k[:, 2], -v_m[:, 2])
        h_m = 0.5 * (h[1:] + h[:-1])
        lat = np.full(t.size, lla0[0])
        for _ in range(3):
            lat_m = 0.5 * (lat[1:] + lat[:-1])
            lat = lla0[0] + cum(v_k[:, 0] / (geo.radii(lat)[0] + h),
                                v_m[:, 0] / (geo.radii(lat_m)[0] + h_m))
        lat_m = 0.5 * (lat[1:] + lat[:-1])
        lon = lla0[1] + cum(v_k[:, 1] / ((geo.radii(lat)[1] + h) * np.cos(lat)),
                            v_m[:, 1] / ((geo.radii(lat_m)[1] + h_m) * np.cos(lat_m)))
        return np.column_stack([lat, lon, h])

    def position(self, t):
        return self._pos(np.asarray(t, float))

    # ------------------------------------------------------------ full state
    def state(self, t, *, on_grid: slice | None = None) -> TruthState:
        """True state at ``t``; ``on_grid`` (a slice of the IMU grid equal to ``t``) skips the
        position interpolation."""
        t = np.asarray(t, float)
        if t.size and (t.min() < self.t_min - 1e-9 or t.max() > self.t_max + 1e-9):
            raise ValueError(f"truth evaluated outside [{self.t_min}, {self.t_max}] s")
        val, der = self.path(t)
        v_n, a_n = self._ground(t, *_velocity(val, der))
        lla = self.lla_grid[on_grid] if on_grid is not None else self.position(t)
        roll, pitch, yaw = val[:, 3], val[:, 2], val[:, 1]
        droll, dpitch, dyaw = der[:, 3], der[:, 2], der[:, 1]
        rpy = np.column_stack([roll, pitch, yaw])
        R_nb = euler_to_dcm(rpy)
        sr, cr, sp, cp = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
        omega_nb_b = np.column_stack([droll - dyaw * sp,
                                      dpitch * cr + dyaw * sr * cp,
                                      -dpitch * sr + dyaw * cr * cp])
        return TruthState(t, lla, v_n, a_n, rpy, R_nb, omega_nb_b)


def _velocity(val, der):
    V, psi, gam = val[:, 0], val[:, 1], val[:, 2]
    dV, dpsi, dgam = der[:, 0], der[:, 1], der[:, 2]
    cg, sg, cp, sp = np.cos(gam), np.sin(gam), np.cos(psi), np.sin(psi)
    v_n = np.column_stack([V * cg * cp, V * cg * sp, -V * sg])
    a_n = np.column_stack([
        dV * cg * cp - V * sg * dgam * cp - V * cg * sp * dpsi,
        dV * cg * sp - V * sg * dgam * sp + V * cg * cp * dpsi,
        -dV * sg - V * cg * dgam,
    ])
    return v_n, a_n
