"""Non-holonomic constraint of a car as graph factors: no lateral and no vertical velocity.

The same constraint as the EKF's (slamnav/ekf/nhc.py): in the vehicle frame (x forward, y right,
z down) a car's velocity is ``(v, 0, 0)``; the IMU sits in it with the mounting rotation
``R_vb`` (manifest ``[vehicle] mounting_rpy_deg``). With the keyframe's attitude ``R`` (body ->
the tangent frame n0) and velocity ``v`` (n0):

    e = S R_vb R^T v        (S picks the lateral and vertical rows)

For gtsam's Pose3 retraction ``R -> R Exp(w)`` (translation in the body frame, which ``e`` does
not depend on): ``de/dw = S R_vb [R^T v]x``, ``de/dv = S R_vb R^T``. A ``CustomFactor`` (one
Python callback per factor and linearisation), at most one every ``graph.nhc_interval_s``; its
1-sigma ``graph.nhc_sigma_mps`` covers skid and the lever arm to the axle, which is not modelled.
"""

from __future__ import annotations

import gtsam
import numpy as np

from ..frames import skew
from .keys import V, X

_S = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def nhc_error(R_nb: np.ndarray, v_n: np.ndarray, R_vb: np.ndarray):
    """``(e (2,), de/dw (2, 3), de/dv (2, 3))`` of the constraint (see the module doc)."""
    v_b = R_nb.T @ v_n
    A = _S @ R_vb
    return A @ v_b, A @ skew(v_b), A @ R_nb.T


def nhc_factor(k: int, R_vb: np.ndarray, sigma_mps: float) -> gtsam.CustomFactor:
    R_vb = np.asarray(R_vb, float)

    def error(this, values, H):
        pose = values.atPose3(this.keys()[0])
        e, J_w, J_v = nhc_error(pose.rotation().matrix(), values.atVector(this.keys()[1]), R_vb)
        if H is not None:
            H[0] = np.hstack([J_w, np.zeros((2, 3))])
            H[1] = J_v
        return e

    return gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(2, sigma_mps), [X(k), V(k)], error)


def nhc_factors(kf_t: np.ndarray, R_vb: np.ndarray, sigma_mps: float, interval_s: float):
    """``{k: [factor]}``: one factor at the first keyframe and then at most one every
    ``interval_s``."""
    out, last = {}, -np.inf
    for k, t in enumerate(np.asarray(kf_t, float)):
        if t - last >= interval_s - 1e-9:
            out[k] = [nhc_factor(k, R_vb, sigma_mps)]
            last = t
    return out
