"""Time matching of an estimate and the truth.

The truth is interpolated to the estimate's epochs: latitude, longitude (unwrapped), height and
NED velocity linearly, attitude by slerp between the bracketing truth quaternions. Estimate
epochs outside the truth's time span, or inside a gap of the truth (longer than 5 median truth
periods and 0.5 s), are dropped (never extrapolated or bridged).
"""

from __future__ import annotations

import numpy as np

from ..errors import SlamnavError
from ..frames import quat_conj, quat_mul, quat_normalize, quat_to_rotvec, rotvec_to_quat
from ..types import Trajectory

#: estimate epochs may lie this far outside the truth span and still be matched (s)
TIME_TOLERANCE_S = 1e-9


def interp_quat(t_src: np.ndarray, q_src: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Slerp of scalar-first unit quaternions ``q_src`` (at ascending ``t_src``) to times ``t``
    (inside ``[t_src[0], t_src[-1]]``)."""
    t_src = np.asarray(t_src, float)
    q_src = quat_normalize(np.asarray(q_src, float))
    t = np.asarray(t, float)
    if t_src.size == 1:
        return np.repeat(q_src[:1], t.size, axis=0)
    i = np.clip(np.searchsorted(t_src, t, side="right") - 1, 0, t_src.size - 2)
    q0, q1 = q_src[i], q_src[i + 1]
    dt = t_src[i + 1] - t_src[i]
    frac = np.clip((t - t_src[i]) / dt, 0.0, 1.0)
    dq = quat_mul(quat_conj(q0), q1)
    dq = np.where(dq[:, :1] < 0, -dq, dq)  # shortest arc
    return quat_normalize(quat_mul(q0, rotvec_to_quat(quat_to_rotvec(dq) * frac[:, None])))


def interpolate_trajectory(tr: Trajectory, t: np.ndarray) -> Trajectory:
    """``tr`` evaluated at times ``t`` (all inside its span): position, velocity, attitude, and
    the per-epoch sigmas/biases where present (linearly). Covariances are not carried."""
    t = np.asarray(t, float)
    if t.size and (t[0] < tr.t[0] - TIME_TOLERANCE_S or t[-1] > tr.t[-1] + TIME_TOLERANCE_S):
        raise SlamnavError(f"cannot interpolate {tr.label or 'trajectory'} outside "
                           f"[{tr.t[0]:.3f}, {tr.t[-1]:.3f}] s")
    tc = np.clip(t, tr.t[0], tr.t[-1])

    def lin(a):
        return np.column_stack([np.interp(tc, tr.t, a[:, k]) for k in range(a.shape[1])])

    lla = np.array(tr.lla, float)
    lla[:, 1] = np.unwrap(lla[:, 1])
    lla_i = lin(lla)
    lla_i[:, 1] = (lla_i[:, 1] + np.pi) % (2 * np.pi) - np.pi
    kw = {}
    for f in ("pos_sigma_n", "vel_sigma_n", "att_sigma", "gyro_bias", "accel_bias",
              "gyro_bias_sigma", "accel_bias_sigma"):
        v = getattr(tr, f)
        if v is not None:
            kw[f] = lin(v)
    return Trajectory(t=t, lla=lla_i, vel_n=lin(tr.vel_n), q_nb=interp_quat(tr.t, tr.q_nb, tc),
                      label=tr.label, partial=tr.partial, **kw)


#: truth gaps longer than this many median truth periods (and than TRUTH_GAP_MIN_S) are not
#: interpolated across: estimate epochs inside them are dropped
TRUTH_GAP_FACTOR = 5.0
TRUTH_GAP_MIN_S = 0.5


def in_truth_gap(t_truth: np.ndarray, t: np.ndarray) -> np.ndarray:
    """True where ``t`` falls strictly inside a gap of the truth (see TRUTH_GAP_FACTOR)."""
    if t_truth.size < 3:
        return np.zeros(t.shape, bool)
    d = np.diff(t_truth)
    thr = max(TRUTH_GAP_FACTOR * float(np.median(d)), TRUTH_GAP_MIN_S)
    i = np.clip(np.searchsorted(t_truth, t, side="right") - 1, 0, t_truth.size - 2)
    return (d[i] > thr) & (t > t_truth[i]) & (t < t_truth[i + 1])


def match_truth(est: Trajectory, truth: Trajectory) -> tuple[np.ndarray, Trajectory]:
    """Indices of the estimate epochs inside the truth's span (and not inside a gap of the
    truth), and the truth at those epochs."""
    keep = np.flatnonzero((est.t >= truth.t[0] - TIME_TOLERANCE_S)
                          & (est.t <= truth.t[-1] + TIME_TOLERANCE_S))
    keep = keep[~in_truth_gap(truth.t, est.t[keep])]
    if keep.size == 0:
        raise SlamnavError(
            f"estimate {est.label or ''} [{est.t[0]:.3f}, {est.t[-1]:.3f}] s does not overlap the "
            f"truth [{truth.t[0]:.3f}, {truth.t[-1]:.3f}] s (same clock and time_ref_s?)")
    return keep, interpolate_trajectory(truth, est.t[keep])


def pose_at(tr: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lla, q_nb) of ``tr`` at times ``t`` that may repeat (several detections per epoch)."""
    u, inv = np.unique(np.asarray(t, float), return_inverse=True)
    at = interpolate_trajectory(tr, u)
    return at.lla[inv], at.q_nb[inv]
