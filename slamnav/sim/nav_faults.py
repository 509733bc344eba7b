"""Navigation fault injection for fault-sweep tests and benchmarks (pure functions on the typed
streams): GNSS position spikes, clipped (saturated) accelerometer rows, GNSS time-tag jumps and a
constant GNSS latency. Each returns a new stream; the input is left untouched."""

from __future__ import annotations

import numpy as np

from ..geo import ned_offset_to_lla
from ..types import GnssFixes, ImuSamples


def spike_gnss(gnss: GnssFixes, idx: np.ndarray, offset_n_m: np.ndarray) -> GnssFixes:
    """Fixes ``idx`` moved by ``offset_n_m`` ((len(idx), 3) or (3,), NED metres); their claimed
    sigmas are unchanged (a spike that lies about its quality)."""
    idx = np.asarray(idx, int)
    lla = np.array(gnss.lla)
    lla[idx] = ned_offset_to_lla(lla[idx], np.broadcast_to(offset_n_m, (idx.size, 3)))
    return GnssFixes(gnss.t, lla, gnss.pos_sigma_n, gnss.vel_n, gnss.vel_sigma_n, gnss.quality)


def random_spikes(gnss: GnssFixes, rng: np.random.Generator, n: int, magnitude_m: float,
                  cand: np.ndarray, min_sep_s: float = 10.0) -> tuple[GnssFixes, np.ndarray]:
    """``n`` single horizontal spikes of ``magnitude_m`` in random directions at fixes drawn
    from the indices ``cand``, at least ``min_sep_s`` apart; returns (fixes, spiked indices)."""
    chosen: list[int] = []
    for i in rng.permutation(cand):
        if all(abs(gnss.t[i] - gnss.t[j]) >= min_sep_s for j in chosen):
            chosen.append(int(i))
        if len(chosen) == n:
            break
    idx = np.sort(np.array(chosen, int))
    az = rng.uniform(0.0, 2 * np.pi, idx.size)
    off = magnitude_m * np.column_stack([np.cos(az), np.sin(az), np.zeros(idx.size)])
    return spike_gnss(gnss, idx, off), idx


def clip_accel(imu: ImuSamples, i0: int, n: int, rail_mps2: float) -> ImuSamples:
    """Rows ``i0 .. i0+n-1`` of the accelerometer pinned at ``+-rail_mps2`` on every axis (the
    sign of the recorded value): a shock beyond the sensor's range."""
    accel = np.array(imu.accel)
    s = slice(i0, i0 + n)
    accel[s] = np.where(accel[s] >= 0.0, rail_mps2, -rail_mps2)
    return ImuSamples(imu.t, imu.gyro, accel)


def shift_gnss_time(gnss: GnssFixes, t_from: float, dt_s: float) -> GnssFixes:
    """Time tags at and after ``t_from`` shifted by ``dt_s`` (a receiver clock jump; a constant
    latency is ``t_from = -inf``: each fix then carries the position of ``dt_s`` earlier)."""
    t = np.array(gnss.t)
    t[t >= t_from] += dt_s
    keep = np.r_[True, t[1:] > np.maximum.accumulate(t)[:-1]]  # a backward jump overlaps earlier tags
    return GnssFixes(t[keep], gnss.lla[keep], gnss.pos_sigma_n[keep], gnss.vel_n[keep],
                     gnss.vel_sigma_n[keep], gnss.quality[keep])
