"""Simulated barometric altimeter.

``height_m = lag(h + e_static) + b(t) + n``: the true height ``h`` (ellipsoid, m) plus the
static-pressure (position) error ``e_static = -C_pe |v_air|^2 / (2 g0)`` of the port, through
the first-order lag ``lag_s`` of the port and the sensor's filter (linear interpolation of the
input between samples, :func:`scipy.signal.lsim`), plus the offset ``b(t)`` (turn-on value
``N(0, bias_m)``: the pressure altitude's datum is not the ellipsoid, then a random walk of
``bias_drift_m_per_sqrt_s``: weather and temperature) and white noise ``N(0, noise_m)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..types import G0_STD, BaroSamples
from .aircraft_specs import BaroParams
from .truth import TruthModel


def first_order_lag(t: np.ndarray, u: np.ndarray, tau: float) -> np.ndarray:
    """``y' = (u - y) / tau`` from ``y(t0) = u(t0)``; ``tau = 0``: ``u`` itself."""
    if tau <= 0:
        return np.asarray(u, float).copy()
    from scipy.signal import lsim
    _, y, _ = lsim(([1.0], [tau, 1.0]), u, t, X0=[u[0] * tau], interp=True)
    return np.asarray(y, float)


def random_walk(n: int, dt: float, density: float, rng: np.random.Generator) -> np.ndarray:
    steps = rng.standard_normal(n) * density * math.sqrt(dt)
    steps[0] = 0.0
    return np.cumsum(steps)


def simulate_baro(par: BaroParams, truth: TruthModel, t_end: float,
                  rng: np.random.Generator) -> tuple[BaroSamples, dict]:
    """The samples over ``[0, t_end]`` and the truth of their errors (JSON-able)."""
    dt = 1.0 / par.rate_hz
    t = np.arange(0.0, t_end + 1e-9, dt)
    n = t.size
    h = truth.position(t)[:, 2]
    v_air = np.linalg.norm(truth.air_velocity(t), axis=1)
    e_static = -par.static_error_coeff * v_air ** 2 / (2.0 * G0_STD)
    b = rng.standard_normal() * par.bias_m + random_walk(n, dt, par.bias_drift_m_per_sqrt_s, rng)
    noise = rng.standard_normal(n) * par.noise_m
    meas = first_order_lag(t, h + e_static, par.lag_s) + b + noise
    step = max(1, int(round(par.rate_hz)))  # the bias at 1 Hz for scoring
    truth_d = {"model": "height_m = lag(h + e_static) + bias(t) + noise",
               "bias_t_s": t[::step].tolist(), "bias_m": b[::step].tolist(),
               "noise_m": par.noise_m, "lag_s": par.lag_s,
               "static_error_coeff": par.static_error_coeff}
    return BaroSamples(t, meas, np.full(n, par.noise_m)), truth_d
