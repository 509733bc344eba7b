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

import numpy as np
from scipy.stats import chi2

from .. import geo
from ..frames import dcm_to_quat, quat_mul, quat_to_dcm, rotvec_to_quat
from ..ins.alignment import Alignment
from ..progress import Progress
from ..types import GnssFixes
from . import _propagate, _update
from .config import EkfConfig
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


def apply_correction(nav: np.ndarray, par: np.ndarray, dx: np.ndarray, par_index: np.ndarray):
    """Closed-loop feedback: remove the estimated errors from the navigation state ``nav`` (10)
    and add the estimated instrument errors to ``par`` (18), in place."""
    nav[0:3] = geo.ned_offset_to_lla(nav[0:3], -dx[0:3])
    nav[3:6] -= dx[3:6]
    q = quat_mul(rotvec_to_quat(-dx[6:9]), nav[6:10])
    nav[6:10] = q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)
    par[par_index] += dx[9:]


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
            hi = self._bound[d] = float(chi2.ppf(self.cfg.eps_probability, d))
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
                cfg: EkfConfig, lever_arm_b, progress: Progress, saturation=None) -> ForwardResult:
    n = layout.n_total  # estimated states + Schmidt consider states
    N = t.size
    k0 = align.k0
    nav = np.concatenate([align.lla, align.v_n, dcm_to_quat(align.R_nb)])
    par = np.zeros(18)
    P = np.diag(np.concatenate([align.sigma ** 2, layout.sigma0[9:] ** 2,
                                layout.consider_sigma0 ** 2]))
    sig_idx = [i for i in range(9)]
    for b in ("gyro_bias", "accel_bias"):
        if layout.has(b):
            sig_idx += list(range(layout.slice(b).start, layout.slice(b).stop))
    sig_idx = np.array(sig_idx, dtype=np.int64)
    out_nav = np.zeros((N, 10))
    out_sig = np.zeros((N, sig_idx.size))
    out_nav[k0] = nav
    out_sig[k0] = np.sqrt(np.diag(P)[sig_idx])
    counters = dict(gnss_used=0, gnss_rejected=0, gnss_quality_skipped=0, gnss_outside_span=0,
                    gnss_velocity_used=0, gnss_position_only=0, eps_mode_engagements=0,
                    gate_reopened=0, cov_steps=0, heading_resets=0)
    events: list[tuple[float, str]] = []
    # ---- GNSS schedule
    fix_k = np.zeros(0, dtype=np.int64)
    fixes = np.zeros(0, dtype=np.int64)
    if gnss is not None and len(gnss):
        ok_q = np.isin(gnss.quality, np.array(cfg.gnss_qualities, dtype=np.int64))
        inside = (gnss.t >= t[k0]) & (gnss.t <= t[-1])
        counters["gnss_quality_skipped"] = int(np.sum(inside & ~ok_q))
        counters["gnss_outside_span"] = int(np.sum(~inside))
        fixes = np.flatnonzero(ok_q & inside)
        fix_k = np.searchsorted(t, gnss.t[fixes], side="right") - 1
        use_vel = gnss.has_vel & bool(cfg.use_gnss_velocity)
        # writable copies: the compiled update is specialised on writable arrays (read-only
        # rows would compile a second version)
        fix_lla = np.array(gnss.lla, dtype=float)
        fix_vel = np.array(gnss.vel_n, dtype=float)
    t_cov = np.arange(t[k0], t[-1] + 1e-9, cfg.cov_output_interval_s)
    k_cov = np.unique(np.clip(np.searchsorted(t, t_cov, side="left"), k0, N - 1))
    bounds = np.unique(np.concatenate([fix_k, k_cov, [k0, N - 1]]))
    bounds = bounds[bounds >= k0]
    dtm = float(np.median(dt[k0 + 1:])) if N - k0 > 2 else 0.01
    n_cov = max(1, int(round(1.0 / (dtm * cfg.cov_rate_hz))))
    gap_dt = cfg.imu_gap_factor * dtm
    gate_p = cfg.gate_probability
    guard = _EpsGuard(cfg)
    gate_thr = {d: float(chi2.ppf(gate_p, d)) for d in (3, 6)} if gate_p > 0 else {}
    lever = np.asarray(lever_arm_b, float).copy()
    zbuf = np.full(6, np.nan)
    consec_rej = 0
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
    par_k = [k0]
    par_hist = [par.copy()]
    ser = {k: [] for k in ("nis", "innov_pos", "innov_vel", "gated", "eps")}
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
            while j_fix < fixes.size and fix_k[j_fix] == b:
                j = int(fixes[j_fix])
                j_fix += 1
                tg = float(gnss.t[j])
                has_v = bool(use_vel[j])
                if pending and has_v and math.hypot(*gnss.vel_n[j, :2]) >= cfg.align_min_speed_mps:
                    _heading_reset(nav, P, gnss.vel_n[j], math.radians(cfg.align_course_sigma_deg))
                    pending = False
                    counters["heading_resets"] += 1
                    events.append((tg, "heading initialised from the GNSS course"))
                psig = np.maximum(gnss.pos_sigma_n[j], cfg.gnss_pos_sigma_floor_m)
                vsig = (np.maximum(gnss.vel_sigma_n[j], cfg.gnss_vel_sigma_floor_mps) if has_v
                        else np.ones(3))
                dof = 6 if has_v else 3
                thr = gate_thr[dof] if gate_p > 0 else -1.0
                zbuf[:] = np.nan
                nis, accept = _update.gnss_update(
                    nav, par, P, fix_lla[j], fix_vel[j], psig, vsig, has_v, lever, last_wf[0:3],
                    last_wf[3:6], max(tg - t[b], 0.0), layout.par_index, thr, dx_ep, zbuf,
                    layout.consider_code)
                if not accept:
                    consec_rej += 1
                    counters["gnss_rejected"] += 1
                    if consec_rej >= cfg.gate_max_consecutive_rejections and cfg.eps_mode:
                        rho = min(max(nis / dof, 1.0), cfg.eps_max_inflation)
                        inflate(P, rho)
                        counters["gate_reopened"] += 1
                        counters["eps_mode_engagements"] += 1
                        events.append((tg, f"eps-mode engaged: {consec_rej} consecutive gate "
                                           f"rejections, navigation covariance x{rho:.3g}"))
                        consec_rej = 0
                else:
                    consec_rej = 0
                    counters["gnss_used"] += 1
                    counters["gnss_velocity_used" if has_v else "gnss_position_only"] += 1
                    par_k.append(b)
                    par_hist.append(par.copy())
                rho = guard.push(nis, dof) if cfg.eps_mode else None
                if rho is not None:
                    inflate(P, rho)
                    counters["eps_mode_engagements"] += 1
                    events.append((tg, f"eps-mode engaged: windowed NIS above its "
                                       f"{cfg.eps_probability:g} chi-square bound, navigation "
                                       f"covariance x{rho:.3g}"))
                ser["nis"].append((tg, nis))
                ser["innov_pos"].append((tg, zbuf[0], zbuf[1], zbuf[2]))
                ser["innov_vel"].append((tg, zbuf[3], zbuf[4], zbuf[5]))
                ser["gated"].append((tg, 1.0 if accept else 0.0))
                ser["eps"].append((tg, 1.0 if guard.engaged or rho is not None else 0.0))
            out_nav[b] = nav
            out_sig[b] = np.sqrt(np.maximum(np.diag(P)[sig_idx], 0.0))
            P_plus[e] = P
            dxs[e] = dx_ep
    if pending:
        events.append((float(t[-1]), "heading never initialised: the GNSS course was never "
                                     "available above ekf.align_min_speed_mps"))
    return ForwardResult(k0, out_nav, out_sig, sig_idx, np.array(par_k), np.array(par_hist),
                         ep_k, P_minus, P_plus, Phis, dxs, counters, ser, events)


def _heading_reset(nav, P, vel_n, sigma):
    """Rotate the attitude about the NED down axis so that the heading equals the GNSS course;
    the yaw error's covariance restarts at ``sigma`` and decorrelates from the rest."""
    R = quat_to_dcm(nav[6:10])
    yaw = math.atan2(R[1, 0], R[0, 0])
    d = math.atan2(vel_n[1], vel_n[0]) - yaw
    q = quat_mul(rotvec_to_quat(np.array([0.0, 0.0, d])), nav[6:10])
    nav[6:10] = q / np.linalg.norm(q)
    nav[3:6] = vel_n
    P[8, :] = 0.0
    P[:, 8] = 0.0
    P[8, 8] = sigma ** 2
