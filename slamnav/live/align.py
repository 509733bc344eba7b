"""Alignment on the live data: the first seconds are buffered, then the offline alignment
(:func:`slamnav.ekf.estimator.initial_state`, with :func:`slamnav.ins.standstill.detect_standstills`
on the buffer) gives the initial state at the first GNSS fix, exactly as ``slamnav run`` would.

The buffer is complete when the IMU has run ``ekf.align_static_s`` + :data:`ALIGN_MARGIN_S`
past the first GNSS fix (the static window of a standstill start lies before that).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..config import SlamnavConfig
from ..ekf.estimator import initial_state
from ..ins.alignment import Alignment
from ..ins.standstill import StillThresholds, detect_standstills
from ..types import FlightMeta, GnssFixes
from .samples import GnssSample, ImuSample

ALIGN_MARGIN_S = 1.0
#: before the first GNSS fix only this much IMU data is kept (a stream without GNSS for hours
#: must not fill the memory; the alignment looks at most align_static_s before the fix)
PRE_FIX_KEEP_S = 120.0


@dataclass(frozen=True, eq=False)
class Buffered:
    """The buffered start of the stream as arrays, and the alignment found on it."""

    t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    gnss: GnssFixes
    align: Alignment


class AlignBuffer:
    def __init__(self, config: SlamnavConfig, meta: FlightMeta):
        self.config, self.meta = config, meta
        self.imu: deque[ImuSample] = deque()
        self.fixes: list[GnssSample] = []

    def add(self, s) -> bool:
        """Buffer one sample (time-ordered); True when the buffer is long enough to align."""
        if isinstance(s, ImuSample):
            self.imu.append(s)
            while not self.fixes and s.t - self.imu[0].t > PRE_FIX_KEEP_S:
                self.imu.popleft()
        else:
            self.fixes.append(s)
        return (bool(self.fixes) and len(self.imu) >= 3 and self.imu[-1].t >= self.fixes[0].t
                + self.config.ekf.align_static_s + ALIGN_MARGIN_S)

    def align(self) -> Buffered:
        cfg = self.config.ekf
        t = np.array([s.t for s in self.imu])
        gyro = np.array([s.gyro_b for s in self.imu])
        accel = np.array([s.accel_b for s in self.imu])
        g = self.fixes
        gnss = GnssFixes(np.array([f.t for f in g]), np.array([f.lla for f in g]),
                         np.array([f.pos_sigma_n for f in g]), np.array([f.vel_n for f in g]),
                         np.array([f.vel_sigma_n for f in g]),
                         np.array([f.quality for f in g], dtype=np.int64))
        stills = detect_standstills(t, gyro, accel, self.meta.imu_noise, gnss, StillThresholds(
            gyro_factor=cfg.standstill_gyro_factor, accel_factor=cfg.standstill_accel_factor,
            max_speed_mps=cfg.standstill_max_speed_mps))
        align = initial_state(t, gyro, accel, gnss, self.meta, self.config.ekf, stills)
        return Buffered(t, gyro, accel, gnss, align)
