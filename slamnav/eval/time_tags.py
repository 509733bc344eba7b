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
the estimated latency (``graph.estimate_gnss_latency``).

A second test looks at each interval between two fixes, as ``ins.gnss_timing`` does, but with the
estimate's velocity integrated over the interval as the path in place of the mean Doppler
velocity: the inertial velocity follows a walker's steps and a vehicle's turns inside the
interval, which the mean of two Doppler velocities misses (a 0.6 m/s swing in 0.25 s is 4 cm of
path, as large as a 0.2 s jump at walking speed). The interval that ends at the first late fix is
predicted before that fix is used, so even a filter that follows the late fixes within a second
shows the jump there."""

from __future__ import annotations

import numpy as np

from ..geo import lla_diff_to_ned, ned_offset_to_lla
from ..ins.gnss_timing import MIN_SPEED_MPS, TimeTagJumps, interval_jumps
from ..types import GnssFixes, Trajectory
from .align import interpolate_trajectory

WINDOW_S = 5.0
MIN_STEP_S = 0.05  #: reported from this size of apparent step (s; the estimate absorbs part of a jump) ...
STEP_SIGMAS = 6.0  #: ... and this many sigmas of the two medians' difference
MIN_FIXES = 5  #: per side
MAX_LATENCY_S = 1.0  #: the largest latency the interval test models (``_latency_before``)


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


def _cumulative_path(tr: Trajectory) -> np.ndarray:
    """(N, 3) the estimate's velocity integrated from its first epoch (trapezoids, m, NED)."""
    dt = np.diff(tr.t)[:, None]
    return np.vstack([np.zeros(3), np.cumsum(0.5 * dt * (tr.vel_n[1:] + tr.vel_n[:-1]), axis=0)])


def estimated_path_jumps(tr: Trajectory, gnss: GnssFixes, lever_arm_b) -> TimeTagJumps:
    """Time-tag jumps of consecutive fixes inside ``tr`` against the antenna path the estimate
    says was travelled over each tagged interval (its velocity integrated, plus the turn of the
    lever arm). The path's sigma along the track: the estimate's velocity sigma (or, without
    one, the fixes' Doppler sigma) over the interval."""
    m = (gnss.t >= tr.t[0]) & (gnss.t <= tr.t[-1])
    g = gnss.select(m)
    if len(g) < 2:
        return TimeTagJumps(np.zeros(0), np.zeros(0))
    C = _cumulative_path(tr)
    Ct = _path_at(tr, C, g.t)
    est = interpolate_trajectory(tr, g.t)
    arm_n = np.einsum("kij,j->ki", est.R_nb, np.asarray(lever_arm_b, float))
    path = np.diff(Ct, axis=0) + np.diff(arm_n, axis=0)
    v_end = est.vel_n[1:]
    dv = np.diff(est.vel_n, axis=0)
    r = path - lla_diff_to_ned(g.lla[1:], g.lla[:-1])
    sig_p = np.sqrt(np.sum(g.pos_sigma_n[1:] ** 2 + g.pos_sigma_n[:-1] ** 2, axis=1))
    lat, lat_sigma = _latency_before(g.t[1:], r, dv, sig_p)
    sv = _interval_velocity_sigma(tr, g)
    s2 = np.sum(v_end * v_end, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sig_v = np.sqrt(np.sum(v_end * v_end * sv ** 2, axis=1) / s2)
    sig_path = np.hypot(sig_v * np.diff(g.t), lat_sigma * np.linalg.norm(dv, axis=1))
    path = path - lat[:, None] * dv
    v_seg = _missed_segment_velocity(tr, C, Ct[1:], g.t[1:], r - lat[:, None] * dv, v_end, s2)
    return interval_jumps(g, path, v_seg, sig_path)


def _path_at(tr: Trajectory, C: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(len(t), 3) the cumulative path ``C`` of ``tr`` at times ``t`` (linear)."""
    return np.column_stack([np.interp(t, tr.t, C[:, k]) for k in range(3)])


def _missed_segment_velocity(tr: Trajectory, C: np.ndarray, C1: np.ndarray, t1: np.ndarray,
                             r: np.ndarray, v_end: np.ndarray, s2: np.ndarray) -> np.ndarray:
    """The mean estimated velocity over the path a jump ``tau`` leaves out (from ``t - tau`` to
    ``t`` at the interval's end), with ``tau`` first from the end velocity: in a turn the
    missed piece of path is not along the velocity at the tag (one refinement step). ``C1``:
    the path at the interval ends ``t1``; ``s2``: the end velocities' squared norms."""
    with np.errstate(invalid="ignore", divide="ignore"):
        tau0 = np.sum(r * v_end, axis=1) / s2
    ok = np.isfinite(tau0) & (np.abs(tau0) >= 1e-3) & (np.abs(tau0) <= MAX_LATENCY_S)
    ta = np.clip(t1 - np.where(ok, tau0, 0.0), tr.t[0], tr.t[-1])
    with np.errstate(invalid="ignore", divide="ignore"):
        v_seg = (C1 - _path_at(tr, C, ta)) / (t1 - ta)[:, None]
    return np.where((ok & (np.abs(t1 - ta) >= 1e-3))[:, None], v_seg, v_end)


def _latency_before(t: np.ndarray, r: np.ndarray, dv: np.ndarray, sig_p: np.ndarray):
    """Per interval, the fixes' latency ``L`` (s) fitted over the intervals within ``WINDOW_S``
    on both sides of it (without it and its two neighbours, which a jump there dominates), and
    its 1-sigma. A latency makes the fixes lag the path by ``L dv`` over an
    interval whose velocity changes by ``dv`` (a walker's steps, a turn): least squares of
    ``r = L dv`` there, without the intervals a jump or a spike dominates (``|r|`` beyond
    ``MAX_LATENCY_S |dv|`` and ``STEP_SIGMAS`` of the fixes' noise)."""
    good = np.all(np.isfinite(r), axis=1) & np.all(np.isfinite(dv), axis=1)
    good &= np.linalg.norm(r, axis=1) <= MAX_LATENCY_S * np.linalg.norm(dv, axis=1) + STEP_SIGMAS * sig_p
    rv = np.where(good, np.sum(np.where(good[:, None], r * dv, 0.0), axis=1), 0.0)
    vv = np.where(good, np.sum(np.where(good[:, None], dv * dv, 0.0), axis=1), 0.0)
    ww = np.where(good, sig_p ** 2 * vv, 0.0)
    c_rv, c_vv, c_ww = (np.r_[0.0, np.cumsum(a)] for a in (rv, vv, ww))
    lo = np.searchsorted(t, t - WINDOW_S, side="left")
    hi = np.searchsorted(t, t + WINDOW_S, side="right")
    i = np.arange(t.size)
    a, b = np.maximum(i - 1, lo), np.minimum(i + 2, hi)  # without the interval and its neighbours

    def window(c):
        return (c[a] - c[lo]) + (c[hi] - c[b])
    den = window(c_vv)
    with np.errstate(invalid="ignore", divide="ignore"):
        lat = np.where(den > 0, window(c_rv) / den, 0.0)
        sigma = np.where(den > 0, np.sqrt(np.maximum(window(c_ww), 0.0)) / den, 0.0)
    return lat, sigma


def _interval_velocity_sigma(tr: Trajectory, g: GnssFixes) -> np.ndarray:
    """(J-1, 3) the largest velocity 1-sigma of the estimate over each interval between fixes
    (the prior before an update, a start before the heading is known), or without estimate
    sigmas the larger Doppler sigma of the two fixes."""
    if tr.vel_sigma_n is None:
        return np.maximum(g.vel_sigma_n[1:], g.vel_sigma_n[:-1])
    i0 = np.searchsorted(tr.t, g.t[:-1], side="left")
    i1 = np.maximum(np.searchsorted(tr.t, g.t[1:], side="right"), i0 + 1)
    return np.array([tr.vel_sigma_n[a:b].max(axis=0) for a, b in zip(i0, i1)]).reshape(-1, 3)


def residual_step_warning(tr: Trajectory, gnss: GnssFixes | None, lever_arm_b) -> str | None:
    """One line for run.json when the fixes' tags jump against ``tr`` (an interval's path, or a
    step of the apparent latency), else None."""
    if gnss is None or len(gnss) < 2:
        return None
    j = estimated_path_jumps(tr, gnss, lever_arm_b)
    if j.t.size:  # the first is the onset; an estimate that followed the late fixes adds more
        return (f"GNSS time tags: {j.t.size} apparent jump(s) of the tags against the estimated motion "
                f"between fixes, the first {j.jump_s[0]:+.3f} s at t={j.t[0]:.3f} s (a receiver clock "
                f"jump?); [graph] estimate_gnss_latency = true with the batch estimator corrects it")
    if len(gnss) < 2 * MIN_FIXES:
        return None
    j = latency_steps(*apparent_latency(tr, gnss, lever_arm_b))
    if j.t.size == 0:
        return None
    i = int(np.argmax(np.abs(j.jump_s)))
    return (f"GNSS time tags: the fixes' apparent latency against the estimate steps {j.t.size} "
            f"time(s), largest {j.jump_s[i]:+.3f} s near t={j.t[i]:.1f} s (a receiver clock jump?); "
            f"[graph] estimate_gnss_latency = true with the batch estimator corrects it")
