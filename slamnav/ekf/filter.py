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

The filter's state and steps are :class:`slamnav.ekf.stepper.ForwardStepper`; :func:`run_forward`
is the loop over a whole log's arrays that drives it (the live runner drives the same stepper
over a stream: slamnav/live/ekf_live.py).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from ..ins.alignment import Alignment
from ..progress import Progress
from ..types import GnssFixes
from .aids import Aid
from ..config.ekf import EkfConfig
from .fix_update import Fix
from .gating import GateBook
from .states import StateLayout
from .stepper import ForwardStepper, StepTiming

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
    P_minus: np.ndarray | None  #: (E, n, n) before the update at the epoch (None: no smoother)
    P_plus: np.ndarray  #: (E, n, n) after it (without smoother: (E, 9, 9), its navigation block)
    Phi: np.ndarray | None  #: (E, n, n) transition from the previous epoch (identity at 0; None: no smoother)
    dx: np.ndarray  #: (E, n) correction applied at the epoch (summed over its fixes)
    counters: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    #: (E,) epochs where part of the state was re-initialised (the RTS pass does not cross them)
    restart: np.ndarray | None = None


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


def _fixes_at(gnss: GnssFixes, fixes, fix_k, j_fix: int, b: int, use_vel, fix_lla, fix_vel):
    """The fixes of the schedule fused at sample ``b`` from position ``j_fix``; returns
    ``(fixes, next j_fix)``."""
    out = []
    while j_fix < fixes.size and fix_k[j_fix] == b:
        j = int(fixes[j_fix])
        j_fix += 1
        out.append(Fix(float(gnss.t[j]), fix_lla[j], fix_vel[j], gnss.pos_sigma_n[j],
                       gnss.vel_sigma_n[j], bool(use_vel[j])))
    return out, j_fix


def _epoch_bounds(t, k0: int, fix_k, aids: Sequence[Aid], cfg: EkfConfig) -> np.ndarray:
    """The IMU samples where the pass stops: fixes, every ``cov_output_interval_s``, aids, ends."""
    N = t.size
    t_cov = np.arange(t[k0], t[-1] + 1e-9, cfg.cov_output_interval_s)
    k_cov = np.unique(np.clip(np.searchsorted(t, t_cov, side="left"), k0, N - 1))
    bounds = np.unique(np.concatenate([fix_k, k_cov, *[a.k for a in aids], [k0, N - 1]]))
    return bounds[bounds >= k0]


def run_forward(t, dth, dvel, dt, gnss: GnssFixes | None, align: Alignment, layout: StateLayout,
                cfg: EkfConfig, lever_arm_b, progress: Progress,
                aids: Sequence[Aid] = (), saturation=None, smoother: bool = True) -> ForwardResult:
    """The pass over the whole log. ``smoother`` False (a forward-only run) keeps no ``P_minus``
    and ``Phi`` and only the navigation block of ``P_plus`` (three (E, n, n) stacks, 16 MB each
    on a 500 s log at 4 Hz): only the RTS pass reads them whole; the filter's own result is the
    same."""
    N, k0, n = t.size, align.k0, layout.n_total
    timing = StepTiming.from_dt(dt[k0 + 1:], cfg) if N - k0 > 2 else StepTiming.from_dt((), cfg)
    st = ForwardStepper(align, layout, cfg, lever_arm_b, timing,
                        GateBook(cfg, t, dt, timing.gap_dt_s))
    out_nav = np.zeros((N, 10))
    out_sig = np.zeros((N, st.sig_idx.size))
    out_nav[k0] = st.nav
    out_sig[k0] = np.sqrt(np.diag(st.P)[st.sig_idx])
    fixes, fix_k, use_vel, fix_lla, fix_vel = _gnss_schedule(gnss, t, k0, cfg, st.counters)
    bounds = _epoch_bounds(t, k0, fix_k, aids, cfg)
    aid_sets = [set(a.k.tolist()) for a in aids]
    E = bounds.size
    n_kept = n if smoother else 9
    P_plus = np.empty((E, n_kept, n_kept))
    P_minus, Phis = (np.empty((E, n, n)), np.empty((E, n, n))) if smoother else (None, None)
    dxs = np.zeros((E, n))
    restart = np.zeros(E, dtype=bool)
    j_fix, kprev = 0, k0
    with progress.task("ekf forward", total=float(N - k0), unit="sample") as task:
        for e, b in enumerate(bounds):
            if b > kprev:
                st.propagate(dth, dvel, dt, kprev + 1, b + 1, out_nav, out_sig)
                if saturation is not None:  # (sig_v, sig_th) per sample, or None
                    saturation_noise(st.P, t, saturation[0], saturation[1], kprev + 1, b + 1)
                task.advance(float(b - kprev))
            kprev = b
            fx, j_fix = _fixes_at(gnss, fixes, fix_k, j_fix, int(b), use_vel, fix_lla, fix_vel)
            due = [a for a, ks in zip(aids, aid_sets) if b in ks]
            rec = st.epoch(int(b), float(t[b]), fx, due)
            out_nav[b] = st.nav
            out_sig[b] = rec.sig
            P_plus[e], dxs[e], restart[e] = rec.P_plus[:n_kept, :n_kept], rec.dx, rec.restart
            if smoother:
                P_minus[e], Phis[e] = rec.P_minus, rec.Phi
    st.finish(float(t[-1]))
    return ForwardResult(k0, out_nav, out_sig, st.sig_idx, np.array(st.par_k),
                         np.array(st.par_hist), bounds.copy(), P_minus, P_plus, Phis, dxs,
                         st.counters, st.series, st.events, restart)
