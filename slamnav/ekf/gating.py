"""The GNSS gate's bookkeeping: outliers, lock-outs and the recovery rule.

The chi-square gate rejects a fix whose NIS is beyond its bound. A rejection means one of two
things, told apart by what follows:

- an **outlier**: the fix is wrong and the filter right. The next fix passes the gate again
  without help; the rejected fixes in between are counted as ``gnss_outliers``.
- a **lock-out**: the filter is wrong (a long coast, an IMU gap, a covariance that no longer
  holds the real error) and every good fix is refused. The recovery rule, after PX4 EKF2's GNSS
  reset on a fusion timeout: when the rejections have gone on for ``gnss_reset_timeout_s`` and
  at least ``gate_max_consecutive_rejections`` fixes, or at once for the first fix after a GNSS
  outage (no fix for ``gnss_outage_s``) or an IMU gap, the navigation block of P is inflated
  until the fix is consistent (factor ``NIS / dof``) and the fix is fused. That is a reset of
  position and velocity to GNSS level which keeps the correlations, so the attitude and the
  instrument errors learn from the drift of the coast too. The fixes refused before it are
  counted as ``gnss_rejected_lockout``, the recoveries as ``gnss_resets``.

``verdicts`` gives every rejected fix its time and kind (1 outlier, 2 lock-out): the series
``gnss_rejection`` of the run (plots, the rerun recording).
``gnss_rejected`` counts every rejection (outliers + lock-out + those still open at the end,
which are counted as outliers). Rejected fixes never feed the eps-mode NIS window. Fixes that
fall inside an IMU gap have no state to be compared with: the filter skips them
(``gnss_in_imu_gap``) and the first fix after the gap is the one the rule above applies to.
"""

from __future__ import annotations

import numpy as np

from ..config.ekf import EkfConfig


class GateBook:
    def __init__(self, cfg: EkfConfig, t, dt, gap_dt: float):
        self.cfg = cfg
        self.t = t
        self.gap_idx = np.flatnonzero(np.asarray(dt) > gap_dt)
        self.t_prev: float | None = None  # time of the previous fix offered to the gate
        self.k_prev: int | None = None
        self.first_rej: float | None = None  # time of the first of the running rejections
        self.n_rej = 0  # running consecutive rejections
        self.ratio = 1.0  # running mean of NIS / dof of the fused fixes
        self._open: list[float] = []  # times of the running rejections
        self.verdicts: list[tuple[float, float]] = []  # (t, 1 outlier | 2 lock-out) per rejection
        self.counters = dict(gnss_rejected=0, gnss_outliers=0, gnss_rejected_lockout=0,
                             gnss_resets=0, gnss_resets_after_outage=0)

    def offer(self, tg: float, k: int) -> str | None:
        """Called for every fix before its update; returns why the fix ends an outage ("GNSS
        outage of x s" / "IMU gap"), or None."""
        why = None
        if self.t_prev is not None:
            a, b = np.searchsorted(self.gap_idx, [self.k_prev + 1, k + 1])
            if b > a:
                why = "first fix after an IMU gap"
            elif tg - self.t_prev >= self.cfg.gnss_outage_s:
                why = f"first fix after a GNSS outage of {tg - self.t_prev:.1f} s"
        self.t_prev, self.k_prev = tg, k
        return why

    def rejected(self, tg: float, outage: str | None) -> str | None:
        """Count a rejection; return the reason to recover now, or None (wait: an outlier?)."""
        self.counters["gnss_rejected"] += 1
        self._open.append(tg)
        if self.n_rej == 0:
            self.first_rej = tg
        self.n_rej += 1
        if outage is not None:
            return outage
        if (self.n_rej >= self.cfg.gate_max_consecutive_rejections
                and tg - self.first_rej >= self.cfg.gnss_reset_timeout_s):
            return f"{self.n_rej} consecutive gate rejections over {tg - self.first_rej:.1f} s"
        return None

    def recovered(self, after_outage: bool) -> None:
        """The fix that was just rejected is fused after the inflation."""
        self.counters["gnss_rejected"] -= 1  # it was fused after all
        self.counters["gnss_rejected_lockout"] += self.n_rej - 1
        self.counters["gnss_resets"] += 1
        self.counters["gnss_resets_after_outage"] += int(after_outage)
        self.verdicts += [(x, 2.0) for x in self._open[:-1]]
        self._open = []
        self.n_rej = 0

    def accepted(self, nis: float | None = None, dof: int = 1) -> None:
        self.counters["gnss_outliers"] += self.n_rej
        self.verdicts += [(x, 1.0) for x in self._open]
        self._open = []
        self.n_rej = 0
        if nis is not None:
            a = 1.0 / self.cfg.eps_window
            self.ratio += a * (min(nis / dof, self.cfg.eps_max_inflation) - self.ratio)

    def threshold(self, thr: float) -> float:
        """The gate bound: the chi-square bound ``thr`` widened by the running mean NIS / dof
        of the fused fixes where it exceeds 1 (a filter whose covariance is measured to be too
        small by that factor would otherwise refuse its good fixes); a negative ``thr`` (gate
        off) stays off."""
        return thr * max(self.ratio, 1.0) if thr >= 0 else thr

    def finish(self) -> dict:
        self.accepted()
        return dict(self.counters)
