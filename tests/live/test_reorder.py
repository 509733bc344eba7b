"""The reorder buffer: time order out, duplicates / late samples / gaps counted."""

from __future__ import annotations

import numpy as np

from slamnav.live.reorder import ReorderBuffer, StreamCounters
from slamnav.live.samples import Arrival, GnssSample, ImuSample


def _imu(t):
    return Arrival(ImuSample(t, np.zeros(3), np.zeros(3)), 0.0)


def _fix(t):
    return Arrival(GnssSample(t, np.zeros(3), np.zeros(3), np.ones(3), np.ones(3), 1), 0.0)


def test_swapped_samples_come_out_in_order_and_are_counted():
    c = StreamCounters()
    b = ReorderBuffer(0.02, c)
    out = []
    for t in (0.0, 0.01, 0.005, 0.015, 0.02, 0.03, 0.04, 0.05):
        out += b.push(_imu(t))
    out += b.flush()
    assert [a.sample.t for a in out] == [0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05]
    assert c.reordered == 1 and c.imu_received == 8


def test_a_fix_follows_the_imu_sample_at_its_time():
    b = ReorderBuffer(0.005, StreamCounters())  # the fix arrived first, within the window
    out = b.push(_fix(0.01)) + b.push(_imu(0.01)) + b.flush()
    assert [a.sample.kind for a in out] == [0, 1]


def test_duplicates_and_late_samples_are_dropped_and_counted():
    c = StreamCounters()
    b = ReorderBuffer(0.01, c)
    out = []
    for t in (0.0, 0.005, 0.005, 0.01, 0.02, 0.001, 0.02):
        out += b.push(_imu(t))
    out += b.flush()
    assert [a.sample.t for a in out] == [0.0, 0.005, 0.01, 0.02]
    assert c.duplicates_dropped == 2 and c.late_dropped == 1


def test_gaps_and_missing_samples():
    c = StreamCounters()
    b = ReorderBuffer(0.0, c)
    for k in [0, 1, 2, 5, 6, 7, 10]:  # 3 and 4, 8 and 9 lost
        b.push(_imu(k * 0.005))
    b.flush()
    assert c.imu_gaps == 2 and c.imu_samples_missing == 4


def test_a_clock_that_goes_back_is_reported_once(caplog):
    c = StreamCounters()
    b = ReorderBuffer(0.0, c)
    for k in range(100):
        b.push(_imu(1000.0 + k * 0.005))
    with caplog.at_level("WARNING", logger="slamnav.live.reorder"):
        for k in range(500):  # a reboot: the clock starts again at 0
            b.push(_imu(k * 0.005))
    assert c.late_dropped == 500
    assert sum("clock went back" in r.message for r in caplog.records) == 1
