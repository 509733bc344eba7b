"""Factor and noise builders (all C++ factors; no Python CustomFactor -- the opt-in GNSS
latency of :mod:`.latency` is the one exception).

Frames: poses are body FRD -> n0, velocities in n0 (see :mod:`slamnav.graph.tangent`). GTSAM's
Pose3 tangent is ``[dtheta_b, dp_b]`` (rotation first, both in the body frame), so nav-frame
covariances are rotated into the body frame with ``R_nb``.
"""

from __future__ import annotations

import gtsam
import numpy as np

from ..ins.lever_arm import antenna_velocity_offset_n
from .keys import B, V, X


def m_estimator(kernel: str, k: float):
    """gtsam's Huber/Cauchy m-estimator with parameter ``k`` (in sigmas), None for "none"; one
    object may be shared by many noise models."""
    if kernel == "none":
        return None
    if kernel == "huber":
        return gtsam.noiseModel.mEstimator.Huber.Create(k)
    if kernel == "cauchy":
        return gtsam.noiseModel.mEstimator.Cauchy.Create(k)
    raise ValueError(f"unknown robust kernel {kernel!r}")


def with_estimator(model: gtsam.noiseModel.Base, est) -> gtsam.noiseModel.Base:
    """``model`` wrapped in the m-estimator ``est`` (:func:`m_estimator`; None keeps it)."""
    return model if est is None else gtsam.noiseModel.Robust.Create(est, model)


def robust(model: gtsam.noiseModel.Base, kernel: str, k: float) -> gtsam.noiseModel.Base:
    """Wrap ``model`` in a Huber/Cauchy kernel with parameter ``k`` (in sigmas); "none" keeps it."""
    return with_estimator(model, m_estimator(kernel, k))


def kernel_weight(kernel: str, k: float, d: np.ndarray) -> np.ndarray:
    """IRLS weight of a robust kernel at Mahalanobis distance ``d`` (what gtsam applies)."""
    d = np.abs(np.asarray(d, float))
    if kernel == "none":
        return np.ones_like(d)
    if kernel == "huber":
        return np.where(d <= k, 1.0, k / np.maximum(d, 1e-300))
    if kernel == "cauchy":
        return 1.0 / (1.0 + (d / k) ** 2)
    raise ValueError(f"unknown robust kernel {kernel!r}")


def gaussian(cov: np.ndarray) -> gtsam.noiseModel.Base:
    return gtsam.noiseModel.Gaussian.Covariance(np.asarray(cov, float))


def gnss_position_factor(k: int, p_ant_n0: np.ndarray, cov_n0: np.ndarray, lever_arm_b: np.ndarray,
                         kernel: str, kernel_k: float) -> gtsam.NonlinearFactor:
    """Antenna position ``p_ant_n0 = p_n0 + R_n0b @ lever_arm_b`` (GPSFactorArm)."""
    model = robust(gaussian(cov_n0), kernel, kernel_k)
    return gtsam.GPSFactorArm(X(k), np.asarray(p_ant_n0, float), np.asarray(lever_arm_b, float), model)


#: velocity of the antenna relative to the body origin, in n0: ``R_n0b (omega_nb_b x l_b)``
lever_arm_velocity_n0 = antenna_velocity_offset_n


def gnss_velocity_factor(k: int, v_ant_n0: np.ndarray, cov_n0: np.ndarray, v_arm_n0: np.ndarray,
                         kernel: str, kernel_k: float) -> gtsam.NonlinearFactor:
    """Body-origin velocity prior ``v_n0 = v_ant_n0 - v_arm_n0`` (PriorFactorVector on the V key);
    the lever-arm term ``v_arm_n0`` is evaluated at the initial attitude and the measured rate."""
    model = robust(gaussian(cov_n0), kernel, kernel_k)
    return gtsam.PriorFactorVector(V(k), np.asarray(v_ant_n0, float) - np.asarray(v_arm_n0, float), model)


def pose_prior_factor(k: int, pose: gtsam.Pose3, att_cov_n: np.ndarray, pos_cov_n: np.ndarray
                      ) -> gtsam.NonlinearFactor:
    """Prior on a pose with attitude covariance ``att_cov_n`` (of dtheta_n, rad^2) and position
    covariance ``pos_cov_n`` (m^2), both in the navigation frame; rotated into gtsam's body-frame
    tangent ``[dtheta_b, dp_b]``."""
    R = pose.rotation().matrix()
    cov = np.zeros((6, 6))
    cov[:3, :3] = R.T @ att_cov_n @ R
    cov[3:, 3:] = R.T @ pos_cov_n @ R
    return gtsam.PriorFactorPose3(X(k), pose, gaussian(cov))


def velocity_prior_factor(k: int, v_n0: np.ndarray, cov: np.ndarray) -> gtsam.NonlinearFactor:
    return gtsam.PriorFactorVector(V(k), np.asarray(v_n0, float), gaussian(cov))


def bias_prior_factor(k: int, bias: gtsam.imuBias.ConstantBias, accel_sigma: float,
                      gyro_sigma: float) -> gtsam.NonlinearFactor:
    """Bias prior (gtsam order: accelerometer then gyroscope)."""
    sig = np.r_[np.full(3, max(accel_sigma, 1e-9)), np.full(3, max(gyro_sigma, 1e-12))]
    return gtsam.PriorFactorConstantBias(B(k), bias, gtsam.noiseModel.Diagonal.Sigmas(sig))


def mahalanobis(residual: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """sqrt(r^T C^-1 r) for stacked residuals (N, d) and covariances (N, d, d)."""
    r = np.asarray(residual, float)
    sol = np.linalg.solve(np.asarray(cov, float), r[..., None])[..., 0]
    return np.sqrt(np.maximum(np.sum(r * sol, axis=-1), 0.0))
