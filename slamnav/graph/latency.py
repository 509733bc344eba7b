"""The GNSS latency as graph variables (opt-in ``graph.estimate_gnss_latency``, batch only):
constant over segments of ``graph.gnss_latency_segment_s``, so that a receiver clock that
jumps (a time-tag step) is found and corrected, as well as a constant latency.

A fix stamped ``t_k`` that is ``tau`` seconds late measured the antenna at ``t_k - tau``. To
first order in ``tau`` (0.2 s x the change of velocity over 0.2 s is centimetres on a car or a
UAV):

    position:  z_p = p_k + R_k l_b - v_k tau         (keys X(k), V(k), D(s))
    velocity:  z_v = v_k - a_k tau                   (keys V(k), D(s))

``a_k`` is the navigation-frame acceleration at k, from the interval's mean specific force at
the initial attitude plus gravity (a constant of the factor, like the lever-arm velocity term).
``D(s)`` is a 1-vector per segment ``s``, each with a loose zero-mean prior
(``LATENCY_PRIOR_S``) and no tie to its neighbours: a segment's latency is what its own fixes
and the inertial motion through them say. It is observable only where the vehicle moves and
its velocity changes (a time shift of a straight, steady track is an along-track offset); an
unobservable segment keeps its prior's sigma and is skipped by the step test. Segments also
break at the time-tag jumps that the fixes alone show (``ins.gnss_timing``), so a clock jump
found there is modelled exactly.

Python CustomFactors: the one model here that gtsam has no C++ factor for; opt-in, so the
default graph keeps its C++ factors. Jacobians checked against central differences in the
tests."""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from ..frames import skew
from .keys import V, X

LATENCY_PRIOR_S = 1.0


def D(s: int = 0) -> int:
    """The latency variable (s, a 1-vector) of segment ``s``."""
    return gtsam.symbol("d", s)


def latency_keys(fix_seg: np.ndarray) -> tuple[int, ...]:
    """The latency variables of the segments ``fix_seg`` numbers."""
    return tuple(D(s) for s in range(int(fix_seg.max()) + 1 if fix_seg.size else 0))


def latency_prior(s: int = 0) -> gtsam.NonlinearFactor:
    return gtsam.PriorFactorVector(D(s), np.zeros(1), gtsam.noiseModel.Isotropic.Sigma(1, LATENCY_PRIOR_S))


def fix_segments(t_fix: np.ndarray, segment_s: float, breaks: np.ndarray) -> np.ndarray:
    """The latency segment of each fix time: a new segment every ``segment_s`` seconds from
    the first fix (one segment when infinite) and at every time in ``breaks`` (the first fix
    at or after it starts a segment). Numbered 0, 1, ... without gaps."""
    t = np.asarray(t_fix, float)
    if t.size == 0:
        return np.zeros(0, dtype=np.int64)
    edges = [] if not np.isfinite(segment_s) else list(np.arange(t[0] + segment_s, t[-1], segment_s))
    edges = np.unique(np.concatenate([np.asarray(edges, float), np.asarray(breaks, float)]))
    raw = np.searchsorted(edges, t, side="right")
    return np.unique(raw, return_inverse=True)[1].astype(np.int64)


def latency_position_factor(k: int, p_ant_n0: np.ndarray, model, lever_arm_b: np.ndarray,
                            s: int = 0) -> gtsam.CustomFactor:
    z = np.asarray(p_ant_n0, float)
    arm = np.asarray(lever_arm_b, float)

    def error(this, values, H):
        pose = values.atPose3(X(k))
        v = values.atVector(V(k))
        tau = float(values.atVector(d)[0])
        R = pose.rotation().matrix()
        if H is not None:
            H[0] = np.hstack([-R @ skew(arm), R])
            H[1] = -tau * np.eye(3)
            H[2] = -v.reshape(3, 1)
        return pose.translation() + R @ arm - v * tau - z

    d = D(s)
    return gtsam.CustomFactor(model, [X(k), V(k), d], error)


def latency_velocity_factor(k: int, v_n0: np.ndarray, model, a_n0: np.ndarray,
                            s: int = 0) -> gtsam.CustomFactor:
    z = np.asarray(v_n0, float)
    a = np.asarray(a_n0, float)
    d = D(s)

    def error(this, values, H):
        v = values.atVector(V(k))
        tau = float(values.atVector(d)[0])
        if H is not None:
            H[0] = np.eye(3)
            H[1] = -a.reshape(3, 1)
        return v - a * tau - z

    return gtsam.CustomFactor(model, [V(k), d], error)


#: an estimated latency is reported as a warning beyond this (s) and 3 sigma
WARN_LATENCY_S = 0.02


def latency_warning(tau: float, sigma: float) -> str | None:
    """One line for run.json when the estimated latency is significant, else None."""
    if not (abs(tau) > WARN_LATENCY_S and (not np.isfinite(sigma) or abs(tau) > 3.0 * sigma)):
        return None
    return (f"GNSS latency: the fixes are {tau:+.3f} s (1-sigma {sigma:.3f} s) late against the "
            f"IMU; compensate with [gnss] time_offset_s = {-tau:.3f}")


# ----------------------------------------------------------------- the estimated profile

#: a segment whose latency sigma is above this (s) is taken as unobservable (its prior's)
OBSERVED_SIGMA_S = 0.05
#: a latency step is reported from this size (s) and STEP_SIGMAS of its sigma
MIN_STEP_S = 0.1
STEP_SIGMAS = 4.0


@dataclass(frozen=True, eq=False)
class LatencyProfile:
    """The estimated latency per segment, and its regimes (runs of observable segments whose
    latency agrees; a new regime starts at a step). ``tau`` is the whole latency: the shift
    the fixes were re-tagged by (:func:`retag_shift`) plus the variable's ``residual``."""

    t0: np.ndarray  #: (S,) first fix time of each segment
    t1: np.ndarray  #: (S,) last fix time
    tau: np.ndarray  #: (S,) s
    sigma: np.ndarray  #: (S,) s, NaN without marginals
    regimes: tuple[tuple[float, float, float, float], ...]  #: (t_start, t_end, tau, sigma)
    groups: tuple[tuple[int, ...], ...] = ()  #: each regime's observable segments
    residual: np.ndarray | None = None  #: (S,) the latency variables themselves


def latency_profile(values: gtsam.Values, marginals, fix_t: np.ndarray, fix_seg: np.ndarray,
                    fix_shift: np.ndarray | None = None) -> LatencyProfile:
    """Read the segment latencies (and, with marginals, their joint covariance), add the
    fixes' re-tagging shift (s, per fix; none: 0), and split them into regimes at the steps.
    ``fix_t`` are the re-tagged times; the profile's times are the log's own tags."""
    S = int(fix_seg.max()) + 1 if fix_seg.size else 0
    tags = fix_t if fix_shift is None else fix_t + fix_shift  # the times as the log gives them
    t0 = np.array([tags[fix_seg == s].min() for s in range(S)])
    t1 = np.array([tags[fix_seg == s].max() for s in range(S)])
    res = np.array([float(values.atVector(D(s))[0]) for s in range(S)])
    shift = np.zeros(S) if fix_shift is None else np.array(
        [float(np.mean(fix_shift[fix_seg == s])) for s in range(S)])
    tau = res + shift
    cov = _joint_covariance(marginals, S)
    sigma = np.sqrt(np.diag(cov)) if cov is not None else np.full(S, np.nan)
    groups = _groups(tau, cov)
    return LatencyProfile(t0, t1, tau, sigma, _regimes(t0, t1, tau, cov, groups),
                          tuple(tuple(g) for g in groups), res)


#: the first-order model (``p - v tau``) is refined by re-tagging the fixes while a regime's
#: latency variable is beyond this (s): the velocity changes within a large latency (a walker's
#: steps in 1 s), which the first order misses
RETAG_S = 0.05
MAX_PASSES = 5


def needs_retag(p: LatencyProfile) -> bool:
    """Whether another pass with the fixes re-tagged is needed: a step (to locate), or a
    regime whose latency variable is beyond :data:`RETAG_S`."""
    if len(p.regimes) > 1:
        return True
    return any(abs(float(np.mean(p.residual[list(g)]))) > RETAG_S for g in p.groups)


def fix_latency(p: LatencyProfile, fix_seg: np.ndarray) -> np.ndarray:
    """Each fix's latency: its regime's (a fix in an unobservable segment takes the regime
    before it, or the first)."""
    S = p.tau.size
    seg_tau = np.full(S, np.nan)
    for g, r in zip(p.groups, p.regimes):
        seg_tau[list(g)] = r[2]
    if np.isnan(seg_tau).all():
        return np.zeros(fix_seg.size)
    first = seg_tau[np.flatnonzero(~np.isnan(seg_tau))[0]]
    for s in range(S):  # fill forward
        if np.isnan(seg_tau[s]):
            seg_tau[s] = seg_tau[s - 1] if s > 0 else first
    return seg_tau[fix_seg]


def retag(g, shift_s: np.ndarray):
    """The fixes with their tags moved earlier by ``shift_s`` (each fix measured the antenna at
    its tag minus its latency), or None when that would put them out of order."""
    from ..types import GnssFixes
    t = np.asarray(g.t, float) - np.asarray(shift_s, float)
    if t.size > 1 and not np.all(np.diff(t) > 0):
        return None
    return GnssFixes(t, g.lla, g.pos_sigma_n, g.vel_n, g.vel_sigma_n, g.quality)


def _joint_covariance(marginals, S: int) -> np.ndarray | None:
    if marginals is None or S == 0:
        return None
    keys = gtsam.KeyVector([D(s) for s in range(S)])
    try:
        return np.asarray(marginals.jointMarginalCovariance(keys).fullMatrix())
    except RuntimeError:
        return None


def _mean(tau: np.ndarray, cov: np.ndarray | None, idx: list[int]) -> tuple[float, float]:
    """Generalised least-squares mean of ``tau[idx]`` and its sigma (plain mean, NaN sigma
    without the covariance)."""
    if cov is None:
        return float(np.mean(tau[idx])), float("nan")
    C = cov[np.ix_(idx, idx)]
    w = np.linalg.solve(C, np.ones(len(idx)))
    var = 1.0 / float(np.sum(w))
    return float(var * (w @ tau[idx])), float(np.sqrt(var))


def _groups(tau, cov) -> list[list[int]]:
    sig = np.sqrt(np.diag(cov)) if cov is not None else np.zeros(tau.size)
    seen = [s for s in range(tau.size) if sig[s] <= OBSERVED_SIGMA_S]
    groups: list[list[int]] = []
    for s in seen:
        if groups:
            m, sm = _mean(tau, cov, groups[-1])
            sm = 0.0 if not np.isfinite(sm) else sm
            if abs(tau[s] - m) <= max(MIN_STEP_S, STEP_SIGMAS * np.hypot(sig[s], sm)):
                groups[-1].append(s)
                continue
        groups.append([s])
    return groups


def _regimes(t0, t1, tau, cov, groups) -> tuple:
    out = []
    for gi, idx in enumerate(groups):
        m, sm = _mean(tau, cov, idx)
        start = float(t0[idx[0]]) if gi else float(t0[0])
        end = float(t0[groups[gi + 1][0]]) if gi + 1 < len(groups) else float(t1[-1])
        out.append((start, end, m, sm))
    return tuple(out)


def step_times(p: LatencyProfile, records, values: gtsam.Values, lever_arm_b: np.ndarray,
               fix_t: np.ndarray, fix_seg: np.ndarray) -> list[float]:
    """The fix time at which the tags jumped, for each step between regimes: among the fixes
    of the segments from the old regime's last to the new regime's first, the split that fits
    the old latency before it and the new one after it best (the least sum of squared
    whitened position residuals at ``values``)."""
    from .keys import V, X
    arm = np.asarray(lever_arm_b, float)
    pos = [r for r in records if r.kind == "pos"]
    out = []
    for (a, b), (ra, rb) in zip(zip(p.groups, p.groups[1:]), zip(p.regimes, p.regimes[1:])):
        near = [r for r in pos if a[-1] <= fix_seg[r.fix] <= b[0]]
        if len(near) < 2:
            continue
        near.sort(key=lambda r: fix_t[r.fix])
        cost = np.zeros((len(near), 2))
        for i, r in enumerate(near):
            pose, v = values.atPose3(X(r.k)), values.atVector(V(r.k))
            pred = pose.translation() + pose.rotation().matrix() @ arm
            W = np.linalg.inv(r.cov_n0)
            for c, tau in enumerate((ra[2], rb[2])):
                e = pred - v * tau - r.z_n0
                cost[i, c] = e @ W @ e
        # split before fix i: old latency on near[:i], new on near[i:]
        total = np.r_[0.0, np.cumsum(cost[:, 0])] + np.r_[np.cumsum(cost[::-1, 1])[::-1], 0.0]
        i = int(np.argmin(total[1:])) + 1  # at least one fix on the old side
        out.append(float(fix_t[near[min(i, len(near) - 1)].fix]))
    return out


def latency_report(p: LatencyProfile) -> tuple[dict, list[str]]:
    """run.json values (the first regime's latency, the last one's, the number of steps) and
    warnings."""
    if not p.regimes:
        nan = float("nan")
        return {"gnss_latency_s": nan, "gnss_latency_sigma_s": nan, "gnss_latency_final_s": nan,
                "gnss_latency_steps": 0.0}, []
    _, _, tau, sig = p.regimes[0]
    values = {"gnss_latency_s": tau, "gnss_latency_sigma_s": sig,
              "gnss_latency_final_s": p.regimes[-1][2],
              "gnss_latency_steps": float(len(p.regimes) - 1)}
    warnings = [w for w in [latency_warning(tau, sig)] if w]
    for (_, _, a, _), (t, _, b, sb) in zip(p.regimes, p.regimes[1:]):
        warnings.append(f"GNSS time tags: the latency steps from {a:+.3f} s to {b:+.3f} s "
                        f"(1-sigma {sb:.3f} s) near t={t:.1f} s, a receiver clock jump; the "
                        f"segment latencies correct the fixes after it")
    return values, warnings
