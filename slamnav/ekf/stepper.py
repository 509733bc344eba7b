"""The forward filter as a stepper: its state and the steps that change it.

:class:`ForwardStepper` holds what the closed-loop filter carries from one IMU sample to the
next (navigation state, instrument parameters, covariance, the gate's book, the eps-mode
window, the counters) and offers the three steps the forward pass is made of:

- :meth:`ForwardStepper.propagate`: the time update over a block of IMU increments
  (:func:`slamnav.ekf._propagate.propagate`), ending at an *epoch*;
- :meth:`ForwardStepper.epoch`: at the epoch's IMU sample, fuse the GNSS fixes tagged there
  (:class:`Fix`) and the aids due there (:class:`~slamnav.ekf.aids.Aid`), and return what the
  RTS pass needs (:class:`EpochRecord`).

The offline pass (:func:`slamnav.ekf.filter.run_forward`) drives it over the whole log's
arrays; the live runner (:mod:`slamnav.live.runner`) over blocks of the stream, with
``keep_history=False`` so that nothing grows with the length of the run (see docs/live.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..chi2 import chi2_ppf
from ..frames import dcm_to_quat
from ..ins.alignment import Alignment
from . import _propagate
from .adaptive_noise import InnovationNoise
from .aids import Aid
from ..config.ekf import EkfConfig
from ..ins.heading_match import HeadingMatcher
from .fix_update import (EpsGuard, Fix, FixContext, course_usable, fuse_fix, heading_reset, inflate,
                         matched_heading_reset)
from .gating import GateBook
from .states import StateLayout


@dataclass(frozen=True)
class EpochRecord:
    """One epoch of the forward pass, as the RTS pass reads it."""

    P_minus: np.ndarray  #: (n, n) before the epoch's updates
    P_plus: np.ndarray  #: (n, n) after them (before an eps-mode inflation)
    Phi: np.ndarray  #: (n, n) transition from the previous epoch
    dx: np.ndarray  #: (n,) correction applied at the epoch
    restart: bool  #: part of the state was re-initialised (heading reset)
    sig: np.ndarray  #: 1-sigmas of the states ``sig_idx`` in ``P_plus``


def initial_covariance(align: Alignment, layout: StateLayout):
    """``(par (18,), P (n, n))`` at the start: the alignment's navigation sigmas, the layout's
    instrument priors, and the static gyro bias (estimate and covariance) where the alignment
    has one."""
    par = np.zeros(layout.n_par)
    P = np.diag(np.concatenate([align.sigma ** 2, layout.sigma0[9:] ** 2,
                                layout.consider_sigma0 ** 2]))
    if align.gyro_bias is not None:
        par[0:3] = align.gyro_bias.b_g
        if layout.has("gyro_bias"):
            sl = layout.slice("gyro_bias")
            P[sl, sl] = align.gyro_bias.cov
    return par, P


def sigma_states(layout: StateLayout) -> np.ndarray:
    """Indices of the states whose 1-sigmas the trajectory carries: navigation and biases."""
    idx = list(range(9))
    for b in ("gyro_bias", "accel_bias"):
        if layout.has(b):
            idx += list(range(layout.slice(b).start, layout.slice(b).stop))
    return np.array(idx, dtype=np.int64)


def new_counters() -> dict:
    return dict(gnss_used=0, gnss_quality_skipped=0, gnss_outside_span=0, gnss_in_imu_gap=0,
                gnss_velocity_used=0, gnss_position_only=0, eps_mode_engagements=0,
                cov_steps=0, heading_resets=0, nhc_used=0, nhc_rejected=0, zupt_used=0,
                zupt_rejected=0, zaru_used=0, zaru_rejected=0, gnss_vel_sigma_widened=0)


@dataclass(frozen=True)
class StepTiming:
    """The IMU timing the filter is tuned to: the median period and what counts as a gap."""

    dt_median_s: float
    n_cov: int  #: IMU samples per covariance step
    gap_dt_s: float

    @staticmethod
    def from_dt(dt_tail, cfg: EkfConfig) -> "StepTiming":
        """From the intervals after the alignment sample (``dt[k0 + 1:]``)."""
        dtm = float(np.median(dt_tail)) if len(dt_tail) > 1 else 0.01
        return StepTiming(dtm, max(1, int(round(1.0 / (dtm * cfg.cov_rate_hz)))),
                          cfg.imu_gap_factor * dtm)


@dataclass(eq=False)
class ForwardStepper:
    """The closed-loop filter's running state (see the module doc). ``book`` is built by the
    driver (it knows the IMU gaps by sample index); ``keep_history`` False keeps only the
    latest parameters and no per-fix series."""

    align: Alignment
    layout: StateLayout
    cfg: EkfConfig
    lever_arm_b: np.ndarray
    timing: StepTiming
    book: GateBook
    keep_history: bool = True
    counters: dict = field(default_factory=new_counters)
    events: list = field(default_factory=list)

    def __post_init__(self):
        a, n = self.align, self.layout.n_total
        self.nav = np.concatenate([a.lla, a.v_n, dcm_to_quat(a.R_nb)])
        self.par, self.P = initial_covariance(a, self.layout)
        self.sig_idx = sigma_states(self.layout)
        self.pending = a.heading_pending
        self.match = HeadingMatcher() if self.pending and self.cfg.align_velocity_match else None
        self.Phi_seg = np.eye(n)
        self.pc = np.zeros(6)
        self.last_wf = np.zeros(6)
        self.cons = np.zeros(9)  # leaky integrals of the consider-noise signals
        self.par_k = [a.k0]
        self.par_hist = [self.par.copy()]
        self.series = {k: [] for k in ("nis", "innov_pos", "innov_vel", "gated", "eps")}
        gate_p = self.cfg.gate_probability
        gate_thr = {d: chi2_ppf(gate_p, d) for d in (3, 6)} if gate_p > 0 else {}
        self._fc = FixContext(self.nav, self.par, self.P, np.asarray(self.lever_arm_b, float).copy(),
                              self.last_wf, self.layout, self.cfg, gate_thr, self.book,
                              EpsGuard(self.cfg), self.counters, self.events,
                              self.series if self.keep_history else None, np.full(6, np.nan),
                              self._par_changed,
                              InnovationNoise() if self.cfg.adaptive_gnss_velocity_noise else None)

    def sigmas(self) -> np.ndarray:
        """1-sigmas of the states ``sig_idx`` now."""
        return np.sqrt(np.maximum(np.diag(self.P)[self.sig_idx], 0.0))

    def propagate(self, dth, dvel, dt, k_from: int, k_to: int, out_nav, out_sig) -> None:
        """Time update over the samples ``k_from .. k_to - 1`` of the increment arrays; row k
        of ``out_nav`` / ``out_sig`` receives the state / 1-sigmas after sample k."""
        cn, lay = self.layout.consider, self.layout
        self.counters["cov_steps"] += _propagate.propagate(
            self.nav, self.par, self.P, self.Phi_seg, self.pc, dth, dvel, dt, k_from, k_to,
            self.timing.n_cov, self.timing.gap_dt_s, lay.par_index, lay.decay, lay.qc,
            self.sig_idx, out_nav, out_sig, self.last_wf, self.cons, cn.c_w, cn.c_gf, cn.c_ae,
            cn.c_af, cn.tau, lay.consider_code)
        if self.pending and self.match is not None:
            self.match.add_block(out_nav[k_from:k_to, 6:10], dvel[k_from:k_to])

    def epoch(self, b: int, t_b: float, fixes: Sequence[Fix], aids: Sequence[Aid] = ()) -> EpochRecord:
        """Fuse, at IMU sample ``b`` (time ``t_b``), the fixes tagged there and the aids due
        there; the state is then the posterior at ``b``."""
        P_minus = self.P.copy()
        Phi = self.Phi_seg
        self.Phi_seg = np.eye(self.P.shape[0])
        dx_ep = np.zeros(self.P.shape[0])
        eps_rho = 0.0
        restart = False
        for fx in fixes:
            if fx.t - t_b > self.timing.gap_dt_s:  # inside an IMU gap: no state to compare it with
                self.counters["gnss_in_imu_gap"] += 1
                continue
            if self.pending and fx.has_vel and self._initialise_heading(fx, dx_ep):
                restart = True
            eps_rho = max(eps_rho, fuse_fix(self._fc, fx, t_b, b, dx_ep))
        for aid in aids:
            aid.update(b, self.nav, self.par, self.P, dx_ep, self.counters)
        if aids:
            self._par_changed(b)
        rec = EpochRecord(P_minus, self.P.copy(), Phi, dx_ep, restart, self.sigmas())
        if eps_rho > 0.0:  # after the posterior is stored: process noise of the next interval
            inflate(self.P, eps_rho)
        return rec

    def _initialise_heading(self, fx: Fix, dx_ep: np.ndarray) -> bool:
        """While the heading is pending: from velocity matching once it has converged, else
        from the GNSS course where :func:`course_usable` allows (with matching on, only above
        ``align_min_speed_mps`` or once the matching window is full). True when it was set."""
        cfg, sig_max = self.cfg, math.radians(self.cfg.align_course_sigma_deg)
        how = None
        if self.match is not None:
            vsig = np.maximum(fx.vel_sigma_n, cfg.gnss_vel_sigma_floor_mps)
            self.match.add_fix(fx.t, fx.vel_n, vsig)
            fit = self.match.fit()
            if fit is not None and fit.sigma <= sig_max:
                dx_ep += matched_heading_reset(self.nav, self.P, fit, fx.vel_n, vsig, math.radians(1.0))
                how = (f"heading initialised by velocity matching ({fit.n} GNSS velocity changes, "
                       f"{math.degrees(fit.d_yaw):+.1f} deg, 1-sigma {math.degrees(fit.sigma):.1f} deg)")
        if how is None and course_usable(fx.vel_n, fx.vel_sigma_n, cfg) and (
                self.match is None or math.hypot(fx.vel_n[0], fx.vel_n[1]) >= cfg.align_min_speed_mps
                or self.match.full):
            dx_ep += heading_reset(self.nav, self.P, fx.vel_n, sig_max)
            how = "heading initialised from the GNSS course"
        if how is None:
            return False
        self.pending = False
        self.counters["heading_resets"] += 1
        self.events.append((fx.t, how))
        return True

    def _par_changed(self, b: int) -> None:
        if self.keep_history:
            self.par_k.append(b)
            self.par_hist.append(self.par.copy())

    def finish(self, t_end: float) -> None:
        """Close the books at the end of the pass (the gate's counters, the heading note)."""
        self.counters.update(self.book.finish())
        if self.keep_history:
            self.series["rejection"] = self.book.verdicts
        if self.pending:
            self.events.append((t_end, "heading never initialised: the GNSS course was never "
                                       "available above ekf.align_min_speed_mps"))
