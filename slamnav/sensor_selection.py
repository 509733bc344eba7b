"""``slamnav run --ignore-sensor NAME``: the streams the estimators must not see, dropped from
the flight log in one place (:func:`slamnav.pipeline.run_log_to_dir`) before any estimator
runs, so every estimator (EKF and factor graphs) gets the same reduced log."""

from __future__ import annotations

import numpy as np

from .errors import ConfigError
from .types import FlightLog, GnssFixes

#: the names ``--ignore-sensor`` takes
IGNORABLE = ("baro", "mag", "airspeed", "gnss-velocity")


def check_sensor_names(names) -> tuple[str, ...]:
    """The names, validated and without repeats (ConfigError naming the unknown one)."""
    out = []
    for nm in names:
        if nm not in IGNORABLE:
            raise ConfigError(f"unknown sensor {nm!r} (known: {', '.join(IGNORABLE)})",
                              key="--ignore-sensor")
        if nm not in out:
            out.append(nm)
    return tuple(out)


def _without_velocity(g: GnssFixes) -> GnssFixes:
    nan = np.full((len(g), 3), np.nan)
    return GnssFixes(g.t, g.lla, g.pos_sigma_n, nan, nan, g.quality)


def without_sensors(log: FlightLog, names) -> FlightLog:
    """``log`` without the streams ``names`` (of :data:`IGNORABLE`)."""
    names = check_sensor_names(names)
    changes = {nm: None for nm in names if nm in ("baro", "mag", "airspeed")}
    if "gnss-velocity" in names and log.gnss is not None:
        changes["gnss"] = _without_velocity(log.gnss)
    return log.replace(**changes) if changes else log
