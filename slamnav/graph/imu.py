"""IMU preintegration on the rotating Earth: one ``PreintegrationCombinedParams`` per keyframe
interval, with the normal gravity at the interval's start position expressed in the tangent frame
``n0`` and the Earth rate (constant in ``n0``) as the Coriolis rate.

GTSAM's navigation frame is ``n0`` (NED at the origin, see :mod:`slamnav.graph.tangent`) and its
body frame is the IMU's FRD body frame, so samples go in unchanged (rad/s, m/s^2). The bias model is
CombinedImuFactor's random walk, driven by the densities of the graph's
:class:`~slamnav.imu_belief.ImuBelief` (:func:`slamnav.imu_belief.graph_belief`; a Gauss-Markov bias is approximated by the random walk with the same driving density; the
start-up prior bounds the bias at its 1-sigma).
"""

from __future__ import annotations

import gtsam
import numpy as np

from ..imu_belief import ImuBelief


def make_params(noise: ImuBelief, g_n0: np.ndarray, omega_ie_n0: np.ndarray,
                integration_sigma: float, extra_gyro_bias_var: np.ndarray | None = None,
                extra_accel_bias_var: np.ndarray | None = None, extra_gyro_white_var: float = 0.0,
                extra_accel_white_var: float = 0.0) -> gtsam.PreintegrationCombinedParams:
    """Preintegration parameters for one interval. ``g_n0``: gravity vector (m/s^2, in n0,
    pointing down); ``omega_ie_n0``: Earth rate in n0 (rad/s). Densities are continuous-time.
    ``extra_*_bias_var``: per-axis variance densities added to the bias random walk's
    ((rad/s)^2/s, (m/s^2)^2/s; body FRD), e.g. :func:`unmodelled_bias_var`.
    ``extra_*_white_var``: white-noise variance densities added on every axis ((rad/s)^2 s,
    (m/s^2)^2 s), e.g. over the saturated samples of an interval (:func:`saturation_white_var`)."""
    p = gtsam.PreintegrationCombinedParams(np.asarray(g_n0, float))
    eye = np.eye(3)
    p.setGyroscopeCovariance((max(noise.gyro_arw, 1e-9) ** 2 + extra_gyro_white_var) * eye)
    p.setAccelerometerCovariance((max(noise.accel_vrw, 1e-9) ** 2 + extra_accel_white_var) * eye)
    p.setIntegrationCovariance(integration_sigma ** 2 * eye)
    g_var = np.full(3, max(noise.gyro_bias_rw, 1e-12) ** 2)
    a_var = np.full(3, max(noise.accel_bias_rw, 1e-12) ** 2)
    if extra_gyro_bias_var is not None:
        g_var = g_var + np.asarray(extra_gyro_bias_var, float)
    if extra_accel_bias_var is not None:
        a_var = a_var + np.asarray(extra_accel_bias_var, float)
    p.setBiasOmegaCovariance(np.diag(g_var))
    p.setBiasAccCovariance(np.diag(a_var))
    p.setOmegaCoriolis(np.asarray(omega_ie_n0, float))
    return p


def preintegrate(params: gtsam.PreintegrationCombinedParams, bias: gtsam.imuBias.ConstantBias,
                 accel: np.ndarray, gyro: np.ndarray, dt: np.ndarray
                 ) -> gtsam.PreintegratedCombinedMeasurements:
    """Integrate pieces of constant input (``accel`` (n,3) m/s^2, ``gyro`` (n,3) rad/s, FRD,
    durations ``dt`` (n,) s) about the bias estimate ``bias``."""
    pim = gtsam.PreintegratedCombinedMeasurements(params, bias)
    for a, w, d in zip(accel, gyro, dt):
        if d > 0:
            pim.integrateMeasurement(a, w, float(d))
    return pim


def preintegrate_const_bias(params: gtsam.PreintegrationCombinedParams,
                            bias: gtsam.imuBias.ConstantBias, accel: np.ndarray, gyro: np.ndarray,
                            dt: np.ndarray) -> gtsam.PreintegratedImuMeasurements:
    """As :func:`preintegrate` for an ``ImuFactor`` (bias constant over the interval, no random
    walk inside the factor: the graph models the bias's evolution with its own factors)."""
    pim = gtsam.PreintegratedImuMeasurements(params, bias)
    for a, w, d in zip(accel, gyro, dt):
        if d > 0:
            pim.integrateMeasurement(a, w, float(d))
    return pim


def imu_factor_const_bias(k_from: int, k_to: int, pim) -> gtsam.ImuFactor:
    from .keys import B, V, X
    return gtsam.ImuFactor(X(k_from), V(k_from), X(k_to), V(k_to), B(k_from), pim)


def imu_factor(k_from: int, k_to: int, pim) -> gtsam.CombinedImuFactor:
    from .keys import B, V, X
    return gtsam.CombinedImuFactor(X(k_from), V(k_from), X(k_to), V(k_to), B(k_from), B(k_to), pim)


def bias_to_gtsam(gyro_bias_b, accel_bias_b) -> gtsam.imuBias.ConstantBias:
    """gtsam's ConstantBias takes (accelerometer, gyroscope)."""
    return gtsam.imuBias.ConstantBias(np.asarray(accel_bias_b, float), np.asarray(gyro_bias_b, float))


def swept_variance(u: np.ndarray, deadband: np.ndarray | None = None) -> np.ndarray:
    """Variance weights of ``c * du`` for a random constant ``c`` of unit variance, per step and
    axis, for a signal ``u`` (K, n) sampled at K steps: ``w[k]`` for the change from step k-1 to
    k. A change that continues the current monotone run ``A`` (same sign) adds
    ``(A + d)^2 - A^2``, one that reverses it starts a new run and adds ``d^2``; so the weights
    of any monotone run sum to (its total change)^2, the variance of ``c`` times that change,
    however finely it is sampled (a sum of ``d^2`` would count a ramp in n steps as 1/n of it).
    ``w[0] = 0``. ``deadband`` (K-1,) shrinks each change toward zero by that much first (soft
    threshold: changes within the measurement noise of ``u`` count as none)."""
    u = np.asarray(u, float)
    d = np.diff(u, axis=0)
    if deadband is not None:
        db = np.asarray(deadband, float)[:, None]
        d = np.sign(d) * np.maximum(np.abs(d) - db, 0.0)
    w = np.zeros_like(u)
    run = np.zeros(u.shape[1])
    for k in range(d.shape[0]):
        same = np.sign(d[k]) == np.sign(run)
        run = np.where(same, run + d[k], d[k])
        w[k + 1] = np.where(same, run**2 - (run - d[k]) ** 2, d[k] ** 2)
    return w


def unmodelled_bias_var(mean_input: np.ndarray, scale_sigma: float, misalign_sigma: float,
                        deadband: np.ndarray | None = None) -> np.ndarray:
    """Variance (K, 3) of the change of the effective bias ``b + (S + M) u`` that unmodelled
    scale factors ``S`` (diagonal, 1-sigma ``scale_sigma``) and misalignments ``M`` (off-diagonal,
    1-sigma ``misalign_sigma``, rad) of an instrument cause when its input ``u`` changes:
    ``mean_input`` (K, 3) is the input (rad/s or m/s^2, body FRD) averaged over each keyframe
    interval; row k is for the change from interval k-1 to k (row 0 zero). Axis i:
    ``s^2 w_i + m^2 sum_{j != i} w_j`` with the run-aware weights of :func:`swept_variance`
    (``deadband`` passed on)."""
    w = swept_variance(mean_input, deadband)
    return scale_sigma**2 * w + misalign_sigma**2 * (w.sum(axis=1, keepdims=True) - w)


def saturation_white_var(dt: np.ndarray, mask: np.ndarray, rail: float) -> float:
    """White-noise variance density ((unit)^2 s) that gives one keyframe interval of pieces
    ``dt`` the integrated error variance of its saturated pieces ``mask``
    (:func:`slamnav.ins.saturation.velocity_sigma` squared): ``q T = sigma^2``."""
    from ..ins.saturation import velocity_sigma
    T = float(np.sum(dt))
    return velocity_sigma(dt, mask, rail) ** 2 / T if T > 0 and mask.any() else 0.0
