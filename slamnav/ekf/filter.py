"""The forward pass of the loosely coupled error-state EKF (closed loop).

Time update: :func:`slamnav.ekf._propagate.propagate` (mechanization at the IMU rate, covariance
every ``n_cov`` samples). Measurement update at every GNSS fix (at the IMU sample just before
it, the antenna extrapolated by the velocity): position (+ velocity where the fix has it), the
chi-square gate, Joseph form, then closed-loop feedback of every estimated error into the
mechanization (navigation state) and the IMU correction (instrument parameters), and the state
is reset to zero. The eps-mode guard watches the windowed NIS (see docs/ekf.md).

The pass stores, at every *epoch* (each GNSS update and every ``cov_output_interval_s``), the
prior and posterior covariance, the transition since the previous epoch and the applied
correction: all the RTS backward pass needs.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from ..chi2 import chi2_ppf
from ..frames import dcm_to_quat, quat_mul, quat_to_dcm, rotvec_to_quat
from ..ins.alignment import Alignment
from ..progress import Progress
from ..types import GnssFixes
from . import _propagate, _update
from .aids import Aid
from ..config.ekf import EkfConfig
from .gating import GateBook
from .states import StateLayout

log = logging.getLogger(__name__)


@dataclass
class ForwardResult:
    k0: int
    nav: np.ndarray  #: (N, 10) state after each IMU sample (rows < k0 unused)
    sig: np.ndarray  #: (N, len(sig_idx)) 1-sigmas of the states sig_idx
    sig_idx: np.ndarray
    par_k: np.ndarray  #: (U,) IMU indices from which par_hist[u] holds
    par_hist: np.ndarray  #: (U, 18)
    ep_k: np.ndarray  #: (E,) IMU index of each epoch
    P_minus: np.ndarray  #: (E, n, n) before the update at the epoch
    P_plus: np.ndarray  #: (E, n, n) after it
    Phi: np.ndarray  #: (E, n, n) transition from the previous epoch (identity at 0)
    dx: np.ndarray  #: (E, n) correction applied at the epoch (summed over its fixes)
    counters: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    #: (E,) epochs where part of the state was re-initialised (the RTS pass does not cross them)
    restart: np.ndarray | None = None


class _EpsGuard:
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


def initial_covariance(align: Alignment, layout: StateLayout):
    """``(par (18,), P (n, n))`` at the start: the alignment's navigation sigmas, the layout's
    instrument priors, and the static gyro bias (estimate and covariance) where the alignment
    has one."""
    par = np.zeros(18)
    P = np.diag(np.concatenate([align.sigma ** 2, layout.sigma0[9:] ** 2,
                                layout.consider_sigma0 ** 2]))
    if align.gyro_bias is not None:
        par[0:3] = align.gyro_bias.b_g
        if layout.has("gyro_bias"):
            sl = layout.slice("gyro_bias")
            P[sl, sl] = align.gyro_bias.cov
    return par, P


def _sigma_states(layout: StateLayout) -> np.ndarray:
    """Indices of the states whose 1-sigmas the trajectory carries: navigation and biases."""
    idx = list(range(9))
    for b in ("gyro_bias", "accel_bias"):
        if layout.has(b):
            idx += list(range(layout.slice(b).start, layout.slice(b).stop))
    return np.array(idx, dtype=np.int64)


def _gnss_schedule(gnss: GnssFixes | None, t, k0: int, cfg: EkfConfig, counters: dict):
    """``(fixes, fix_k, use_vel, fix_lla, fix_vel)``: the usable fixes (quality, inside the
    span; the others counted), the IMU sample each is fused at (the one just before it), and
    writable copies of the fixes' arrays (the compiled update is specialised on writable
    arrays: read-only rows would compile a second version)."""
    none = np.zeros(0, dtype=np.int64)
    if gnss is None or not len(gnss):
        return none, none, None, None, None
    ok_q = np.isin(gnss.quality, np.array(cfg.gnss_qualities, dtype=np.int64))
    inside = (gnss.t >= t[k0]) & (gnss.t <= t[-1])
    counters["gnss_quality_skipped"] = int(np.sum(inside & ~ok_q))
    counters["gnss_outside_span"] = int(np.sum(~inside))
    fixes = np.flatnonzero(ok_q & inside)
    fix_k = np.searchsorted(t, gnss.t[fixes], side="right") - 1
    use_vel = gnss.has_vel & bool(cfg.use_gnss_velocity)
    return fixes, fix_k, use_vel, np.array(gnss.lla, dtype=float), np.array(gnss.vel_n, dtype=float)


def saturation_noise(P: np.ndarray, t: np.ndarray, sig_v: np.ndarray, sig_th: np.ndarray,
                     k0: int, k1: int) -> None:
    """Add, in place, the error of the saturated samples ``k0 .. k1-1`` (per-sample 1-sigmas of
    :func:`slamnav.ins.saturation.per_sample_sigmas`, summed over the block as one shock):
    velocity and attitude, and the position error the velocity error integrates to by sample
    ``k1-1``."""
    sv, sth = sig_v[k0:k1], sig_th[k0:k1]
    if not (sv.any() or sth.any()):
        return
    a_v = float(sv.sum())
    a_p = float(np.sum(sv * (t[k1 - 1] - t[k0:k1])))
    eye = np.eye(3)
    # no position-velocity correlation: its exact ratio (the shape of the shock) is unknown, and
    # a rank-one block would make the fixes' small sigmas reject any other shape
    P[0:3, 0:3] += a_p * a_p * eye
    P[3:6, 3:6] += a_v * a_v * eye
    P[6:9, 6:9] += float(sth.sum()) ** 2 * eye


def run_forward(t, dth, dvel, dt, gnss: GnssFixes | None, align: Alignment, layout: StateLayout,
                cfg: EkfConfig, lever_arm_b, progress: Progress,
                aids: Sequence[Aid] = (), saturation=None) -> ForwardResult:
    n = layout.n_total  # estimated states + Schmidt consider states
    N = t.size
    k0 = align.k0
    nav = np.concatenate([align.lla, align.v_n, dcm_to_quat(align.R_nb)])
    par, P = initial_covariance(align, layout)
    sig_idx = _sigma_states(layout)
    out_nav = np.zeros((N, 10))
    out_sig = np.zeros((N, sig_idx.size))
    out_nav[k0] = nav
    out_sig[k0] = np.sqrt(np.diag(P)[sig_idx])
    counters = dict(gnss_used=0, gnss_quality_skipped=0, gnss_outside_span=0, gnss_in_imu_gap=0,
                    gnss_velocity_used=0, gnss_position_only=0, eps_mode_engagements=0,
                    cov_steps=0, heading_resets=0, nhc_used=0, nhc_rejected=0, zupt_used=0,
                    zupt_rejected=0, zaru_used=0, zaru_rejected=0)
    events: list[tuple[float, str]] = []
    fixes, fix_k, use_vel, fix_lla, fix_vel = _gnss_schedule(gnss, t, k0, cfg, counters)
    t_cov = np.arange(t[k0], t[-1] + 1e-9, cfg.cov_output_interval_s)
    k_cov = np.unique(np.clip(np.searchsorted(t, t_cov, side="left"), k0, N - 1))
    aid_sets = [set(a.k.tolist()) for a in aids]
    bounds = np.unique(np.concatenate([fix_k, k_cov, *[a.k for a in aids], [k0, N - 1]]))
    bounds = bounds[bounds >= k0]
    dtm = float(np.median(dt[k0 + 1:])) if N - k0 > 2 else 0.01
    n_cov = max(1, int(round(1.0 / (dtm * cfg.cov_rate_hz))))
    gap_dt = cfg.imu_gap_factor * dtm
    gate_p = cfg.gate_probability
    guard = _EpsGuard(cfg)
    gate_thr = {d: chi2_ppf(gate_p, d) for d in (3, 6)} if gate_p > 0 else {}
    lever = np.asarray(lever_arm_b, float).copy()
    zbuf = np.full(6, np.nan)
    book = GateBook(cfg, t, dt, gap_dt)
    pending = align.heading_pending
    Phi_seg = np.eye(n)
    pc = np.zeros(6)
    last_wf = np.zeros(6)
    cons = np.zeros(9)  # leaky integrals of the consider-noise signals (_propagate.propagate)
    cn = layout.consider
    E = bounds.size
    ep_k = bounds.copy()
    P_minus = np.empty((E, n, n))
    P_plus = np.empty((E, n, n))
    Phis = np.empty((E, n, n))
    dxs = np.zeros((E, n))
    restart = np.zeros(E, dtype=bool)
    par_k = [k0]
    par_hist = [par.copy()]
    ser = {k: [] for k in ("nis", "innov_pos", "innov_vel", "gated", "eps")}
    fc = _FixContext(nav, par, P, gnss, fix_lla, fix_vel, lever, last_wf, t, layout, cfg,
                     gate_thr, book, guard, counters, events, ser, par_k, par_hist, zbuf) \
        if fixes.size else None
    j_fix = 0
    kprev = k0
    with progress.task("ekf forward", total=float(N - k0), unit="sample") as task:
        for e, b in enumerate(bounds):
            if b > kprev:
                counters["cov_steps"] += _propagate.propagate(
                    nav, par, P, Phi_seg, pc, dth, dvel, dt, kprev + 1, b + 1, n_cov, gap_dt,
                    layout.par_index, layout.decay, layout.qc, sig_idx, out_nav, out_sig, last_wf,
                    cons, cn.c_w, cn.c_gf, cn.c_ae, cn.c_af, cn.tau, layout.consider_code)
                if saturation is not None:  # (sig_v, sig_th) per sample, or None
                    saturation_noise(P, t, saturation[0], saturation[1], kprev + 1, b + 1)
                task.advance(float(b - kprev))
            kprev = b
            P_minus[e] = P
            Phis[e] = Phi_seg
            Phi_seg = np.eye(n)
            dx_ep = np.zeros(n)
            eps_rho = 0.0
            while j_fix < fixes.size and fix_k[j_fix] == b:
                j = int(fixes[j_fix])
                j_fix += 1
                tg = float(gnss.t[j])
                if tg - t[b] > gap_dt:  # inside an IMU gap: no state to compare it with
                    counters["gnss_in_imu_gap"] += 1
                    continue
                has_v = bool(use_vel[j])
                if pending and has_v and _course_usable(gnss.vel_n[j], gnss.vel_sigma_n[j], cfg):
                    dx_ep += _heading_reset(nav, P, gnss.vel_n[j],
                                            math.radians(cfg.align_course_sigma_deg))
                    pending = False
                    restart[e] = True
                    counters["heading_resets"] += 1
                    events.append((tg, "heading initialised from the GNSS course"))
                eps_rho = max(eps_rho, _fuse_fix(fc, j, tg, int(b), has_v, dx_ep))
            aided = False
            for aid, ks in zip(aids, aid_sets):
                if b in ks:
                    aid.update(int(b), nav, par, P, dx_ep, counters)
                    aided = True
            if aided:
                par_k.append(b)
                par_hist.append(par.copy())
            out_nav[b] = nav
            out_sig[b] = np.sqrt(np.maximum(np.diag(P)[sig_idx], 0.0))
            P_plus[e] = P
            dxs[e] = dx_ep
            if eps_rho > 0.0:  # after the posterior is stored: process noise of the next interval
                inflate(P, eps_rho)
    counters.update(book.finish())
    ser["rejection"] = book.verdicts
    if pending:
        events.append((float(t[-1]), "heading never initialised: the GNSS course was never "
                                     "available above ekf.align_min_speed_mps"))
    return ForwardResult(k0, out_nav, out_sig, sig_idx, np.array(par_k), np.array(par_hist),
                         ep_k, P_minus, P_plus, Phis, dxs, counters, ser, events, restart)


@dataclass(frozen=True, eq=False)
class _FixContext:
    """What fusing one GNSS fix reads and changes (the arrays and lists are changed in place)."""

    nav: np.ndarray
    par: np.ndarray
    P: np.ndarray
    gnss: GnssFixes
    fix_lla: np.ndarray
    fix_vel: np.ndarray
    lever: np.ndarray
    last_wf: np.ndarray
    t: np.ndarray
    layout: StateLayout
    cfg: EkfConfig
    gate_thr: dict
    book: GateBook
    guard: _EpsGuard
    counters: dict
    events: list
    ser: dict
    par_k: list
    par_hist: list
    zbuf: np.ndarray


def _fuse_fix(c: _FixContext, j: int, tg: float, b: int, has_v: bool, dx_ep) -> float:
    """Fix ``j`` at IMU sample ``b``: the gate, the recovery rule (slamnav/ekf/gating.py), the
    update and feedback, the eps-mode window and the series. Returns the eps-mode inflation to
    apply after the epoch's posterior is stored (0: none)."""
    cfg, g, lay = c.cfg, c.gnss, c.layout
    psig = np.maximum(g.pos_sigma_n[j], cfg.gnss_pos_sigma_floor_m)
    vsig = np.maximum(g.vel_sigma_n[j], cfg.gnss_vel_sigma_floor_mps) if has_v else np.ones(3)
    dof = 6 if has_v else 3
    thr = c.gate_thr[dof] if cfg.gate_probability > 0 else -1.0
    c.zbuf[:] = np.nan
    outage = c.book.offer(tg, b)
    args = (c.nav, c.par, c.P, c.fix_lla[j], c.fix_vel[j], psig, vsig, has_v, c.lever,
            c.last_wf[0:3], c.last_wf[3:6], max(tg - c.t[b], 0.0), lay.par_index)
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
    if accept:
        c.counters["gnss_used"] += 1
        c.counters["gnss_velocity_used" if has_v else "gnss_position_only"] += 1
        c.par_k.append(b)
        c.par_hist.append(c.par.copy())
    rho = c.guard.push(nis, dof) if cfg.eps_mode and accept else None
    if rho is not None:
        c.counters["eps_mode_engagements"] += 1
        c.events.append((tg, f"eps-mode engaged: windowed NIS above its "
                             f"{cfg.eps_probability:g} chi-square bound, navigation "
                             f"covariance x{rho:.3g}"))
    c.ser["nis"].append((tg, nis))
    c.ser["innov_pos"].append((tg, c.zbuf[0], c.zbuf[1], c.zbuf[2]))
    c.ser["innov_vel"].append((tg, c.zbuf[3], c.zbuf[4], c.zbuf[5]))
    c.ser["gated"].append((tg, 1.0 if accept else 0.0))
    c.ser["eps"].append((tg, 1.0 if c.guard.engaged or rho is not None else 0.0))
    return 0.0 if rho is None else rho


def _course_usable(vel_n, vel_sigma_n, cfg: EkfConfig) -> bool:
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


def _heading_reset(nav, P, vel_n, sigma):
    """Rotate the attitude about the NED down axis so that the heading equals the GNSS course;
    the yaw error's covariance restarts at ``sigma`` and decorrelates from the rest. Returns the
    jump as a correction ``dx`` (n,) in the convention of :func:`~slamnav.ekf.feedback.apply_correction`
    (``X_after = X_before - dx``), which the RTS pass needs to relate the errors across it."""
    R = quat_to_dcm(nav[6:10])
    yaw = math.atan2(R[1, 0], R[0, 0])
    d = math.remainder(math.atan2(vel_n[1], vel_n[0]) - yaw, 2.0 * math.pi)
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
