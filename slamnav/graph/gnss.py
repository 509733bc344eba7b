"""GNSS fixes in the tangent frame ``n0`` (pure numpy): antenna positions/velocities and their
covariances rotated from local NED into n0, and the fix used at each keyframe."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import GnssFixes
from .tangent import TangentFrame

_TOL = 1e-6
#: s: a position difference over a longer span gives no velocity (:func:`reset_to_fix`)
MAX_DIFF_S = 15.0


@dataclass(frozen=True, eq=False)
class GnssN0:
    t: np.ndarray  #: (M,)
    p_ant_n0: np.ndarray  #: (M, 3) m
    pos_cov_n0: np.ndarray  #: (M, 3, 3) m^2
    v_ant_n0: np.ndarray  #: (M, 3) m/s, NaN where absent
    vel_cov_n0: np.ndarray  #: (M, 3, 3)
    has_vel: np.ndarray  #: (M,) bool
    v_ned: np.ndarray  #: (M, 3) local NED as given


def gnss_in_frame(g: GnssFixes, frame: TangentFrame) -> GnssN0:
    R = frame.R_n0n(g.lla)
    p = frame.from_lla(g.lla)
    pc = R @ (g.pos_sigma_n[..., None] ** 2 * np.eye(3)) @ np.swapaxes(R, -1, -2)
    hv = g.has_vel
    v = np.einsum("mij,mj->mi", R, np.where(hv[:, None], g.vel_n, 0.0))
    v[~hv] = np.nan
    vs = np.where(hv[:, None], g.vel_sigma_n, 1.0)
    vc = R @ (vs[..., None] ** 2 * np.eye(3)) @ np.swapaxes(R, -1, -2)
    return GnssN0(t=np.asarray(g.t), p_ant_n0=p, pos_cov_n0=pc, v_ant_n0=v, vel_cov_n0=vc,
                  has_vel=hv, v_ned=np.asarray(g.vel_n))


def fix_at_keyframes(gnss_t: np.ndarray, kf_t: np.ndarray) -> np.ndarray:
    """Index of the GNSS fix at each keyframe time (within 1 us), else -1."""
    gnss_t = np.asarray(gnss_t, float)
    if gnss_t.size == 0:
        return np.full(kf_t.size, -1)
    j = np.clip(np.searchsorted(gnss_t, kf_t), 0, gnss_t.size - 1)
    jm = np.clip(j - 1, 0, gnss_t.size - 1)
    best = np.where(np.abs(gnss_t[jm] - kf_t) < np.abs(gnss_t[j] - kf_t), jm, j)
    return np.where(np.abs(gnss_t[best] - kf_t) <= _TOL, best, -1)


def velocity_near(g: GnssN0, t: float, span: float = 1.0) -> np.ndarray | None:
    """Velocity in n0 near ``t``: the fix's own velocity, else the difference of positions
    within ``span`` seconds; None if neither exists."""
    j = int(np.argmin(np.abs(g.t - t)))
    if abs(g.t[j] - t) < 0.05 and g.has_vel[j]:
        return g.v_ant_n0[j]
    m = (g.t >= t - 1e-9) & (g.t <= t + span)
    idx = np.flatnonzero(m)
    if idx.size >= 2 and g.t[idx[-1]] - g.t[idx[0]] > 0.05:
        return (g.p_ant_n0[idx[-1]] - g.p_ant_n0[idx[0]]) / (g.t[idx[-1]] - g.t[idx[0]])
    return None


def displacement_velocity(g: GnssN0, t: float, min_dist_m: float = 10.0,
                          max_span_s: float = 30.0) -> np.ndarray | None:
    """Mean velocity in n0 from the first fix at/after ``t`` to the first one at least
    ``min_dist_m`` away (within ``max_span_s``): a heading source for logs without GNSS
    velocity and sparse fixes."""
    j0 = int(np.searchsorted(g.t, t - 1e-9))
    if j0 >= g.t.size:
        return None
    for j in range(j0 + 1, g.t.size):
        if g.t[j] - g.t[j0] > max_span_s:
            break
        d = g.p_ant_n0[j] - g.p_ant_n0[j0]
        if np.linalg.norm(d) >= min_dist_m:
            return d / (g.t[j] - g.t[j0])
    return None


def acceleration_near(g: GnssN0, t: float, span: float = 1.0) -> np.ndarray:
    """Acceleration in n0 near ``t`` from GNSS velocities (zero if unavailable)."""
    m = (g.t >= t - 1e-9) & (g.t <= t + span) & g.has_vel
    idx = np.flatnonzero(m)
    if idx.size >= 2 and g.t[idx[-1]] - g.t[idx[0]] > 0.05:
        return (g.v_ant_n0[idx[-1]] - g.v_ant_n0[idx[0]]) / (g.t[idx[-1]] - g.t[idx[0]])
    return np.zeros(3)


def reset_to_fix(R_n0b: np.ndarray, v_n0: np.ndarray, t_fix: float, p_ant_n0: np.ndarray,
                 lever_arm_b: np.ndarray, v_body_n0: np.ndarray | None,
                 prev_fix: tuple[float, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity (n0) of a keyframe at a fix, from the dead-reckoned attitude
    ``R_n0b`` and velocity ``v_n0``: the body origin under the antenna ``p_ant_n0`` (lever arm
    ``lever_arm_b``, body); the velocity ``v_body_n0`` the fix gives (its antenna velocity less the
    arm's rotation term; None: none, or not used), else the causal mean velocity since the
    previous fix ``prev_fix = (t, p_ant_n0)`` when that is at most :data:`MAX_DIFF_S` before,
    else ``v_n0``. The rule of the offline dead reckoning (previous fix: the one before in the
    fix list) and of the live keyframes (the last fix received)."""
    p = p_ant_n0 - R_n0b @ lever_arm_b
    if v_body_n0 is not None:
        return p, v_body_n0
    if prev_fix is not None and t_fix - prev_fix[0] <= MAX_DIFF_S:
        return p, (p_ant_n0 - prev_fix[1]) / (t_fix - prev_fix[0])
    return p, v_n0
