"""Initialisation without truth: coarse alignment from the IMU and the GNSS.

- **Static start** (the start sample lies in a standstill of :mod:`slamnav.ins.standstill`;
  its first ``static_s`` seconds are averaged): roll and pitch by *levelling* (the mean specific
  force points up: ``roll = atan2(-f_y, -f_z)``, ``pitch = atan2(f_x, hypot(f_y, f_z))``, body
  FRD); heading by *gyrocompassing* (the levelled mean rate points to the north:
  ``yaw = atan2(-w_y, w_x)`` in the levelled frame) when the IMU grade allows it, i.e. when
  ``sqrt(b_g^2 + ARW^2 / T) / (Omega_E cos(lat))`` is below ``gyrocompass_max_sigma_deg``;
  otherwise the heading stays *pending* and is taken from the GNSS course once the vehicle moves.
  The gyro bias prior comes from the static mean rate (:mod:`slamnav.ins.static_bias`: the
  vertical axis fully, the horizontal ones only when not gyrocompassing, to the Earth-rate limit).
- **Moving start**: roll 0, pitch from the flight-path angle, heading from the GNSS course (if
  the speed is above ``min_speed_mps``, else pending).

The position is the first GNSS fix moved from the antenna to the IMU by the lever arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import geo
from ..errors import EstimatorError
from ..frames import euler_to_dcm
from ..geo import OMEGA_E
from ..types import GnssFixes, ImuNoiseSpec
from .standstill import detect_standstills
from .static_bias import StaticBias, static_gyro_bias


@dataclass(frozen=True, eq=False)
class Alignment:
    k0: int  #: index of the IMU sample the filter starts at
    lla: np.ndarray  #: IMU position (rad, rad, m)
    v_n: np.ndarray  #: NED m/s
    R_nb: np.ndarray
    sigma: np.ndarray  #: (9,) 1-sigma of [dp_n m, dv_n m/s, dtheta_n rad]
    heading_pending: bool  #: heading unknown: reset from the GNSS course once moving
    method: str  #: e.g. "static levelling + gyrocompassing"
    #: static estimate of the gyro bias (the filter's prior for it), None after a moving start
    gyro_bias: StaticBias | None = None
    #: (t_start, t_end) of the standstill the alignment averaged, None after a moving start
    static_span: tuple[float, float] | None = None


def level(f_mean) -> tuple[float, float]:
    """Roll and pitch (rad) from a mean specific force at rest (body FRD, m/s^2)."""
    fx, fy, fz = (float(v) for v in f_mean)
    return math.atan2(-fy, -fz), math.atan2(fx, math.hypot(fy, fz))


def gyrocompass(w_mean, roll: float, pitch: float) -> float:
    """Heading (rad) from a mean angular rate at rest (body FRD) and the levelled attitude."""
    R_level = euler_to_dcm(np.array([roll, pitch, 0.0]))  # body -> levelled (yaw 0)
    w_l = R_level @ np.asarray(w_mean, float)
    return math.atan2(-w_l[1], w_l[0])


def gyrocompass_sigma(noise: ImuNoiseSpec, lat: float, duration_s: float) -> float:
    """Predicted 1-sigma heading error of gyrocompassing (rad)."""
    rate_err = math.sqrt(noise.gyro_bias_total_sigma ** 2
                         + noise.gyro_arw ** 2 / max(duration_s, 1e-3))
    horiz = OMEGA_E * abs(math.cos(lat))
    return math.inf if horiz <= 0 else math.atan2(rate_err, horiz)


def _alignment_window(t, k0: int, standstills, static_s: float) -> np.ndarray:
    """Mask of the standstill that holds the start sample ``k0`` (at most its first
    ``static_s`` seconds; it may begin before ``k0``); an empty mask when the start moves."""
    t0 = float(t[k0])
    for s in standstills:
        if s.t_start - 1e-9 <= t0 <= s.t_end:
            return (t >= s.t_start) & (t <= min(s.t_end, s.t_start + static_s))
    return np.zeros(t.size, dtype=bool)


def coarse_alignment(t, gyro, accel, gnss: GnssFixes, noise: ImuNoiseSpec, lever_arm_b, *,
                     static_s: float, gyrocompass_max_sigma_deg: float, min_speed_mps: float,
                     course_sigma_deg: float, standstills=None) -> Alignment:
    """Initial state at the first GNSS fix (see the module docstring). ``standstills``: the
    log's :func:`~slamnav.ins.standstill.detect_standstills` (detected here when None)."""
    if gnss is None or len(gnss) == 0:
        raise EstimatorError("coarse alignment needs at least one GNSS fix; give the initial "
                             "state in the configuration (ekf.init_mode = 'config')")
    t = np.asarray(t, float)
    k0 = int(max(0, np.searchsorted(t, gnss.t[0], side="right") - 1))
    j0 = int(np.searchsorted(gnss.t, t[k0], side="left"))
    j0 = min(j0, len(gnss) - 1)
    if standstills is None:
        standstills = detect_standstills(t, gyro, accel, noise, gnss)
    win = _alignment_window(t, k0, standstills, static_s)
    w_win, f_win = np.asarray(gyro)[win], np.asarray(accel)[win]
    lat = float(gnss.lla[j0, 0])
    g = float(geo.normal_gravity(lat, gnss.lla[j0, 2]))
    t_end = float(t[win][-1]) if win.any() else float(t[k0])
    gspd = gnss.vel_n[(gnss.t >= t[k0]) & (gnss.t <= t_end)]
    gspd = gspd[~np.isnan(gspd).any(axis=1)]
    gnss_still = gspd.size == 0 or float(np.max(np.linalg.norm(gspd, axis=1))) < 0.3
    static = (w_win.shape[0] >= 10 and gnss_still
              and abs(float(np.linalg.norm(f_win.mean(axis=0))) - g) < 0.5)
    v0 = gnss.vel_n[j0] if not np.isnan(gnss.vel_n[j0]).any() else np.zeros(3)
    pos_sig = np.maximum(gnss.pos_sigma_n[j0], 0.05)
    vel_sig = (np.maximum(gnss.vel_sigma_n[j0], 0.05) if not np.isnan(gnss.vel_n[j0]).any()
               else np.full(3, 1.0))
    speed_h = float(np.hypot(v0[0], v0[1]))
    course_sig = math.radians(course_sigma_deg)
    pending = False
    bias, static_span = None, None
    if static:
        roll, pitch = level(f_win.mean(axis=0))
        tilt_sig = max(noise.accel_bias_total_sigma / g, 1e-4) + 2e-3
        dur = float(t[win][-1] - t[win][0]) if w_win.shape[0] > 1 else 0.0
        hs = gyrocompass_sigma(noise, lat, dur)
        if math.degrees(hs) <= gyrocompass_max_sigma_deg:
            yaw = gyrocompass(w_win.mean(axis=0), roll, pitch)
            yaw_sig = hs
            method = "static levelling + gyrocompassing"
        else:
            yaw, yaw_sig, pending = 0.0, math.radians(30.0), True
            method = ("static levelling + gyro bias from the static mean; heading from the "
                      "GNSS course once moving")
        bias = static_gyro_bias(w_win.mean(axis=0), roll, pitch, lat, dur, noise,
                                heading_known=not pending)
        static_span = (float(t[win][0]), float(t[win][-1]))
        v0 = np.zeros(3)
        vel_sig = np.full(3, 0.05)
    else:
        tilt_sig = math.radians(5.0)
        roll = 0.0
        if speed_h >= min_speed_mps:
            yaw = math.atan2(v0[1], v0[0])
            pitch = math.atan2(-v0[2], speed_h)
            yaw_sig = course_sig
            method = "moving start: heading from the GNSS course, pitch from the flight path"
        else:
            roll, pitch = level(f_win.mean(axis=0)) if w_win.shape[0] else (0.0, 0.0)
            yaw, yaw_sig, pending = 0.0, math.radians(30.0), True
            method = "moving start, slow: heading from the GNSS course once moving"
    R_nb = euler_to_dcm(np.array([roll, pitch, yaw]))
    lla = geo.ned_offset_to_lla(gnss.lla[j0], -(R_nb @ np.asarray(lever_arm_b, float)))
    sigma = np.concatenate([pos_sig, vel_sig, [tilt_sig, tilt_sig, yaw_sig]])
    return Alignment(k0, lla, np.asarray(v0, float), R_nb, sigma, pending, method, bias,
                     static_span)
