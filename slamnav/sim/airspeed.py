"""Simulated pitot airspeed sensor.

The body flies without sideslip in the air mass (:mod:`slamnav.sim.wind`), so the pitot along
body x measures the true airspeed ``|v_air_n| = |v_n - w_n|``, which differs from the ground
speed by the wind: ``tas_mps = (1 + s) |v_air_n| + n`` with the residual scale-factor error
``s ~ N(0, scale_sigma)`` and white noise ``N(0, noise_mps)``. Below ``min_speed_mps`` the
differential pressure is too small to read: no sample.
"""

from __future__ import annotations

import numpy as np

from ..types import AirspeedSamples
from .aircraft_specs import AirspeedParams
from .truth import TruthModel


def simulate_airspeed(par: AirspeedParams, truth: TruthModel, t_end: float,
                      rng: np.random.Generator) -> tuple[AirspeedSamples, dict]:
    t = np.arange(0.0, t_end + 1e-9, 1.0 / par.rate_hz)
    n = t.size
    tas = np.linalg.norm(truth.air_velocity(t), axis=1)
    s = float(rng.standard_normal() * par.scale_sigma)
    meas = (1.0 + s) * tas + rng.standard_normal(n) * par.noise_mps
    keep = tas >= par.min_speed_mps
    truth_d = {"model": "tas_mps = (1 + scale) |v_n - w_n| + noise", "scale": s,
               "noise_mps": par.noise_mps}
    return AirspeedSamples(t[keep], meas[keep], np.full(int(keep.sum()), par.noise_mps)), truth_d
