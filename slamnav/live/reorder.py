"""The jitter/reorder buffer: arrivals in, samples out in the order of their own clock.

A sample is held until a sample ``window_s`` later (on the stream's clock) has arrived, so
packets swapped in transit come out in time order. Counted, never fatal
(``StreamCounters``): duplicates (same kind, same time: dropped), late samples (older than
one already released: dropped), reordered arrivals (put back in order), and gaps in the IMU
stream (an interval longer than ``gap_factor`` = 1.75 times the nominal period, the median of
the last 64 intervals that were not gaps: one lost sample is a gap, the 1.5-period intervals of a
jittery IMU are not; the samples missing in it estimated from that period). A window of 0
releases every sample at once.
"""

from __future__ import annotations

import heapq
import itertools
from collections import deque
from dataclasses import dataclass, fields

import logging

import numpy as np

from .samples import IMU, Arrival

log = logging.getLogger(__name__)
#: this many late samples in a row are reported as a clock that went back
CLOCK_RESET_LATE_RUN = 200


@dataclass
class StreamCounters:
    imu_received: int = 0
    gnss_received: int = 0
    duplicates_dropped: int = 0
    late_dropped: int = 0
    reordered: int = 0
    imu_gaps: int = 0
    imu_samples_missing: int = 0  #: estimated from the gaps and the nominal period
    gnss_without_fix: int = 0
    other_messages: int = 0
    max_buffered: int = 0

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class ReorderBuffer:
    def __init__(self, window_s: float, counters: StreamCounters, gap_factor: float = 1.75):
        self.window_s = float(window_s)
        self.c = counters
        self.gap_factor = gap_factor
        self._heap: list = []
        self._seq = itertools.count()
        self._keys: set = set()
        self._newest = -float("inf")
        self._released_key = (-float("inf"), -1)
        self._imu_t: float | None = None
        self._late_run = 0  # late samples in a row
        self._imu_dt: float | None = None  # the nominal period: median of recent intervals
        self._recent: deque = deque(maxlen=64)
        self._n_intervals = 0  # intervals appended to _recent

    def push(self, a: Arrival) -> list[Arrival]:
        """Add one arrival; returns the arrivals now released, in time order."""
        s = a.sample
        key = (s.t, s.kind)
        if s.kind == IMU:
            self.c.imu_received += 1
        else:
            self.c.gnss_received += 1
        if key in self._keys or key == self._released_key:
            self.c.duplicates_dropped += 1
            return []
        if key < self._released_key:
            self.c.late_dropped += 1
            self._late_run += 1
            if self._late_run == CLOCK_RESET_LATE_RUN:
                log.warning("%d samples in a row are older than the stream's time %.3f s: its "
                            "clock went back (an autopilot reboot?); they are dropped",
                            self._late_run, self._released_key[0])
            return []
        self._late_run = 0
        if s.t < self._newest:
            self.c.reordered += 1
        self._newest = max(self._newest, s.t)
        heapq.heappush(self._heap, (key, next(self._seq), a))
        self._keys.add(key)
        self.c.max_buffered = max(self.c.max_buffered, len(self._heap))
        return self._release(self._newest - self.window_s)

    def flush(self) -> list[Arrival]:
        """Everything still held (the end of the stream)."""
        return self._release(float("inf"))

    def _release(self, t_upto: float) -> list[Arrival]:
        out = []
        while self._heap and self._heap[0][0][0] <= t_upto:
            key, _, a = heapq.heappop(self._heap)
            self._keys.discard(key)
            self._released_key = key
            if a.sample.kind == IMU:
                self._note_imu(a.sample.t)
            out.append(a)
        return out

    def _note_imu(self, t: float) -> None:
        if self._imu_t is not None:
            d = t - self._imu_t
            if self._imu_dt is not None and d > self.gap_factor * self._imu_dt:
                self.c.imu_gaps += 1
                self.c.imu_samples_missing += int(round(d / self._imu_dt)) - 1
            else:
                self._recent.append(d)
                self._n_intervals += 1
                if self._imu_dt is None or self._n_intervals % 16 == 0:  # (len(_recent) stays
                    self._imu_dt = float(np.median(self._recent))  # at 64 once it is full)
        self._imu_t = t
