"""A GNSS time-tag step, seen after the run: the fixes against the estimated trajectory.

A receiver clock that jumps by ``tau`` from some fix on makes every later fix carry the antenna
of ``tau`` earlier: against the inertial trajectory it lies ``-v tau`` along the track. Whatever
the estimator (the EKF follows the late fixes with a lag, a smoother spreads the step over the
inertial time constant), the residual along the track, divided by the speed, -- the fix's
*apparent latency* ``tau_j = -(d_j . v_j) / |v_j|^2`` -- steps at the jump. This module finds
that step: the median apparent latency of the fixes in ``WINDOW_S`` after a fix against the
median of those before it (medians: a spike or a short burst of bad fixes moves them little).

It complements ``ins.gnss_timing`` (fix-to-fix displacement against the Doppler velocity,
before the run), which needs the jump to stand out of one interval's noise: a 0.2 s jump at
40 m/s with 1.5 m fixes does not, but its step in the apparent latency, averaged over 5 s of
fixes, does. It needs motion (``MIN_SPEED_MPS``); a jump during a standstill shows when the
vehicle moves again, if the trajectory has not absorbed it by then. Correcting the step needs
the estimated latency (``graph.estimate_gnss_latency``)."""

from __future__ import annotations

import numpy as np

from ..geo import lla_diff_to_ned, ned_offset_to_lla
from ..ins.gnss_timing import MIN_SPEED_MPS, TimeTagJumps
from ..types import GnssFixes, Trajectory
from .align import interpolate_trajectory

WINDOW_S = 5.0
MIN_STEP_S = 0.05  #: reported from this size of apparent step (s; the estimate absorbs part of a jump) ...
STEP_SIGMAS = 6.0  #: ... and this many sigmas of the two medians' difference
MIN_FIXES = 5  #: per side


def apparent_latency(tr: Trajectory, gnss: GnssFixes, lever_arm_b) -> tuple[np.ndarray, ...]:
    """(t, tau, sigma) of the fixes inside ``tr`` where it moves at least ``MIN_SPEED_MPS``:
    each fix's along-track residual against the estimated antenna over the speed (s), and its
    1-sigma from the fix's position sigma along the track."""
    m = (gnss.t >= tr.t[0]) & (gnss.t <= tr.t[-1])
    t = gnss.t[m]
    if t.size == 0:
        return t, t.copy(), t.copy()
    est = interpolate_trajectory(tr, t)
    ant = ned_offset_to_lla(est.lla, np.einsum("kij,j->ki", est.R_nb, np.asarray(lever_arm_b, float)))
    d = lla_diff_to_ned(gnss.lla[m], ant)
    v = est.vel_n
    s2 = np.sum(v * v, axis=1)
    moving = s2 >= MIN_SPEED_MPS ** 2
    s2 = np.where(moving, s2, 1.0)
    tau = -np.sum(d * v, axis=1) / s2
    u2 = v * v / s2[:, None]
    sigma = np.sqrt(np.sum(u2 * gnss.pos_sigma_n[m] ** 2, axis=1) / s2)
    return t[moving], tau[moving], sigma[moving]


_CHUNK = 1 << 20  #: window values sorted at once (bounds the memory of dense fixes)


def window_medians(x: np.ndarray, start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """``np.median(x[start[i]:start[i] + count[i]])`` for every ``i`` (``count >= 1``), the same
    float64 values without a Python loop: the windows padded with +inf, sorted, and the middle
    one (odd count) or the mean of the middle two (even count) taken; NaN where a window holds
    one, as ``np.median`` gives."""
    out = np.empty(start.size)
    width = int(count.max()) if count.size else 0
    col = np.arange(width)
    rows = max(1, _CHUNK // max(width, 1))
    for a in range(0, start.size, rows):
        s, c = start[a:a + rows], count[a:a + rows]
        w = np.where(col < c[:, None], x[np.minimum(s[:, None] + col, x.size - 1)], np.inf)
        w.sort(axis=1)
        r, h = np.arange(s.size), c // 2
        upper, lower = w[r, h], w[r, np.maximum(h - 1, 0)]
        med = np.where(c % 2 == 1, upper, (lower + upper) / 2)
        out[a:a + rows] = np.where(np.isnan(w).any(axis=1), np.nan, med)
    return out


def _side(tau, sigma, start, count) -> tuple[np.ndarray, np.ndarray]:
    """Medians of the windows and their sigmas (1.2533 sigma / sqrt(n) of a Gaussian sample's
    median)."""
    return (window_medians(tau, start, count),
            1.2533 * window_medians(sigma, start, count) / np.sqrt(count))


def latency_steps(t: np.ndarray, tau: np.ndarray, sigma: np.ndarray) -> TimeTagJumps:
    """Steps of the apparent latency: at each fix, the median of the next ``WINDOW_S`` against
    the previous; steps of at least ``MIN_STEP_S`` and ``STEP_SIGMAS``, the strongest within a
    window (t of the first fix after the step, its size)."""
    lo = np.searchsorted(t, t - WINDOW_S, side="left")
    hi = np.searchsorted(t, t + WINDOW_S, side="left")
    at = np.arange(t.size)
    ok = np.flatnonzero((at - lo >= MIN_FIXES) & (hi - at >= MIN_FIXES))
    step = np.zeros(t.size)
    z = np.zeros(t.size)
    mL, sL = _side(tau, sigma, lo[ok], ok - lo[ok])
    mR, sR = _side(tau, sigma, ok, hi[ok] - ok)
    step[ok] = mR - mL
    z[ok] = (mR - mL) / np.maximum(np.hypot(sL, sR), 1e-12)
    cand = (np.abs(step) >= MIN_STEP_S) & (np.abs(z) >= STEP_SIGMAS)
    keep = [c for c in np.flatnonzero(cand)
            if np.abs(z[c]) >= np.abs(z[(t >= t[c] - WINDOW_S) & (t <= t[c] + WINDOW_S)]).max()]
    return TimeTagJumps(t=t[keep], jump_s=step[keep])


def residual_step_warning(tr: Trajectory, gnss: GnssFixes | None, lever_arm_b) -> str | None:
    """One line for run.json when the fixes' apparent latency against ``tr`` steps, else None."""
    if gnss is None or len(gnss) < 2 * MIN_FIXES:
        return None
    j = latency_steps(*apparent_latency(tr, gnss, lever_arm_b))
    if j.t.size == 0:
        return None
    i = int(np.argmax(np.abs(j.jump_s)))
    return (f"GNSS time tags: the fixes' apparent latency against the estimate steps {j.t.size} "
            f"time(s), largest {j.jump_s[i]:+.3f} s near t={j.t[i]:.1f} s (a receiver clock jump?); "
            f"[graph] estimate_gnss_latency = true with the batch estimator corrects it")
