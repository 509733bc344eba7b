"""The aircraft sensors of a scenario (``[baro]``, ``[mag]``, ``[airspeed]``) and the truth of
their errors and of the wind, which the simulator adds to ``imu_errors_truth`` under the keys
``baro``, ``mag``, ``airspeed`` and ``wind`` (docs/aircraft.md)."""

from __future__ import annotations

import numpy as np

from .aircraft_specs import resolve
from .airspeed import simulate_airspeed
from .baro import simulate_baro
from .magnetometer import simulate_mag
from .scenario import Scenario
from .truth import TruthModel

_MODELS = (("baro", simulate_baro), ("mag", simulate_mag), ("airspeed", simulate_airspeed))


def simulate_aircraft_sensors(sc: Scenario, truth: TruthModel, t_end: float,
                              rngs) -> tuple[dict, dict]:
    """``({"baro": BaroSamples, ...}, {"baro": {...}, ..., "wind": {...}})`` for the sections the
    scenario has; ``rngs``: one generator per sensor, in the order baro, mag, airspeed."""
    samples, truth_d = {}, {}
    for (name, model), rng in zip(_MODELS, rngs):
        spec = getattr(sc, name)
        if spec is None:
            continue
        samples[name], truth_d[name] = model(resolve(spec, sc.source), truth, t_end, rng)
    if truth.wind is not None:
        w = truth.wind
        keep = (w.t_grid >= 0.0) & (w.t_grid <= t_end + 1e-9)
        truth_d["wind"] = {"model": "w_n = constant + first-order Gauss-Markov gusts (N, E)",
                           "t_s": w.t_grid[keep].tolist(),
                           "north_mps": np.round(w.w_grid[keep, 0], 12).tolist(),
                           "east_mps": np.round(w.w_grid[keep, 1], 12).tolist()}
    return samples, truth_d
