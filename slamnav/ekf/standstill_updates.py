"""ZUPT and ZARU updates of the forward filter during the detected standstills.

Every ``ekf.zupt_interval_s`` inside a standstill the filter applies a zero-velocity and a
zero-angular-rate update (:mod:`slamnav.ekf.zupt`), each through the chi-square gate (a false
standstill, a creeping vehicle, is refused and counted; where the ZUPT is refused, the ZARU
is too: the state moves, whatever the IMU's quiet says). The ZARU uses the mean corrected rate
over the interval since the previous update. The part of a standstill the alignment already
averaged (levelling, static gyro bias) is left out, so no sample is used twice.
"""

from __future__ import annotations

import numpy as np

from ..chi2 import chi2_ppf
from ..ins._kernels import correct_increment, quat_to_dcm_s
from ..ins.standstill import Standstill
from ..units import DPH_TO_RPS
from . import _update
from .feedback import apply_correction
from ..config.ekf import EkfConfig
from .states import StateLayout
from .zupt import zaru_zhr, zupt_zhr



def gated_update(z, H, Rd, nav, par, P, dx_ep, counters, name: str, thr: float,
                 layout: StateLayout) -> float:
    """One pseudo-measurement ``(z, H, Rdiag)``: chi-square gate (``thr < 0``: off), Schmidt
    Joseph update, closed-loop feedback, all in place; counts ``{name}_used`` /
    ``{name}_rejected`` and adds the correction to ``dx_ep``. Returns the NIS."""
    n_est = layout.n
    S = H @ P @ H.T + np.diag(Rd)
    nis = float(z @ np.linalg.solve(S, z))
    if thr >= 0 and nis > thr:
        counters[f"{name}_rejected"] += 1
        return nis
    dx, _ = _update.schmidt_update(P, np.ascontiguousarray(H), Rd, z, n_est)
    apply_correction(nav, par, dx[:n_est], layout.par_index)
    dx_ep += dx
    counters[f"{name}_used"] += 1
    return nis


def schedule(t, intervals, k0: int, exclude: tuple[float, float] | None, step_s: float):
    """``(k_update, k_from)``: IMU indices of the update epochs and, for each, the index the
    averaging interval starts after."""
    ks, kf = [], []
    for s in intervals:
        lo = max(s.t_start, float(t[k0]))
        if exclude is not None and exclude[0] <= lo <= exclude[1] + 1e-9:
            lo = exclude[1]
        times = np.arange(lo + step_s, s.t_end + 1e-9, step_s)
        if times.size == 0:
            continue
        k = np.searchsorted(t, times, side="right") - 1
        prev = np.concatenate([[np.searchsorted(t, lo, side="left")], k[:-1]])
        keep = k > prev
        ks.extend(k[keep].tolist())
        kf.extend(prev[keep].tolist())
    return np.array(ks, dtype=np.int64), np.array(kf, dtype=np.int64)


class StandstillUpdater:
    def __init__(self, t, dth, dvel, dt, intervals: tuple[Standstill, ...], k0: int,
                 exclude, cfg: EkfConfig, layout: StateLayout):
        self.k, kf = schedule(t, intervals, k0, exclude, cfg.zupt_interval_s)
        self._from = dict(zip(self.k.tolist(), kf.tolist()))
        self.dth, self.dvel, self.dt = dth, dvel, dt
        self.cfg, self.layout = cfg, layout
        self.thr = float(chi2_ppf(cfg.gate_probability, 3)) if cfg.gate_probability > 0 else -1.0
        self._c = np.zeros(6)
        self._R = np.empty((3, 3))

    def _mean_signals(self, ka: int, kb: int, par):
        sl = slice(ka + 1, kb + 1)
        T = float(np.sum(self.dt[sl]))
        correct_increment(self.dth[sl].sum(axis=0), self.dvel[sl].sum(axis=0), T, par, self._c)
        return self._c[0:3] / T, self._c[3:6] / T, T

    def _apply(self, z, H, Rd, nav, par, P, dx_ep, counters, name: str) -> float:
        return gated_update(z, H, Rd, nav, par, P, dx_ep, counters, name, self.thr, self.layout)

    def update(self, b: int, nav, par, P, dx_ep, counters) -> None:
        """ZUPT then ZARU at IMU index ``b`` (one of ``self.k``), in place."""
        n = P.shape[0]
        z, H, Rd = zupt_zhr(nav[3:6], n, self.cfg.zupt_sigma_mps)
        refused = counters["zupt_rejected"]
        self._apply(z, H, Rd, nav, par, P, dx_ep, counters, "zupt")
        if counters["zupt_rejected"] > refused:
            # the state moves: the IMU alone took a smooth flight (no vibration, |f| = g, no
            # GNSS speed to veto it in an outage) for a standstill -- no zero rate either
            counters["zaru_rejected"] += 1
            return
        w_c, f_c, T = self._mean_signals(self._from[b], b, par)
        quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], self._R)
        var = self.layout.qc[6] / T + (self.cfg.zaru_sigma_floor_dph * DPH_TO_RPS) ** 2
        z, H, Rd = zaru_zhr(nav[0], self._R, w_c, f_c, self.layout, n, var)
        self._apply(z, H, Rd, nav, par, P, dx_ep, counters, "zaru")
