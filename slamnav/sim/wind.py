"""The wind field of the simulator: a constant wind plus first-order (Dryden-like) gusts.

The aircraft flies its plan in the air mass: the truth's speed, heading and flight-path angle
(:mod:`slamnav.sim.truth`) are those of the air-relative velocity ``v_air_n``, the body has no
sideslip relative to the air, and the ground velocity is ``v_n = v_air_n + w_n(t)``. Each
horizontal gust component is a first-order Gauss-Markov process (the first-order form of the
Dryden spectrum, correlation time ``L / V``) drawn on a grid of ``GRID_S`` and interpolated by a
quintic spline, so the wind's time derivative (which enters the specific force) is smooth. The
wind has no vertical component.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline

from .aircraft_specs import WindSpec

GRID_S = 0.5


@dataclass(frozen=True, eq=False)
class WindField:
    """``w_n(t)`` and ``dw_n/dt`` (m/s, NED) as smooth functions of time."""

    t_grid: np.ndarray
    w_grid: np.ndarray  #: (G, 3) the drawn wind at the grid points

    def __post_init__(self):
        spl = make_interp_spline(self.t_grid, self.w_grid, k=5, axis=0)
        object.__setattr__(self, "_spl", spl)
        object.__setattr__(self, "_dspl", spl.derivative())

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)
        return self._spl(t), self._dspl(t)


def gauss_markov(n: int, dt: float, sigma: float, tau: float, rng: np.random.Generator):
    """(n,) stationary first-order Gauss-Markov samples (exact discretisation)."""
    a = math.exp(-dt / tau)
    e = rng.standard_normal(n) * sigma
    out = np.empty(n)
    out[0] = e[0]
    q = math.sqrt(1.0 - a * a)
    for k in range(1, n):
        out[k] = a * out[k - 1] + q * e[k]
    return out


def make_wind(spec: WindSpec, t_end: float, airspeed_mps: float,
              rng: np.random.Generator) -> WindField:
    """The wind over ``[0, t_end]`` (a margin either side for the spline)."""
    t = np.arange(-5 * GRID_S, t_end + 6 * GRID_S, GRID_S)
    tau = spec.gust_length_m / max(airspeed_mps, 1.0)
    w = np.zeros((t.size, 3))
    w[:, 0], w[:, 1] = spec.north_mps, spec.east_mps
    for i in range(2):
        w[:, i] += gauss_markov(t.size, GRID_S, spec.gust_sigma_mps, tau, rng)
    return WindField(t, w)
