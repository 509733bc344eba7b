"""Consider-noise (Schmidt-style pseudo-noise) for the instrument errors the filter does not
estimate.

The simulator and real IMUs carry more error terms than any state layout estimates: gyro
non-orthogonality ``M_g w``, the full g-dependent drift ``G_g f / g0`` (mass unbalance),
anisoelastic drift ``A_g (f_y f_z, f_z f_x, f_x f_y) / g0^2``, the accelerometer misalignments
the paper does not list, and the scale factors of layouts without them. Each is a random
constant ``c`` (1-sigma ``sigma``) times a known signal ``s(t)`` (a rate, the load, a product of
specific-force components). Instead of augmenting the state (Schmidt's consider states), the
time update adds white noise whose density reproduces the variance such a term injects over
a window of length ``tau``: with the signal's mean ``s_tau`` over that window, ``c s`` adds
``sigma^2 s_tau^2 tau^2`` in ``tau``, white noise of density ``q`` adds ``q tau``, hence
``q = sigma^2 tau s_tau^2``. ``s_tau`` is the signal low-passed with time constant ``tau``
(in the propagation kernel): a short roll in and out of a turn (rate high, swept angle small)
then counts by the angle it sweeps, not by the squared rate, while a sustained turn or pull-up
counts fully.

Signals are in body FRD. The load ``df = f - (0, 0, -g0)`` is the specific force beyond level
flight: the constant level-flight part of every ``f``-proportional term is a bias, and the
bias states absorb it. The magnitudes are the EKF's :class:`~slamnav.imu_belief.ImuBelief`
(:func:`slamnav.imu_belief.ekf_belief`: the IMU's noise specification with the ``[ekf]``
overrides), never the drawn truth:

- gyro misalignment: ``ekf.gyro_misalign_sigma_mrad`` (default the noise spec's
  ``gyro_misalign_sigma``; when unknown 3 x the gyro scale-factor sigma, at most 0.5 mrad), all
  six off-diagonal terms;
- g-dependent drift: ``ekf.gyro_gdep_sigma_dph_per_g`` (default the gyro bias's total sigma,
  turn-on and in-run, per g), the
  nine terms except those a ``gyro_gdep*`` block estimates;
- anisoelastic drift: ``ekf.gyro_aniso_sigma_dph_per_g2`` (default a tenth of the g-dependent
  sigma, per g^2);
- accelerometer misalignment: ``ekf.accel_misalign_sigma_mrad`` (default the noise spec's
  ``accel_misalign_sigma``, else 1 mrad; the prior of the estimated ones) for the
  off-diagonal terms the ``accel_misalign`` block does not hold;
- scale factors of the axes a layout does not estimate: the noise spec's scale sigmas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import G0_STD
from ..config.ekf import CONSIDER_KINDS, EkfConfig, parse_consider_states
from ..imu_belief import ImuBelief


#: accelerometer misalignments held by the accel_misalign block (paper's delta_yx, delta_yz,
#: delta_zx): in FRD they are the entries (row, column) of M_a
_ACCEL_MIS_ESTIMATED = ((2, 0), (2, 1), (1, 0))


@dataclass(frozen=True, eq=False)
class ConsiderNoise:
    """Coefficients of the consider-noise densities (see the module docstring)."""

    c_w: np.ndarray  #: (3, 3) variance of gyro axis i's error per unit rate j (rad^2 / rad^2)
    c_gf: np.ndarray  #: (3, 3) per unit load j, (rad/s)^2 / (m/s^2)^2
    c_ae: np.ndarray  #: (3,) per unit product of the other two f components, (rad/s)^2 / (m/s^2)^4
    c_af: np.ndarray  #: (3, 3) accelerometer axis i per unit load j (unitless^2)
    tau: float  #: leak (memory) of the swept-signal integrals, s

    @staticmethod
    def off(tau: float = 12.0) -> "ConsiderNoise":
        z = np.zeros((3, 3))
        return ConsiderNoise(z, z.copy(), np.zeros(3), z.copy(), float(tau))


def build_consider_states(cfg: EkfConfig, belief: ImuBelief, par_index):
    """Schmidt consider *states* of ``cfg.consider_states``: random constants carried in the
    covariance (never estimated, never fed back). Returns ``(code, sigma0)``: ``code[s] =
    9 type + 3 a + j`` (types of :data:`CONSIDER_KINDS`: the error on sensor axis ``a`` per
    unit of signal component ``j``, body FRD) and the prior 1-sigma of each, from what the
    filter is told (the same magnitudes as the consider-noise)."""
    est = set(int(i) for i in par_index)
    s_mis, s_gd, s_am = belief.gyro_misalign_sigma, belief.gyro_gdep_sigma, belief.accel_misalign_sigma
    code, sig = [], []
    for nm in parse_consider_states(cfg.consider_states):
        typ = CONSIDER_KINDS[nm]
        for a in range(3):
            for j in range(3):
                if typ == 0 and a != j and s_mis > 0:
                    code.append(9 * typ + 3 * a + j)
                    sig.append(s_mis)
                elif typ == 1 and not (a == j and 15 + a in est) and s_gd > 0:
                    code.append(9 * typ + 3 * a + j)
                    sig.append(s_gd)  # rad/s per g (signal df / g0)
                elif (typ == 2 and a != j and s_am > 0
                      and not ((a, j) in _ACCEL_MIS_ESTIMATED and {12, 13, 14} <= est)):
                    code.append(9 * typ + 3 * a + j)
                    sig.append(s_am)
    return np.array(code, dtype=np.int64), np.array(sig, dtype=float)


def build_consider(cfg: EkfConfig, belief: ImuBelief, par_index) -> ConsiderNoise:
    """The consider-noise for the instrument parameters not in ``par_index`` (indices into the
    18 parameters of :mod:`slamnav.ins._kernels`) and not carried as consider states
    (``cfg.consider_states``)."""
    est = set(int(i) for i in par_index)
    kinds = set(parse_consider_states(cfg.consider_states))
    tau = float(cfg.consider_window_s)
    sg, sa = belief.gyro_scale_sigma, belief.accel_scale_sigma
    s_mis, s_gd, s_am = belief.gyro_misalign_sigma, belief.gyro_gdep_sigma, belief.accel_misalign_sigma
    s_ae = belief.gyro_aniso_sigma
    c_w = np.full((3, 3), s_mis ** 2)
    if "gyro_misalign" in kinds:  # the diagonal (scale factors) stays consider-noise
        c_w[~np.eye(3, dtype=bool)] = 0.0
    c_gf = np.full((3, 3), (s_gd / G0_STD) ** 2 if cfg.consider_gyro_gdep else 0.0)
    c_af = np.full((3, 3), s_am ** 2 if cfg.consider_accel_misalign else 0.0)
    if "gyro_gdep" in kinds:
        c_gf[:] = 0.0
    if "accel_misalign" in kinds:  # the diagonal (scale factors) stays consider-noise
        c_af[~np.eye(3, dtype=bool)] = 0.0
    c_ae = np.full(3, (s_ae / G0_STD ** 2) ** 2)
    for i in range(3):
        c_w[i, i] = 0.0 if (3 + i in est or not cfg.consider_scale) else sg ** 2
        c_af[i, i] = 0.0 if (9 + i in est or not cfg.consider_scale) else sa ** 2
        if 15 + i in est:
            c_gf[i, i] = 0.0
    if {12, 13, 14} <= est:
        for i, j in _ACCEL_MIS_ESTIMATED:
            c_af[i, j] = 0.0
    return ConsiderNoise(c_w, c_gf, c_ae, c_af, tau)
