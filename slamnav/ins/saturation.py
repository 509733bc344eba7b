"""IMU saturation: samples whose reading sits at the sensor's rail (pure functions).

Two sources: the sensor range the manifest states (``[imu] range = {gyro_dps, accel_mps2}``,
kept in ``FlightMeta.extra`` as ``imu_range_gyro_dps`` / ``imu_range_accel_mps2``): a sample
is saturated when an axis reads at least ``RANGE_FRACTION`` of it; without a stated range, a
rail is recognised from the data: an axis pinned for ``min_run`` or more consecutive samples at
exactly its largest magnitude in the log, that magnitude being at least the smallest full
scale sold (accelerometer 2 g, gyro 125 deg/s) -- a noisy sensor never repeats its extreme,
a clipped one repeats its rail.

The reading of a saturated sample is wrong by an unknown amount (the true value is beyond the
rail); :func:`velocity_sigma` / :func:`attitude_sigma` give the 1-sigma of the error it
integrates to, taking the rail itself as the 1-sigma of the missing part (true values up to
about twice the rail)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..types import G0_STD

RANGE_FRACTION = 0.995
MIN_RAIL_ACCEL_MPS2 = 2.0 * G0_STD
MIN_RAIL_GYRO_RAD_S = math.radians(125.0)


@dataclass(frozen=True)
class ImuRange:
    """Stated full scale (per axis, symmetric): gyro rad/s, accelerometer m/s^2; NaN = unknown."""

    gyro_rad_s: float = math.nan
    accel_mps2: float = math.nan

    @staticmethod
    def from_extra(extra: Mapping[str, str]) -> "ImuRange":
        g = float(extra.get("imu_range_gyro_dps", "nan"))
        return ImuRange(gyro_rad_s=math.radians(g), accel_mps2=float(extra.get("imu_range_accel_mps2", "nan")))


@dataclass(frozen=True, eq=False)
class Saturation:
    gyro: np.ndarray  #: (N,) bool, a gyro axis at its rail
    accel: np.ndarray  #: (N,) bool, an accelerometer axis at its rail
    gyro_rail: float  #: rad/s (NaN: none found)
    accel_rail: float  #: m/s^2
    source: str  #: "range" (stated), "rail" (found in the data) or "" (none)

    @property
    def any(self) -> np.ndarray:
        return self.gyro | self.accel

    @property
    def count(self) -> int:
        return int(self.any.sum())


def _stated(x: np.ndarray, full_scale: float) -> np.ndarray:
    if not math.isfinite(full_scale):
        return np.zeros(x.shape[0], bool)
    return (np.abs(x) >= RANGE_FRACTION * full_scale).any(axis=1)


def _pinned(x: np.ndarray, floor: float, min_run: int) -> tuple[np.ndarray, float]:
    """Samples of runs (>= min_run, identical values) at an axis's extreme magnitude >= floor."""
    out = np.zeros(x.shape[0], bool)
    rail = math.nan
    for a in range(x.shape[1]):
        v = x[:, a]
        m = float(np.max(np.abs(v))) if v.size else 0.0
        if not m >= floor:
            continue
        at = np.abs(v) == m
        # run lengths of consecutive identical samples at the extreme
        edges = np.flatnonzero(np.diff(np.r_[0, at.astype(np.int8), 0]))
        for s, e in zip(edges[::2], edges[1::2]):
            if e - s >= min_run and np.all(v[s:e] == v[s]):
                out[s:e] = True
                rail = m if math.isnan(rail) else max(rail, m)
    return out, rail


def detect_saturation(gyro: np.ndarray, accel: np.ndarray, rng: ImuRange = ImuRange(),
                      min_run: int = 3) -> Saturation:
    """Saturated samples of the (N, 3) rates (rad/s) and specific forces (m/s^2) from the stated
    range, else from rails found in the data."""
    g, a = np.asarray(gyro, float), np.asarray(accel, float)
    if math.isfinite(rng.gyro_rad_s) or math.isfinite(rng.accel_mps2):
        sg, sa = _stated(g, rng.gyro_rad_s), _stated(a, rng.accel_mps2)
        return Saturation(sg, sa, rng.gyro_rad_s, rng.accel_mps2, "range")
    sg, rg = _pinned(g, MIN_RAIL_GYRO_RAD_S, min_run)
    sa, ra = _pinned(a, MIN_RAIL_ACCEL_MPS2, min_run)
    return Saturation(sg, sa, rg, ra, "rail" if (sg.any() or sa.any()) else "")


def saturated_spans(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """(first, last) sample times of each run of saturated samples."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return [(float(t[s]), float(t[e - 1])) for s, e in zip(edges[::2], edges[1::2])]


def velocity_sigma(dt: np.ndarray, mask: np.ndarray, rail: float) -> float:
    """1-sigma (m/s, per axis) of the velocity error of the saturated pieces of duration ``dt``
    (fully correlated over a run: a shock pushes one way)."""
    return float(np.sum(np.asarray(dt)[mask])) * (rail if math.isfinite(rail) else 0.0)


attitude_sigma = velocity_sigma  #: the same with the gyro rail: rad


def warning_text(sat: Saturation, t: np.ndarray) -> str:
    """One line for run.json / the log."""
    spans = saturated_spans(t, sat.any)
    parts = []
    if sat.accel.any():
        parts.append(f"accelerometer at {sat.accel_rail:.4g} m/s^2")
    if sat.gyro.any():
        parts.append(f"gyro at {math.degrees(sat.gyro_rail):.4g} deg/s")
    first = f"{spans[0][0]:.3f}-{spans[0][1]:.3f} s" if spans else ""
    how = "stated range" if sat.source == "range" else "pinned at a rail"
    return (f"IMU saturation: {sat.count} samples in {len(spans)} spans ({', '.join(parts)}; "
            f"{how}), first {first}; noise inflated there")


def per_sample_sigmas(sat: Saturation, dt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample: the velocity (m/s) and attitude (rad) error 1-sigma its period ``dt`` adds
    when saturated (rail x dt), else 0."""
    def one(mask, rail):
        return np.where(mask, dt * (rail if math.isfinite(rail) else 0.0), 0.0)
    return one(sat.accel, sat.accel_rail), one(sat.gyro, sat.gyro_rail)
