"""Keyframe solution -> Trajectory at the IMU rate (pure numpy).

Between keyframes the trajectory is filled by strapdown integration in ``n0`` (Earth rate,
Coriolis, per-interval normal gravity) from each keyframe's estimated state with its estimated
biases. Smoothed outputs (``causal=False``): the mismatch at the next keyframe is blended in
linearly over the interval, so the output passes through every keyframe state; sigmas are
interpolated linearly between covariance epochs, biases linearly between keyframes. Causal
outputs (``causal=True``, the online estimates): pure forward integration from the latest
keyframe estimate, no blending toward the next keyframe; sigmas and biases are held from the
latest covariance epoch / keyframe, so no sample uses data from after its own time. Covariances: gtsam's tangent ``[dtheta_b, dp_b]`` of Pose3 and
``dv_n0`` of the velocity become ``[dp_n, dv_n, dtheta_n]`` in local NED
(``R_est = Exp(dtheta_n) R_true``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import frames
from ..types import ImuSamples, Trajectory
from .keyframes import ImuSegments
from .tangent import TangentFrame

OUTPUT_NOTE = ("IMU rate: between keyframes, strapdown integration from each keyframe's "
               "estimate with its estimated biases, mismatch at the next keyframe blended "
               "linearly; sigmas interpolated linearly between covariance epochs, biases "
               "linearly between keyframes")
CAUSAL_NOTE = ("IMU rate, causal: between keyframes, forward strapdown integration from the "
               "latest keyframe estimate with its estimated biases (no blending toward the next "
               "keyframe); sigmas held from the latest covariance epoch, biases from the latest "
               "keyframe")


@dataclass(frozen=True, eq=False)
class KeyframeStates:
    """States at keyframes in n0 (body FRD): ``R`` (K,3,3) = R_n0b, ``p``, ``v`` (K,3),
    biases ``bg``, ``ba`` (K,3) body FRD; optional covariances at ``cov_idx`` keyframes:
    ``cov_xv`` (C,9,9) in gtsam order [dtheta_b, dp_b, dv_n0] and ``cov_b`` (C,6,6) [acc, gyro]."""

    t: np.ndarray
    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    bg: np.ndarray
    ba: np.ndarray
    cov_idx: np.ndarray | None = None
    cov_xv: np.ndarray | None = None
    cov_b: np.ndarray | None = None


def nav_covariance(frame: TangentFrame, R_n0b: np.ndarray, p_n0: np.ndarray,
                   cov_xv: np.ndarray) -> np.ndarray:
    """gtsam [dtheta_b, dp_b, dv_n0] (C,9,9) -> [dp_n, dv_n, dtheta_n] in local NED."""
    R_nn0 = np.swapaxes(frame.R_n0n(frame.to_lla(p_n0)), -1, -2)
    C = R_n0b.shape[0]
    J = np.zeros((C, 9, 9))
    RR = R_nn0 @ R_n0b
    J[:, 0:3, 3:6] = RR
    J[:, 3:6, 6:9] = R_nn0
    J[:, 6:9, 0:3] = RR
    return J @ cov_xv @ np.swapaxes(J, -1, -2)


def fill_imu_rate(frame: TangentFrame, s: KeyframeStates, seg: ImuSegments, imu: ImuSamples,
                  blend: bool = True):
    """(t, R_n0b, p, v) at every piece start plus the last keyframe (see module doc); without
    ``blend`` each interval is the forward integration from its first keyframe only."""
    K = s.t.size
    n_int = K - 1
    counts = np.diff(seg.start)
    L = int(counts.max()) if n_int else 0
    Om = frame.omega_ie_n0
    g = frame.gravity_n0(s.p[:-1])
    R = s.R[:-1].copy()
    p = s.p[:-1].copy()
    v = s.v[:-1].copy()
    P = seg.dt.size
    oR, op, ov = np.empty((P, 3, 3)), np.empty((P, 3)), np.empty((P, 3))
    for step in range(L):
        act = np.flatnonzero(counts > step)
        m = seg.start[act] + step
        oR[m], op[m], ov[m] = R[act], p[act], v[act]
        dt = seg.dt[m][:, None]
        w = imu.gyro[seg.sample[m]] - s.bg[act]
        f = imu.accel[seg.sample[m]] - s.ba[act]
        Ra = R[act]
        a = np.einsum("nij,nj->ni", Ra, f) + g[act] - 2.0 * np.cross(Om, v[act])
        p[act] = p[act] + v[act] * dt + 0.5 * a * dt * dt
        v[act] = v[act] + a * dt
        R[act] = frames.so3_exp(-Om * dt) @ Ra @ frames.so3_exp(w * dt)
    t = np.r_[seg.t0, s.t[-1]]
    if not blend:
        return t, np.concatenate([oR, s.R[-1:]]), np.vstack([op, s.p[-1:]]), np.vstack([ov, s.v[-1:]])
    # blend the end mismatch
    dp = s.p[1:] - p
    dv = s.v[1:] - v
    dth = frames.so3_log(s.R[1:] @ np.swapaxes(R, -1, -2))
    k = seg.interval
    tau = ((seg.t0 - s.t[k]) / (s.t[k + 1] - s.t[k]))[:, None]
    op = op + tau * dp[k]
    ov = ov + tau * dv[k]
    oR = frames.so3_exp(tau * dth[k]) @ oR
    return t, np.concatenate([oR, s.R[-1:]]), np.vstack([op, s.p[-1:]]), np.vstack([ov, s.v[-1:]])


def _hold(t: np.ndarray, t_src: np.ndarray, arr: np.ndarray) -> np.ndarray:
    """``arr`` rows of the latest ``t_src`` epoch at or before each ``t`` (the first before it)."""
    i = np.clip(np.searchsorted(t_src, t + 1e-9, side="right") - 1, 0, t_src.size - 1)
    return arr[i]


def _lerp(t: np.ndarray, t_src: np.ndarray, arr: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t, t_src, arr[:, i]) for i in range(arr.shape[1])], -1)


def to_trajectory(frame: TangentFrame, s: KeyframeStates, seg: ImuSegments | None,
                  imu: ImuSamples | None, label: str, causal: bool = False) -> Trajectory:
    """Trajectory in local NED/geodetic, at the IMU rate if ``seg``/``imu`` are given, else at
    the keyframes. ``causal``: ``s`` holds online estimates and every output sample must use
    only them up to its own time (no blending, held sigmas and biases; see module doc)."""
    if seg is not None and imu is not None and s.t.size > 1:
        t, R, p, v = fill_imu_rate(frame, s, seg, imu, blend=not causal)
    else:
        t, R, p, v = s.t, s.R, s.p, s.v
    lla = frame.to_lla(p)
    R_nn0 = np.swapaxes(frame.R_n0n(lla), -1, -2)
    R_nb = R_nn0 @ R
    v_n = np.einsum("nij,nj->ni", R_nn0, v)
    fill = _hold if causal else _lerp
    kw = dict(gyro_bias=fill(t, s.t, s.bg), accel_bias=fill(t, s.t, s.ba))
    if s.cov_idx is not None and s.cov_idx.size:
        ci = s.cov_idx
        nav = nav_covariance(frame, s.R[ci], s.p[ci], s.cov_xv)
        ct = s.t[ci]
        R_nb_c = np.swapaxes(frame.R_n0n(frame.to_lla(s.p[ci])), -1, -2) @ s.R[ci]
        sd = np.sqrt(np.maximum(np.diagonal(nav, axis1=-2, axis2=-1), 0.0))
        att = frames.euler_sigma(frames.dcm_to_euler(R_nb_c), nav[:, 6:9, 6:9])
        sb = np.sqrt(np.maximum(np.diagonal(s.cov_b, axis1=-2, axis2=-1), 0.0))
        kw.update(pos_sigma_n=fill(t, ct, sd[:, 0:3]), vel_sigma_n=fill(t, ct, sd[:, 3:6]),
                  att_sigma=fill(t, ct, att), accel_bias_sigma=fill(t, ct, sb[:, 0:3]),
                  gyro_bias_sigma=fill(t, ct, sb[:, 3:6]),
                  cov_t=ct, nav_cov=nav)
    return Trajectory(t=t, lla=lla, vel_n=v_n, q_nb=frames.dcm_to_quat(R_nb), label=label, **kw)
