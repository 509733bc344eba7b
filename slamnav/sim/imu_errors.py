"""The simulator's IMU error model (docs/simulator.md "IMU error model"), grade presets, and drawing.

Measured outputs in body FRD (all terms drawn once per flight unless marked (t))::

    omega_m = omega + (S_g + M_g) omega + b_g + b_g_gm(t) + G_g f / g0
              + A_g [f_y f_z, f_z f_x, f_x f_y] / g0^2 + n_g(t)
    f_m     = f + (S_a + M_a) f + b_a + b_a_gm(t) + n_a(t)

- ``b_g`` constant gyro drift (residual calibration error of the drift, paper's delta-omega~),
  ``b_a`` mean accelerometer offsets (Delta-tau);
- ``b_*_gm(t)`` random drift / random accelerometer offsets (delta-omega_tau, delta-tau): a
  first-order Gauss-Markov process (bias instability ``sigma``, correlation time ``tau``) or a
  random walk reaching ``sigma`` after one hour;
- ``S`` diagonal scale-factor errors (delta-K, delta-Q), ``M`` misalignments / non-orthogonality
  (off-diagonal, ``M_ij`` couples axis j into axis i; the paper's delta_yx, delta_yz, delta_zx
  are three of them), ``G_g`` g-dependent drift (axial on the diagonal and radial mass unbalance
  off it), ``A_g`` anisoelastic drift;
- ``n`` white noise: angle / velocity random walk (ARW, VRW);
- then, optionally, saturation (clipping at the measurement range) and quantisation (rounding to
  the LSB). Sample-time jitter is applied by the caller (values at the jittered instant).

Grade presets (1-sigma of the drawn constants) are class-typical data-sheet figures; the noise
part (ARW, VRW, the constant bias's sigma = the preset's bias sigma, correlation time, scale
sigma) is the one of :mod:`slamnav.imu_presets`; the in-run instability and the misalignment
sigmas come from the table below. :func:`belief` tells estimators these statistics (constant
part as the turn-on sigma, in-run part as the bias sigma), so what an estimator believes matches
what is drawn. Sources and the
caveats are in ``docs/simulator.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.signal import lfilter

from ..errors import ConfigError
from ..imu_presets import PRESETS as NOISE_PRESETS
from ..types import ImuNoiseSpec
from ..units import DEG_TO_RAD, DPH_TO_RPS, G0_STD, MG_TO_MPS2, PPM_TO_RATIO, RATIO_TO_PPM
from .scenario import ImuSpec

#: error magnitudes not covered by slamnav.imu_presets, per grade
_EXTRA = {
    "navigation": dict(gyro_bias_instability_dph=0.0015, accel_bias_instability_mg=0.01,
                       gyro_misalignment_mrad=0.02, accel_misalignment_mrad=0.02,
                       gyro_g_sensitivity_dph_per_g=0.0, gyro_anisoelastic_dph_per_g2=0.0,
                       gyro_range_dps=400.0, accel_range_g=30.0,
                       gyro_lsb_dps=1e-6, accel_lsb_mps2=1e-6),
    "tactical": dict(gyro_bias_instability_dph=0.35, accel_bias_instability_mg=0.05,
                     gyro_misalignment_mrad=0.5, accel_misalignment_mrad=0.5,
                     gyro_g_sensitivity_dph_per_g=1.0, gyro_anisoelastic_dph_per_g2=0.1,
                     gyro_range_dps=1000.0, accel_range_g=50.0,
                     gyro_lsb_dps=1e-4, accel_lsb_mps2=1e-4),
    "industrial-mems": dict(gyro_bias_instability_dph=2.0, accel_bias_instability_mg=0.0036,
                            gyro_misalignment_mrad=0.9, accel_misalignment_mrad=0.9,
                            gyro_g_sensitivity_dph_per_g=36.0, gyro_anisoelastic_dph_per_g2=1.0,
                            gyro_range_dps=500.0, accel_range_g=40.0,
                            gyro_lsb_dps=0.025, accel_lsb_mps2=0.0125),
    "consumer-mems": dict(gyro_bias_instability_dph=10.0, accel_bias_instability_mg=0.1,
                          gyro_misalignment_mrad=17.0, accel_misalignment_mrad=17.0,
                          gyro_g_sensitivity_dph_per_g=360.0, gyro_anisoelastic_dph_per_g2=10.0,
                          gyro_range_dps=2000.0, accel_range_g=16.0,
                          gyro_lsb_dps=2000.0 / 32768, accel_lsb_mps2=16 * G0_STD / 32768),
}

_FROM_NOISE = dict(gyro_bias_dph="gyro_bias_sigma_deg_per_h", accel_bias_mg="accel_bias_sigma_mg",
                   bias_corr_time_s="bias_corr_time_s",
                   gyro_arw_deg_per_sqrt_h="gyro_arw_deg_per_sqrt_h",
                   accel_vrw_mps_per_sqrt_h="accel_vrw_mps_per_sqrt_h",
                   gyro_scale_ppm="gyro_scale_sigma_ppm", accel_scale_ppm="accel_scale_sigma_ppm")


def _grade(name: str) -> dict:
    if name == "perfect":
        d = {k: 0.0 for k in list(_FROM_NOISE) + list(_EXTRA["tactical"])}
        d.update(bias_corr_time_s=3600.0, gyro_range_dps=math.inf, accel_range_g=math.inf)
        return d
    d = {k: NOISE_PRESETS[name][v] for k, v in _FROM_NOISE.items()}
    d.update(_EXTRA[name])
    return d


GRADES = MappingProxyType({n: MappingProxyType(_grade(n))
                           for n in ("navigation", "tactical", "industrial-mems", "consumer-mems",
                                     "perfect")})


@dataclass(frozen=True)
class ImuErrorMagnitudes:
    """1-sigma magnitudes (boundary units named in the keys) of one IMU."""

    gyro_bias_dph: float
    accel_bias_mg: float
    gyro_bias_instability_dph: float
    accel_bias_instability_mg: float
    bias_corr_time_s: float
    gyro_arw_deg_per_sqrt_h: float
    accel_vrw_mps_per_sqrt_h: float
    gyro_scale_ppm: float
    accel_scale_ppm: float
    gyro_misalignment_mrad: float
    accel_misalignment_mrad: float
    gyro_g_sensitivity_dph_per_g: float
    gyro_anisoelastic_dph_per_g2: float
    gyro_range_dps: float
    accel_range_g: float
    gyro_lsb_dps: float
    accel_lsb_mps2: float


def magnitudes(spec: ImuSpec) -> ImuErrorMagnitudes:
    """The grade's magnitudes with the scenario's ``[imu.errors]`` overrides applied."""
    if spec.grade not in GRADES:
        raise ConfigError(f"unknown grade {spec.grade!r}", key="imu.grade")
    d = dict(GRADES[spec.grade])
    for k in d:
        v = getattr(spec.errors, k)
        if v is not None:
            d[k] = float(v)
    return ImuErrorMagnitudes(**d)


def belief(spec: ImuSpec, mag: ImuErrorMagnitudes) -> ImuNoiseSpec:
    """The noise model estimators are told: ``[imu] belief`` preset if named, else the truth
    model's own statistics (the navigation preset for a perfect IMU): the in-run Gauss-Markov
    part (``*_bias_instability_*``, ``bias_corr_time_s``; infinite for ``bias_model =
    "random-walk"``, whose std reaches the instability in one hour as ImuNoiseSpec's random walk)
    as the bias sigma, the 1-sigma of the drawn constant bias as the turn-on sigma, and the
    1-sigma of the drawn misalignments (off-diagonal) as the misalignment sigmas."""
    if spec.belief is not None:
        return ImuNoiseSpec.from_boundary_units(**NOISE_PRESETS[spec.belief], preset=spec.belief)
    if spec.grade == "perfect" and spec.errors == type(spec.errors)():
        return ImuNoiseSpec.from_boundary_units(**NOISE_PRESETS["navigation"], preset="navigation")
    tau = math.inf if spec.bias_model == "random-walk" else mag.bias_corr_time_s
    return ImuNoiseSpec.from_boundary_units(
        gyro_arw_deg_per_sqrt_h=mag.gyro_arw_deg_per_sqrt_h,
        accel_vrw_mps_per_sqrt_h=mag.accel_vrw_mps_per_sqrt_h,
        gyro_bias_sigma_deg_per_h=mag.gyro_bias_instability_dph,
        accel_bias_sigma_mg=mag.accel_bias_instability_mg,
        bias_corr_time_s=tau, gyro_scale_sigma_ppm=mag.gyro_scale_ppm,
        accel_scale_sigma_ppm=mag.accel_scale_ppm,
        gyro_bias_turn_on_deg_per_h=mag.gyro_bias_dph, accel_bias_turn_on_mg=mag.accel_bias_mg,
        gyro_misalign_sigma_mrad=mag.gyro_misalignment_mrad,
        accel_misalign_sigma_mrad=mag.accel_misalignment_mrad,
        preset=spec.grade if spec.errors == type(spec.errors)() else None)


@dataclass(frozen=True)
class DrawnErrors:
    """The constants drawn for one flight, SI units (rad/s, m/s^2, unitless, per g)."""

    b_g: np.ndarray
    b_a: np.ndarray
    S_g: np.ndarray  #: (3,) scale-factor errors
    S_a: np.ndarray
    M_g: np.ndarray  #: (3, 3) zero diagonal
    M_a: np.ndarray
    G_g: np.ndarray  #: (3, 3) rad/s per g
    A_g: np.ndarray  #: (3,) rad/s per g^2


def _offdiag(rng, sigma):
    m = rng.normal(0.0, 1.0, (3, 3)) * sigma
    np.fill_diagonal(m, 0.0)
    return m


def draw(mag: ImuErrorMagnitudes, rng: np.random.Generator) -> DrawnErrors:
    """Draw the constant error terms (always the same number of draws, in a fixed order)."""
    return DrawnErrors(
        b_g=rng.normal(0.0, 1.0, 3) * mag.gyro_bias_dph * DPH_TO_RPS,
        b_a=rng.normal(0.0, 1.0, 3) * mag.accel_bias_mg * MG_TO_MPS2,
        S_g=rng.normal(0.0, 1.0, 3) * mag.gyro_scale_ppm * PPM_TO_RATIO,
        S_a=rng.normal(0.0, 1.0, 3) * mag.accel_scale_ppm * PPM_TO_RATIO,
        M_g=_offdiag(rng, mag.gyro_misalignment_mrad * 1e-3),
        M_a=_offdiag(rng, mag.accel_misalignment_mrad * 1e-3),
        G_g=rng.normal(0.0, 1.0, (3, 3)) * mag.gyro_g_sensitivity_dph_per_g * DPH_TO_RPS,
        A_g=rng.normal(0.0, 1.0, 3) * mag.gyro_anisoelastic_dph_per_g2 * DPH_TO_RPS,
    )


def bias_process(n: int, dt: float, sigma: float, tau: float, model: str,
                 rng: np.random.Generator) -> np.ndarray:
    """(n, 3) zero-mean in-run bias: stationary first-order Gauss-Markov with std ``sigma`` and
    correlation time ``tau`` (``tau = inf``: a random constant), or (``model == "random-walk"``) a random walk from 0 whose std
    reaches ``sigma`` after 3600 s."""
    w = rng.standard_normal((n, 3))
    if sigma == 0.0:
        return np.zeros((n, 3))
    if model == "random-walk":
        w *= sigma / math.sqrt(3600.0) * math.sqrt(dt)
        w[0] = 0.0
        return np.cumsum(w, axis=0)
    if not math.isfinite(tau) or tau / dt > 1e12:  # infinite correlation: a random constant
        return np.repeat(w[:1] * sigma, n, axis=0)
    phi = math.exp(-dt / tau)
    w *= sigma * math.sqrt(1.0 - phi * phi)
    w[0] *= 1.0 / math.sqrt(1.0 - phi * phi)  # stationary start
    return lfilter([1.0], [1.0, -phi], w, axis=0)


def white_noise(n: int, dt: float, density: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) white noise samples of spectral density ``density`` (unit/sqrt(Hz)): std
    ``density / sqrt(dt)``."""
    return rng.standard_normal((n, 3)) * (density / math.sqrt(dt))


def apply(omega_ib_b, f_b, e: DrawnErrors, bias_g, bias_a, noise_g, noise_a):
    """Measured (gyro, accel) from the ideal ones. ``bias_*`` are the full additive biases
    (constant + in-run), ``noise_*`` the white noise, all (n, 3)."""
    gyro = omega_ib_b + omega_ib_b * e.S_g + omega_ib_b @ e.M_g.T + bias_g + noise_g
    fg = f_b / G0_STD
    gyro += fg @ e.G_g.T
    gyro += e.A_g * np.column_stack([fg[:, 1] * fg[:, 2], fg[:, 2] * fg[:, 0], fg[:, 0] * fg[:, 1]])
    accel = f_b + f_b * e.S_a + f_b @ e.M_a.T + bias_a + noise_a
    return gyro, accel


def limit(gyro, accel, mag: ImuErrorMagnitudes, *, saturation: bool, quantization: bool):
    """Clip to the measurement range and round to the LSB (each optional)."""
    if saturation:
        gyro = np.clip(gyro, -mag.gyro_range_dps * DEG_TO_RAD, mag.gyro_range_dps * DEG_TO_RAD)
        accel = np.clip(accel, -mag.accel_range_g * G0_STD, mag.accel_range_g * G0_STD)
    if quantization:
        if mag.gyro_lsb_dps > 0:
            q = mag.gyro_lsb_dps * DEG_TO_RAD
            gyro = np.round(gyro / q) * q
        if mag.accel_lsb_mps2 > 0:
            accel = np.round(accel / mag.accel_lsb_mps2) * mag.accel_lsb_mps2
    return gyro, accel


def truth_dict(spec: ImuSpec, mag: ImuErrorMagnitudes, e: DrawnErrors) -> dict:
    """JSON-able ``imu_errors_truth`` (docs/simulator.md): drawn values with units in the names."""
    def r(a):
        return np.asarray(a, float).round(15).tolist()

    def opt(v, on):
        return float(v) if on and math.isfinite(v) else None

    return {
        "frame": "FRD",
        "grade": spec.grade,
        "model": "omega_m = (I+S_g+M_g) omega + b_g + b_g_inrun(t) + G_g f/g0 + "
                 "A_g [fy fz, fz fx, fx fy]/g0^2 + n_g; "
                 "f_m = (I+S_a+M_a) f + b_a + b_a_inrun(t) + n_a",
        "gyro_bias_dph": r(e.b_g / DPH_TO_RPS),
        "accel_bias_mg": r(e.b_a / MG_TO_MPS2),
        "gyro_scale_factor_ppm": r(e.S_g * RATIO_TO_PPM),
        "accel_scale_factor_ppm": r(e.S_a * RATIO_TO_PPM),
        "gyro_misalignment_mrad": r(e.M_g * 1e3),
        "accel_misalignment_mrad": r(e.M_a * 1e3),
        "gyro_g_sensitivity_dph_per_g": r(e.G_g / DPH_TO_RPS),
        "gyro_anisoelastic_dph_per_g2": r(e.A_g / DPH_TO_RPS),
        "gyro_bias_inrun_model": spec.bias_model,
        "gyro_bias_instability_dph": mag.gyro_bias_instability_dph,
        "accel_bias_instability_mg": mag.accel_bias_instability_mg,
        "bias_corr_time_s": opt(mag.bias_corr_time_s, True),  # null: infinite (strict JSON)
        "gyro_arw_deg_per_sqrt_h": mag.gyro_arw_deg_per_sqrt_h,
        "accel_vrw_mps_per_sqrt_h": mag.accel_vrw_mps_per_sqrt_h,
        "gyro_range_dps": opt(mag.gyro_range_dps, spec.saturation),
        "accel_range_g": opt(mag.accel_range_g, spec.saturation),
        "gyro_lsb_dps": opt(mag.gyro_lsb_dps, spec.quantization),
        "accel_lsb_mps2": opt(mag.accel_lsb_mps2, spec.quantization),
        "time_jitter_sigma_s": spec.jitter_s,
        "note": "gyro_bias_dph/accel_bias_mg are the constant parts; the in-run parts are in "
                "truth.csv (bg_*, ba_* = constant + in-run)",
    }
