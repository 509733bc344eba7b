"""Fusing one GNSS fix in the forward filter: the gate, the recovery rule, the eps-mode guard
and the GNSS-course heading reset (docs/ekf.md). Used by :class:`slamnav.ekf.stepper.ForwardStepper`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..chi2 import chi2_ppf
from ..frames import quat_mul, quat_to_dcm, rotvec_to_quat
from . import _update
from ..config.ekf import EkfConfig
from .adaptive_noise import InnovationNoise
from .gating import GateBook
from .states import StateLayout


@dataclass(frozen=True, eq=False)
class Fix:
    """One GNSS fix of the antenna as the filter fuses it. The arrays are writable float64
    (the compiled update is specialised on writable arrays: read-only rows would compile a
    second version)."""

    t: float
    lla: np.ndarray  #: (3,) lat_rad, lon_rad, h_m
    vel_n: np.ndarray  #: (3,) NED m/s (NaN where the fix has none)
    pos_sigma_n: np.ndarray  #: (3,) m
    vel_sigma_n: np.ndarray  #: (3,) m/s
    has_vel: bool  #: the velocity is there and used (ekf.use_gnss_velocity)


class EpsGuard:
    """Windowed-NIS divergence guard (Schmidt's eps-technique read as covariance inflation)."""

    def __init__(self, cfg: EkfConfig):
        self.cfg = cfg
        self.win: deque = deque()
        self.engaged = False
        self._bound: dict[int, float] = {}
        self._s = 0.0  # running sums over the window
        self._d = 0

    def push(self, nis: float, dof: int) -> float | None:
        """Record one epoch; return the inflation factor if the guard engages now."""
        self.win.append((nis, dof))
        self._s += nis
        self._d += dof
        if len(self.win) > self.cfg.eps_window:
            v, k = self.win.popleft()
            self._s -= v
            self._d -= k
        if len(self.win) < self.cfg.eps_window:
            return None
        s, d = self._s, self._d
        hi = self._bound.get(d)
        if hi is None:
            hi = self._bound[d] = chi2_ppf(self.cfg.eps_probability, d)
        if s > hi:
            self.win.clear()
            self._s, self._d = 0.0, 0
            self.engaged = True
            return float(min(max(s / d, 1.0), self.cfg.eps_max_inflation))
        self.engaged = False
        return None


def inflate(P: np.ndarray, rho: float) -> None:
    """Scale the navigation block of P by rho (and its cross terms by sqrt(rho)), in place."""
    r = math.sqrt(rho)
    P[:9, :] *= r
    P[:, :9] *= r


@dataclass(frozen=True, eq=False)
class FixContext:
    """What fusing one GNSS fix reads and changes (the arrays and lists are changed in place).
    ``series`` None: no per-fix series are kept (the live runner)."""

    nav: np.ndarray
    par: np.ndarray
    P: np.ndarray
    lever: np.ndarray
    last_wf: np.ndarray
    layout: StateLayout
    cfg: EkfConfig
    gate_thr: dict
    book: GateBook
    guard: EpsGuard
    counters: dict
    events: list
    series: dict | None
    zbuf: np.ndarray
    par_changed: Callable[[int], None]
    vel_noise: InnovationNoise | None = None  #: the velocity noise the innovations show


def fuse_fix(c: FixContext, fx: Fix, t_b: float, b: int, dx_ep) -> float:
    """Fix ``fx`` at IMU sample ``b`` (time ``t_b``): the gate, the recovery rule
    (slamnav/ekf/gating.py), the update and feedback, the eps-mode window and the series.
    Returns the eps-mode inflation to apply after the epoch's posterior is stored (0: none)."""
    cfg, lay, tg, has_v = c.cfg, c.layout, fx.t, fx.has_vel
    psig = np.maximum(fx.pos_sigma_n, cfg.gnss_pos_sigma_floor_m)
    vsig = np.maximum(fx.vel_sigma_n, cfg.gnss_vel_sigma_floor_mps) if has_v else np.ones(3)
    if has_v and c.vel_noise is not None:
        claimed, vsig = vsig, c.vel_noise.sigma(vsig)
        c.counters["gnss_vel_sigma_widened"] += int(np.any(vsig > claimed))
    hph_v = np.diag(c.P)[3:6].copy()
    dof = 6 if has_v else 3
    thr = c.gate_thr[dof] if cfg.gate_probability > 0 else -1.0
    c.zbuf[:] = np.nan
    outage = c.book.offer(tg, b)
    args = (c.nav, c.par, c.P, fx.lla, fx.vel_n, psig, vsig, has_v, c.lever,
            c.last_wf[0:3], c.last_wf[3:6], max(tg - t_b, 0.0), lay.par_index)
    nis, accept = _update.gnss_update(*args, c.book.threshold(thr), dx_ep, c.zbuf,
                                      lay.consider_code)
    if not accept:
        why = c.book.rejected(tg, outage)
        if why is not None:
            # the epoch's stored prior keeps the covariance before the inflation: it says the
            # prior was too confident over the whole coast (not that the state jumped here), so
            # the RTS pass spreads this fix's correction back over the coast through Phi
            # (measured: KITTI outages 4.1 m RMS of the maxima, 15.8 m with it stored as a jump)
            rho = max(nis / dof, 1.0)
            inflate(c.P, rho)
            _, accept = _update.gnss_update(*args, -1.0, dx_ep, c.zbuf, lay.consider_code)
            c.book.recovered(outage is not None)
            c.events.append((tg, f"GNSS reset: {why}; navigation covariance x{rho:.3g}, "
                                 f"the fix fused"))
    else:
        c.book.accepted(nis, dof)
    if accept and has_v and c.vel_noise is not None:
        c.vel_noise.push(c.zbuf[3:6], hph_v)
    if accept:
        c.counters["gnss_used"] += 1
        c.counters["gnss_velocity_used" if has_v else "gnss_position_only"] += 1
        c.par_changed(b)
    rho = c.guard.push(nis, dof) if cfg.eps_mode and accept else None
    if rho is not None:
        c.counters["eps_mode_engagements"] += 1
        c.events.append((tg, f"eps-mode engaged: windowed NIS above its "
                             f"{cfg.eps_probability:g} chi-square bound, navigation "
                             f"covariance x{rho:.3g}"))
    if c.series is not None:
        _record_series(c, tg, nis, accept, rho)
    return 0.0 if rho is None else rho


def _record_series(c: FixContext, tg: float, nis: float, accept: bool, rho) -> None:
    z = c.zbuf
    c.series["nis"].append((tg, nis))
    c.series["innov_pos"].append((tg, z[0], z[1], z[2]))
    c.series["innov_vel"].append((tg, z[3], z[4], z[5]))
    c.series["gated"].append((tg, 1.0 if accept else 0.0))
    c.series["eps"].append((tg, 1.0 if c.guard.engaged or rho is not None else 0.0))


def course_usable(vel_n, vel_sigma_n, cfg: EkfConfig) -> bool:
    """The GNSS course can give the heading: the horizontal speed is above
    ``align_min_speed_mps``, or above the standstill bound with the course's own 1-sigma
    ``atan(sigma_v / speed)`` within ``align_course_sigma_deg`` (a walker at 0.3 m/s with an
    RTK velocity of 5 cm/s: 9.5 deg)."""
    speed = math.hypot(vel_n[0], vel_n[1])
    if speed >= cfg.align_min_speed_mps:
        return True
    sig = max(float(vel_sigma_n[0]), float(vel_sigma_n[1]), cfg.gnss_vel_sigma_floor_mps)
    return (speed >= cfg.standstill_max_speed_mps
            and math.degrees(math.atan2(sig, speed)) <= cfg.align_course_sigma_deg)


def heading_reset(nav, P, vel_n, sigma):
    """Rotate the attitude about the NED down axis so that the heading equals the GNSS course;
    the yaw error's covariance restarts at ``sigma`` and decorrelates from the rest. Returns the
    jump as a correction ``dx`` (n,) in the convention of :func:`~slamnav.ekf.feedback.apply_correction`
    (``X_after = X_before - dx``), which the RTS pass needs to relate the errors across it."""
    R = quat_to_dcm(nav[6:10])
    yaw = math.atan2(R[1, 0], R[0, 0])
    d = math.remainder(math.atan2(vel_n[1], vel_n[0]) - yaw, 2.0 * math.pi)
    return rotate_heading(nav, P, d, vel_n, sigma)


def rotate_heading(nav, P, d, vel_n, sigma):
    """Turn the attitude by ``d`` (rad) about the NED down axis and take the velocity ``vel_n``;
    the yaw error's covariance restarts at ``sigma``, decorrelated. Returns ``dx`` as
    :func:`heading_reset` does."""
    q = quat_mul(rotvec_to_quat(np.array([0.0, 0.0, d])), nav[6:10])
    dx = np.zeros(P.shape[0])
    dx[3:6] = nav[3:6] - vel_n
    dx[8] = -d
    nav[6:10] = q / np.linalg.norm(q)
    nav[3:6] = vel_n
    P[8, :] = 0.0
    P[:, 8] = 0.0
    P[8, 8] = sigma ** 2
    return dx


def matched_heading_reset(nav, P, fit, vel_n, vel_sigma_n, sigma_floor):
    """The heading from velocity matching (:mod:`slamnav.ins.heading_match`): turn by the fit's
    yaw, take the GNSS velocity with its own variance (decorrelated: the old velocity error is
    gone), and widen the horizontal position variance by what the yaw error can have moved the
    position over the matched path (``path * 2 sin(|d| / 2)``). Returns ``dx``."""
    dx = rotate_heading(nav, P, fit.d_yaw, vel_n, max(fit.sigma, sigma_floor))
    P[3:6, :] = 0.0
    P[:, 3:6] = 0.0
    P[3:6, 3:6] = np.diag(np.asarray(vel_sigma_n, float) ** 2)
    drift = fit.path_m * 2.0 * math.sin(0.5 * abs(fit.d_yaw))
    P[0, 0] += drift ** 2
    P[1, 1] += drift ** 2
    return dx
