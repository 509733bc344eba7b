"""Initial values of the keyframes without a GNSS fix from the air data (pure numpy).

The graph's dead reckoning (:mod:`.problem`) integrates the IMU with zero bias, so in a long GNSS
denial its positions end kilometres off, and Levenberg-Marquardt, started there, can settle in a
wrong minimum of the (strongly non-linear) airspeed factors. Where the log has the aircraft
sensors, each keyframe without a fix is instead placed as an air-data navigator would:

- **heading**: the dead-reckoned attitude rotated about the local down axis so that the
  magnetometer's tilt-compensated heading points at the WMM declination (:func:`heading_error`);
- **height**: the barometer minus its offset, learnt at the fixes before (``h = h_baro - b``);
  vertical velocity: their change since the keyframe before (causal, as the dead
  reckoning is, so the online solvers may use these values too);
- **horizontal velocity**: the air-relative velocity (airspeed ``tas``, zero sideslip:
  perpendicular to the body's y axis) plus the wind, learnt at the fixes before as
  ``w = v - a`` (GNSS velocity minus air velocity);
- **horizontal position**: the trapezoidal integral of those velocities from the last fix.

Only keyframes more than ``_MIN_GAP_S`` after the last fix are replaced: those between the fixes
of a GNSS stream keep the dead reckoning.

The offset and the wind are running means over the fixes (time constant ``_LEARN_S``); a
sensor that is absent or off leaves its part of the dead reckoning as it was.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..config.aircraft import AircraftConfig, fused_sensors
from ..frames import euler_to_dcm
from ..geomag import flight_year, wmm_declination_rad
from .aircraft_errors import heading_error

log_ = logging.getLogger(__name__)

_LEARN_S = 30.0  # s: time constant of the running wind / baro-offset means at the fixes
#: s: keyframes at most this long after a fix keep the dead reckoning (the keyframes between
#: the fixes of a GNSS stream: over a second the zero-bias dead reckoning is within
#: centimetres, the air data's wind alone is about 1 m/s uncertain)
_MIN_GAP_S = 1.0


def _nearest(t_s, values, ok, t: float, tol_s: float):
    """The finite sample nearest ``t`` (within ``tol_s``), or None."""
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return None
    i = int(np.clip(np.searchsorted(t_s[idx], t), 1, max(idx.size - 1, 1)))
    j = min((idx[i - 1], idx[min(i, idx.size - 1)]), key=lambda n: abs(t_s[n] - t))
    return values[j] if abs(t_s[j] - t) <= tol_s else None


def air_velocity_ne(R_nb: np.ndarray, tas: float, v_down: float) -> np.ndarray | None:
    """The horizontal (N, E) air-relative velocity of airspeed ``tas`` and vertical speed
    ``v_down`` with zero sideslip (perpendicular to the body y axis ``R_nb[:, 1]``), forward
    along the body x axis; None when the body y axis is vertical or ``|v_down| >= tas``."""
    y_b, x_b = R_nb[:, 1], R_nb[:, 0]
    y_h = float(np.hypot(y_b[0], y_b[1]))
    a_h2 = tas * tas - v_down * v_down
    if y_h < 1e-3 or a_h2 <= 0.0:
        return None
    u = y_b[:2] / y_h
    along_y = -v_down * y_b[2] / y_h  # a . y_b = 0
    across2 = a_h2 - along_y * along_y
    if across2 < 0.0:
        return None
    fwd = np.array([u[1], -u[0]])
    if fwd @ x_b[:2] < 0.0:
        fwd = -fwd
    return math.sqrt(across2) * fwd + along_y * u


def _yaw_from_mag(R_n0b, R_n0n, m_b, decl):
    """``R_n0b`` turned about the local down axis so that its compass heading error is zero."""
    e = float(heading_error(R_n0b, R_n0n, m_b, decl)[0][0])
    return R_n0n @ euler_to_dcm(np.array([0.0, 0.0, -e])) @ R_n0n.T @ R_n0b


class _Sensors:
    """The log's fused aircraft streams, looked up at the keyframes."""

    def __init__(self, log, cfg: AircraftConfig, frame):
        used = fused_sensors(log, cfg)
        self.baro = log.baro if "baro" in used else None
        self.mag = log.mag if "mag" in used else None
        self.air = log.airspeed if "airspeed" in used else None
        o = frame.origin_lla
        self.decl = (wmm_declination_rad(o[0], o[1], o[2], flight_year(log, cfg.mag_date_year))
                     if self.mag is not None else 0.0)

    @staticmethod
    def _at(s, values, ok, t):
        tol = float(np.median(np.diff(s.t))) if len(s) > 1 else 1.0
        return _nearest(np.asarray(s.t, float), values, ok, t, tol)

    def height(self, t):
        b = self.baro
        return None if b is None else self._at(b, b.height_m, np.isfinite(b.height_m), t)

    def field(self, t):
        m = self.mag
        return None if m is None else self._at(m, m.field_b, np.isfinite(m.field_b).all(axis=1), t)

    def tas(self, t):
        a = self.air
        return None if a is None else self._at(a, a.tas_mps, np.isfinite(a.tas_mps), t)


def air_initial_values(log, cfg: AircraftConfig, frame, kf_t, fix, Rs, ps, vs) -> int:
    """Replace, in place, the initial ``Rs``, ``ps``, ``vs`` (n0) of the keyframes without a
    fix (``fix[k] < 0``) more than ``_MIN_GAP_S`` after the last fix by the air-data navigation
    above; returns how many keyframes were replaced."""
    sen = _Sensors(log, cfg, frame)
    if sen.baro is None and sen.mag is None and sen.air is None:
        return 0
    wind = offset = t_fix = None
    n = 0
    for k in range(kf_t.size):
        t = float(kf_t[k])
        if fix[k] < 0 and k > 0 and t - t_fix <= _MIN_GAP_S:
            continue  # between two fixes of a GNSS stream: the dead reckoning is better
        gap = fix[k] < 0 and k > 0
        # local level at the fix, or (in a gap) at the keyframe before: the dead-reckoned
        # position of this one may be kilometres off
        R_n0n = frame.R_n0n(frame.to_lla(ps[k - 1] if gap else ps[k]))
        m_b = sen.field(t)
        R_n0b = (Rs[k] if m_b is None
                 else _yaw_from_mag(Rs[k], R_n0n, np.asarray(m_b, float), sen.decl))
        if gap:
            Rs[k] = R_n0b
        R_nb = R_n0n.T @ R_n0b
        if not gap:
            w_ema = 1.0 - math.exp(-(t - t_fix) / _LEARN_S) if t_fix is not None else 1.0
            wind, offset = _learn(frame, ps[k], R_n0n.T @ vs[k], R_nb, sen.height(t), sen.tas(t),
                                  wind, offset, w_ema)
            t_fix = t
            continue
        n += _step(k, frame, kf_t, sen, R_nb, ps, vs, wind, offset)
    log_.debug("air-data initial values at %d keyframes", n)
    return n


def _learn(frame, p_n0, v_ned, R_nb, h_b, tas, wind, offset, w_ema):
    """The running means of the wind (N, E) and the baro offset updated at a fix."""
    if h_b is not None:
        b = float(h_b) - float(frame.to_lla(p_n0)[2])
        offset = b if offset is None else offset + w_ema * (b - offset)
    a = air_velocity_ne(R_nb, float(tas), float(v_ned[2])) if tas is not None else None
    if a is not None:
        w_k = v_ned[:2] - a
        wind = w_k if wind is None else wind + w_ema * (w_k - wind)
    return wind, offset


def _step(k, frame, kf_t, sen, R_nb, ps, vs, wind, offset) -> int:
    """One keyframe without a fix: vertical from the baro, horizontal from airspeed + wind,
    position integrated from keyframe k-1; returns 1 if anything was replaced."""
    dt = float(kf_t[k] - kf_t[k - 1])
    R_n0n = frame.R_n0n(frame.to_lla(ps[k - 1]))
    v_ned = R_n0n.T @ vs[k]

    def h_of(t):  # the baro height minus its offset
        h = sen.height(t) if offset is not None else None
        return None if h is None else float(h) - offset

    h_k = h_of(float(kf_t[k]))
    h_a = h_of(float(kf_t[k - 1])) if h_k is not None else None
    if h_a is not None:  # causal: the height change since the keyframe before
        v_ned[2] = -(h_k - h_a) / dt
    tas = sen.tas(float(kf_t[k]))
    a = (air_velocity_ne(R_nb, float(tas), float(v_ned[2]))
         if tas is not None and wind is not None else None)
    if a is not None:
        v_ned[:2] = a + wind
    if h_k is None and a is None:
        return 0
    vs[k] = R_n0n @ v_ned
    p = ps[k - 1] + 0.5 * (vs[k - 1] + vs[k]) * dt
    if h_k is not None:
        p = p + frame.R_n0n(frame.to_lla(p))[:, 2] * (float(frame.to_lla(p)[2]) - h_k)
    ps[k] = p
    return 1
