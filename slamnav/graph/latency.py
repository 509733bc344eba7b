"""A constant GNSS latency as one graph variable (opt-in ``graph.estimate_gnss_latency``,
batch only).

A fix stamped ``t_k`` that is ``tau`` seconds late measured the antenna at ``t_k - tau``. To
first order in ``tau`` (0.2 s x the change of velocity over 0.2 s is centimetres on a car or a
UAV):

    position:  z_p = p_k + R_k l_b - v_k tau         (keys X(k), V(k), D)
    velocity:  z_v = v_k - a_k tau                   (keys V(k), D)

``a_k`` is the navigation-frame acceleration at k, from the interval's mean specific force at
the initial attitude plus gravity (a constant of the factor, like the lever-arm velocity term).
``D`` is a 1-vector with a loose zero-mean prior (``LATENCY_PRIOR_S``). Python CustomFactors:
the one model here that gtsam has no C++ factor for; opt-in, so the default graph keeps its
C++ factors. Jacobians checked against central differences in the tests."""

from __future__ import annotations

import gtsam
import numpy as np

from .gnss_gate import skew
from .keys import V, X

D = gtsam.symbol("d", 0)  #: the latency variable (s), a 1-vector
LATENCY_PRIOR_S = 1.0


def latency_prior() -> gtsam.NonlinearFactor:
    return gtsam.PriorFactorVector(D, np.zeros(1), gtsam.noiseModel.Isotropic.Sigma(1, LATENCY_PRIOR_S))


def latency_position_factor(k: int, p_ant_n0: np.ndarray, model, lever_arm_b: np.ndarray
                            ) -> gtsam.CustomFactor:
    z = np.asarray(p_ant_n0, float)
    arm = np.asarray(lever_arm_b, float)

    def error(this, values, H):
        pose = values.atPose3(X(k))
        v = values.atVector(V(k))
        tau = float(values.atVector(D)[0])
        R = pose.rotation().matrix()
        if H is not None:
            H[0] = np.hstack([-R @ skew(arm), R])
            H[1] = -tau * np.eye(3)
            H[2] = -v.reshape(3, 1)
        return pose.translation() + R @ arm - v * tau - z

    return gtsam.CustomFactor(model, [X(k), V(k), D], error)


def latency_velocity_factor(k: int, v_n0: np.ndarray, model, a_n0: np.ndarray) -> gtsam.CustomFactor:
    z = np.asarray(v_n0, float)
    a = np.asarray(a_n0, float)

    def error(this, values, H):
        v = values.atVector(V(k))
        tau = float(values.atVector(D)[0])
        if H is not None:
            H[0] = np.eye(3)
            H[1] = -a.reshape(3, 1)
        return v - a * tau - z

    return gtsam.CustomFactor(model, [V(k), D], error)


def latency_estimate(values: gtsam.Values, marginals=None) -> tuple[float, float]:
    """(tau, 1-sigma) in seconds; sigma NaN without marginals."""
    tau = float(values.atVector(D)[0])
    if marginals is None:
        return tau, float("nan")
    try:
        return tau, float(np.sqrt(marginals.marginalCovariance(D)[0, 0]))
    except RuntimeError:
        return tau, float("nan")


#: an estimated latency is reported as a warning beyond this (s) and 3 sigma
WARN_LATENCY_S = 0.02


def latency_warning(tau: float, sigma: float) -> str | None:
    """One line for run.json when the estimated latency is significant, else None."""
    if not (abs(tau) > WARN_LATENCY_S and (not np.isfinite(sigma) or abs(tau) > 3.0 * sigma)):
        return None
    return (f"GNSS latency: the fixes are {tau:+.3f} s (1-sigma {sigma:.3f} s) late against the "
            f"IMU; compensate with [gnss] time_offset_s = {-tau:.3f}")
