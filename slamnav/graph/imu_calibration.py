"""Opt-in estimation of the IMU's scale factors and misalignments in the graph
(``graph.estimate_imu_scale_misalignment``), with C++ factors only.

Model (body FRD): an instrument with scale factors ``S`` (diagonal) and misalignments ``M``
(off-diagonal) reads ``u + (S + M) u + b``, so over keyframe interval k the preintegration sees the
effective bias ``B(k) = C(k) + K u_k`` with ``u_k`` the interval's mean input (rate, specific
force), ``C(k)`` the slowly varying bias (the spec's random walk) and ``K`` one constant matrix
pair ``(K_g, K_a) = (S_g + M_g, S_a + M_a)``, stacked row-major into the 18-vector
``kappa = [K_g (9), K_a (9)]``. ``B(k)`` is the bias key of an ``ImuFactor`` (the bias is constant
over the interval). The slow bias is not a variable of its own: it is eliminated by
differencing, ``B(k) - B(k-1) - (U_k kappa - U_{k-1} kappa) = C(k) - C(k-1)``, the random walk's
step between the two intervals' midpoints (where their mean inputs belong; the steps add up to
the whole run's random walk), and ``B(0) - U_0 kappa = C(0)`` carries the start-up bias prior.
Both relations are linear in ``(B, kappa)`` (ConstantBias is a vector space), so a
``LinearContainerFactor`` around zero carries each exactly. ``kappa`` has a zero-mean prior with
the spec's scale sigmas on the diagonal entries and the misalignment sigma off it. Per keyframe
that is the default model's 15 variables (an ``ImuFactor`` and one linear factor in place of the
``CombinedImuFactor``), not 21 with a separate slow bias ``C(k)`` and its two factors (the
former form, docs/graph.md).

``kappa`` is one variable per :data:`SEGMENT_S` of flight, ``kappa_j`` chained by
``BetweenFactorVector`` steps of a random walk that reaches the prior sigma only after
:data:`DRIFT_TIME_S` (constant for any flight): the same estimate as a single variable, but each
variable only touches its segment's keyframes, so an iSAM2 update does not re-eliminate every
keyframe's factor (a single shared variable made the online loop of an 1800 s flight 14x
slower).
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from ..imu_belief import ImuBelief
from .keys import B

KAPPA_DIM = 18
SEGMENT_S = 10.0  #: s of flight per scale/misalignment variable
DRIFT_TIME_S = 360000.0  #: the chain's random walk reaches the prior 1-sigma after this


def KAPPA(j: int = 0) -> int:
    """Key of the scale/misalignment vector of segment ``j``."""
    return gtsam.symbol("k", j)


def input_matrix(accel_mean: np.ndarray, gyro_mean: np.ndarray) -> np.ndarray:
    """(6, 18) ``U`` with ``[K_a f, K_g w] = U kappa`` (gtsam's bias order: accel rows first)."""
    U = np.zeros((6, KAPPA_DIM))
    U[0:3, 9:18] = np.kron(np.eye(3), np.asarray(accel_mean, float)[None, :])
    U[3:6, 0:9] = np.kron(np.eye(3), np.asarray(gyro_mean, float)[None, :])
    return U


def kappa_sigmas(gyro_scale: float, gyro_misalign: float, accel_scale: float,
                 accel_misalign: float) -> np.ndarray:
    """Prior 1-sigmas of ``kappa`` (unitless; misalignments in rad)."""
    diag = np.eye(3, dtype=bool).ravel()
    g = np.where(diag, gyro_scale, gyro_misalign)
    a = np.where(diag, accel_scale, accel_misalign)
    return np.maximum(np.r_[g, a], 1e-9)


def bias_step_sigmas(noise: ImuBelief, dt: float) -> np.ndarray:
    """1-sigmas (accel, gyro) of the spec's bias random walk over ``dt`` seconds."""
    return np.r_[np.full(3, max(noise.accel_bias_rw, 1e-12) * math.sqrt(dt)),
                 np.full(3, max(noise.gyro_bias_rw, 1e-12) * math.sqrt(dt))]


def _linear_factor(blocks: list, sigmas: np.ndarray, lin: gtsam.Values) -> gtsam.LinearContainerFactor:
    """``sum_i A_i x_i = 0`` (1-sigmas ``sigmas``) around the zero point ``lin``
    (:func:`zero_point`); ``blocks``: ``(key, A_i)``."""
    terms: list = []
    for key, A in blocks:
        terms += [key, np.asarray(A, float)]
    jf = gtsam.JacobianFactor(*terms, np.zeros(len(sigmas)),
                              gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, float)))
    return gtsam.LinearContainerFactor(jf, lin)


def zero_point(n_keyframes: int, n_segments: int) -> gtsam.Values:
    """The linearisation point (zero) of every bias ``B(k)`` and vector ``kappa_j``, built once
    and shared by the linear factors (a LinearContainerFactor copies only its own keys from it)."""
    v = gtsam.Values()
    for k in range(n_keyframes):
        v.insert(B(k), gtsam.imuBias.ConstantBias())
    for j in range(n_segments):
        v.insert(KAPPA(j), np.zeros(KAPPA_DIM))
    return v


def start_bias_prior(U0: np.ndarray, sigmas: np.ndarray, lin: gtsam.Values) -> gtsam.LinearContainerFactor:
    """``B(0) - U_0 kappa_0 = C(0)`` with the start-up bias 1-sigmas ``sigmas`` (accel, gyro)."""
    return _linear_factor([(B(0), np.eye(6)), (KAPPA(0), -np.asarray(U0, float))], sigmas, lin)


def bias_step_factor(k: int, U_prev: np.ndarray, U_k: np.ndarray, j: int, sigmas: np.ndarray,
                     lin: gtsam.Values) -> gtsam.LinearContainerFactor:
    """``B(k) - B(k-1) - (U_k - U_{k-1}) kappa_j = C(k) - C(k-1)``, the slow bias's random-walk
    step with 1-sigmas ``sigmas`` (6, accel then gyro). ``j``: the segment of keyframe k-1 (at a
    segment boundary both intervals use the earlier vector: gtsam's Python ``JacobianFactor``
    takes at most three keys; the chain's step over a segment, 0.5 % of the prior sigma, then
    enters the effective bias once per boundary, as the chain lets the vector drift anyway)."""
    return _linear_factor([(B(k - 1), -np.eye(6)), (B(k), np.eye(6)),
                           (KAPPA(j), np.asarray(U_prev, float) - np.asarray(U_k, float))], sigmas, lin)


def kappa_prior(sigmas: np.ndarray) -> gtsam.PriorFactorVector:
    return gtsam.PriorFactorVector(KAPPA(0), np.zeros(KAPPA_DIM),
                                   gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, float)))


def kappa_between(j: int, prior_sigmas: np.ndarray, dt: float) -> gtsam.BetweenFactorVector:
    """Random-walk step ``kappa_{j-1} -> kappa_j`` over ``dt`` s (see :data:`DRIFT_TIME_S`)."""
    sig = np.asarray(prior_sigmas, float) * math.sqrt(dt / DRIFT_TIME_S)
    return gtsam.BetweenFactorVector(KAPPA(j - 1), KAPPA(j), np.zeros(KAPPA_DIM),
                                     gtsam.noiseModel.Diagonal.Sigmas(sig))


def kappa_to_matrices(kappa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(K_g, K_a)`` (3x3 each) from the 18-vector."""
    k = np.asarray(kappa, float)
    return k[:9].reshape(3, 3), k[9:].reshape(3, 3)
