"""Errors of an estimate inside a GNSS denial: the maxima of the horizontal, vertical and yaw
errors against the truth over ``[t0, t1]`` (the aircraft-sensor bar of docs/aircraft.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import Trajectory
from .errors import nav_errors


@dataclass(frozen=True)
class DenialMaxima:
    horizontal_m: float
    vertical_m: float
    yaw_deg: float


def denial_errors(est: Trajectory, truth: Trajectory, t0: float, t1: float):
    """``(t, horizontal m, vertical m, yaw deg)`` error series inside ``[t0, t1]``."""
    err = nav_errors(est, truth)
    m = (err.t >= t0) & (err.t <= t1)
    if not m.any():
        raise ValueError(f"the estimate has no epoch inside [{t0}, {t1}] s")
    return (err.t[m], err.horizontal_m[m], np.abs(err.dp_n[m, 2]),
            np.degrees(np.abs(err.deuler[m, 2])))


def denial_maxima(est: Trajectory, truth: Trajectory, t0: float, t1: float) -> DenialMaxima:
    _, h, v, y = denial_errors(est, truth, t0, t1)
    return DenialMaxima(float(h.max()), float(v.max()), float(y.max()))
