"""What an estimator believes about its IMU: one :class:`ImuBelief` (SI units), resolved once per
run from the log's noise spec (:class:`~slamnav.types.ImuNoiseSpec`: a manifest's ``[imu.noise]``
through :func:`slamnav.imu_presets.noise_from_spec`, or the simulator's belief
:func:`slamnav.sim.imu_errors.belief`) and the estimator's configured overrides: ``[ekf]`` by
:func:`ekf_belief`, ``[graph]`` by :func:`graph_belief`. The EKF's state layout and consider-noise
(``slamnav/ekf/states.py``, ``consider.py``) and the graph's problem and preintegration
(``slamnav/graph/problem.py``, ``imu.py``) read nothing else about the IMU's errors. The rules
where the spec is silent (misalignments, g-dependent drift) are written here once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config.ekf import EkfConfig
from .config.graph import GraphConfig
from .types import ImuNoiseSpec
from .units import DPH_TO_RPS, MG_TO_MPS2, MRAD_TO_RAD, PPM_TO_RATIO

#: a misalignment derived from the scale-factor sigma is this many times it ...
MISALIGN_PER_SCALE = 3.0
#: ... and at most this much, rad (0.5 mrad)
MAX_DERIVED_MISALIGN_RAD = 0.5e-3
#: the EKF's accelerometer misalignment 1-sigma when neither the config nor the spec gives one, rad
DEFAULT_ACCEL_MISALIGN_RAD = 1.0e-3
#: the anisoelastic gyro drift (per g^2) is this fraction of the g-dependent one (per g) by default
ANISO_PER_GDEP = 0.1


@dataclass(frozen=True)
class ImuBelief:
    """The IMU error model one estimator runs with, SI units (rad, s, m/s^2)."""

    gyro_arw: float  #: angle random walk, rad/sqrt(s)
    accel_vrw: float  #: velocity random walk, m/s/sqrt(s)
    bias_corr_time_s: float  #: Gauss-Markov correlation time of the in-run bias (inf: random walk)
    gyro_bias_sigma: float  #: in-run (Gauss-Markov) bias 1-sigma driving the bias, rad/s
    accel_bias_sigma: float  #: in-run bias 1-sigma, m/s^2
    gyro_bias_turn_on_sigma: float  #: turn-on (constant) bias 1-sigma, rad/s (0: none)
    accel_bias_turn_on_sigma: float  #: turn-on bias 1-sigma, m/s^2
    gyro_bias_prior_sigma: float  #: the start-up bias prior 1-sigma, rad/s
    accel_bias_prior_sigma: float  #: the start-up bias prior 1-sigma, m/s^2
    gyro_scale_sigma: float  #: scale-factor 1-sigma, unitless
    accel_scale_sigma: float  #: scale-factor 1-sigma, unitless
    gyro_misalign_sigma: float  #: non-orthogonality 1-sigma (off-diagonal), rad
    accel_misalign_sigma: float  #: misalignment 1-sigma (off-diagonal), rad
    gyro_gdep_sigma: float  #: g-dependent gyro drift 1-sigma, rad/s per g
    gyro_aniso_sigma: float  #: anisoelastic gyro drift 1-sigma, rad/s per g^2
    #: the spec gives the misalignment sigmas apart from the bias (a *split* spec, as the
    #: simulator's belief): its bias figures then describe the bias alone (docs/ekf.md)
    gyro_misalign_in_spec: bool = False
    accel_misalign_in_spec: bool = False

    @property
    def gyro_bias_rw(self) -> float:
        """Driving-noise density of the gyro bias, rad/s/sqrt(s)."""
        return ImuNoiseSpec.gauss_markov_density(self.gyro_bias_sigma, self.bias_corr_time_s)

    @property
    def accel_bias_rw(self) -> float:
        """Driving-noise density of the accelerometer bias, m/s^2/sqrt(s)."""
        return ImuNoiseSpec.gauss_markov_density(self.accel_bias_sigma, self.bias_corr_time_s)

    @property
    def bias_is_random_walk(self) -> bool:
        return ImuNoiseSpec.is_random_walk(self.bias_corr_time_s)


def misalign_sigma(configured_mrad: float | None, scale_sigma: float,
                   spec_sigma: float = math.nan) -> float:
    """Misalignment 1-sigma (rad): the configured mrad when set; else the noise spec's
    misalignment sigma ``spec_sigma`` when it knows one (finite); else 3 x the scale-factor
    sigma ``scale_sigma`` (unitless), at most 0.5 mrad."""
    if configured_mrad is not None:
        return configured_mrad * MRAD_TO_RAD
    if math.isfinite(spec_sigma):
        return spec_sigma
    return min(MISALIGN_PER_SCALE * scale_sigma, MAX_DERIVED_MISALIGN_RAD)


def _given(value: float | None, unit: float, default: float) -> float:
    """``value`` (in ``unit``) when configured, else ``default`` (SI)."""
    return default if value is None else value * unit


def ekf_belief(noise: ImuNoiseSpec, cfg: EkfConfig) -> ImuBelief:
    """The EKF's belief: the spec with the ``[ekf]`` overrides. The in-run bias sigmas
    (``*_bias_instability_*``) drive the bias states, whose prior stays the spec's whole bias;
    a scale sigma the spec gives as 0 is ``default_scale_sigma_ppm``; the gyro misalignment by
    :func:`misalign_sigma` (of that scale sigma), the accelerometer's the spec's or 1 mrad; the
    g-dependent drift the whole gyro bias per g, the anisoelastic one a tenth of it per g^2."""
    sg = noise.gyro_scale_sigma or cfg.default_scale_sigma_ppm * PPM_TO_RATIO
    sa = noise.accel_scale_sigma or cfg.default_scale_sigma_ppm * PPM_TO_RATIO
    accel_spec = (noise.accel_misalign_sigma if math.isfinite(noise.accel_misalign_sigma)
                  else DEFAULT_ACCEL_MISALIGN_RAD)
    gdep = _given(cfg.gyro_gdep_sigma_dph_per_g, DPH_TO_RPS, noise.gyro_bias_total_sigma)
    return ImuBelief(
        gyro_arw=noise.gyro_arw, accel_vrw=noise.accel_vrw, bias_corr_time_s=noise.bias_corr_time_s,
        gyro_bias_sigma=_given(cfg.gyro_bias_instability_dph, DPH_TO_RPS, noise.gyro_bias_sigma),
        accel_bias_sigma=_given(cfg.accel_bias_instability_mg, MG_TO_MPS2, noise.accel_bias_sigma),
        gyro_bias_turn_on_sigma=noise.gyro_bias_turn_on_sigma,
        accel_bias_turn_on_sigma=noise.accel_bias_turn_on_sigma,
        gyro_bias_prior_sigma=noise.gyro_bias_total_sigma,
        accel_bias_prior_sigma=noise.accel_bias_total_sigma,
        gyro_scale_sigma=sg, accel_scale_sigma=sa,
        gyro_misalign_sigma=misalign_sigma(cfg.gyro_misalign_sigma_mrad, sg, noise.gyro_misalign_sigma),
        accel_misalign_sigma=_given(cfg.accel_misalign_sigma_mrad, MRAD_TO_RAD, accel_spec),
        gyro_gdep_sigma=gdep,
        gyro_aniso_sigma=_given(cfg.gyro_aniso_sigma_dph_per_g2, DPH_TO_RPS, ANISO_PER_GDEP * gdep),
        gyro_misalign_in_spec=math.isfinite(noise.gyro_misalign_sigma),
        accel_misalign_in_spec=math.isfinite(noise.accel_misalign_sigma))


def graph_belief(noise: ImuNoiseSpec, cfg: GraphConfig) -> ImuBelief:
    """The graph's belief: the whole bias (turn-on and in-run) as the one Gauss-Markov sigma of
    its bias random walk (no turn-on part). Measured on ``paper_uav`` (docs/graph.md): driving
    the random walk with the in-run part alone doubles the default graph's NEES (46 -> 89),
    because the random walk also absorbs the scale factors and misalignments the default graph
    does not model. The start-up bias prior is ``prior_*_bias_sigma`` when set, else that whole
    bias; the scale sigmas are the spec's; the misalignments by :func:`misalign_sigma` with
    ``unmodelled_*_misalign_mrad``."""
    sg, sa = noise.gyro_scale_sigma, noise.accel_scale_sigma
    total_g, total_a = noise.gyro_bias_total_sigma, noise.accel_bias_total_sigma
    return ImuBelief(
        gyro_arw=noise.gyro_arw, accel_vrw=noise.accel_vrw, bias_corr_time_s=noise.bias_corr_time_s,
        gyro_bias_sigma=total_g, accel_bias_sigma=total_a,
        gyro_bias_turn_on_sigma=0.0, accel_bias_turn_on_sigma=0.0,
        gyro_bias_prior_sigma=_given(cfg.prior_gyro_bias_sigma, 1.0, total_g),
        accel_bias_prior_sigma=_given(cfg.prior_accel_bias_sigma, 1.0, total_a),
        gyro_scale_sigma=sg, accel_scale_sigma=sa,
        gyro_misalign_sigma=misalign_sigma(cfg.unmodelled_gyro_misalign_mrad, sg,
                                           noise.gyro_misalign_sigma),
        accel_misalign_sigma=misalign_sigma(cfg.unmodelled_accel_misalign_mrad, sa,
                                            noise.accel_misalign_sigma),
        gyro_gdep_sigma=total_g, gyro_aniso_sigma=ANISO_PER_GDEP * total_g,
        gyro_misalign_in_spec=math.isfinite(noise.gyro_misalign_sigma),
        accel_misalign_in_spec=math.isfinite(noise.accel_misalign_sigma))
