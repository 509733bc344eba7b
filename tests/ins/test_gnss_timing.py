"""GNSS time-tag jumps from fix-to-fix displacement against the Doppler velocity."""

import numpy as np
import pytest

from slamnav.geo import ned_offset_to_lla
from slamnav.ins.gnss_timing import time_tag_jumps, time_tag_warning
from slamnav.sim.nav_faults import shift_gnss_time
from slamnav.types import GnssFixes


def _circle(rng, n=400, rate=4.0, speed=1.5, radius=20.0, sigma=0.01):
    """A walk on a circle with Doppler velocities; fixes with sigma-noise."""
    t = np.arange(n) / rate
    a = speed * t / radius
    p = radius * np.column_stack([np.sin(a), 1 - np.cos(a), np.zeros(n)])
    v = speed * np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    lla0 = np.array([np.radians(40.0), np.radians(-105.0), 1600.0])
    lla = ned_offset_to_lla(np.tile(lla0, (n, 1)), p + rng.normal(0, sigma, (n, 3)))
    return GnssFixes(t, lla, np.full((n, 3), sigma), v + rng.normal(0, 0.02, (n, 3)),
                     np.full((n, 3), 0.05), np.ones(n, int))


def test_consistent_tags_and_a_data_gap_give_no_jump():
    g = _circle(np.random.default_rng(0))
    assert time_tag_jumps(g).t.size == 0 and time_tag_warning(time_tag_jumps(g)) is None
    keep = np.ones(len(g), bool)
    keep[100:104] = False  # 1 s of missing fixes: the displacement grows with the gap
    assert time_tag_jumps(g.select(keep)).t.size == 0


@pytest.mark.parametrize("jump", [0.2, -0.2, 1.0, -1.0])
def test_a_clock_jump_is_found_with_its_size(jump):
    g = _circle(np.random.default_rng(1))
    j = time_tag_jumps(shift_gnss_time(g, 50.0, jump))
    assert j.t.size == 1
    assert j.jump_s[0] == pytest.approx(jump, abs=0.03 + 0.05 * abs(jump))  # chord vs arc
    w = time_tag_warning(j)
    assert w.startswith("GNSS time tags: 1 apparent jumps") and f"largest {jump:+.1f}"[:9] in w


def test_standing_still_or_noisy_fixes_do_not_claim_a_jump():
    g = _circle(np.random.default_rng(2), speed=0.1)  # below the speed floor
    assert time_tag_jumps(shift_gnss_time(g, 50.0, 1.0)).t.size == 0
    g = _circle(np.random.default_rng(3), sigma=0.5)  # 0.2 s x 1.5 m/s is within the noise
    assert time_tag_jumps(shift_gnss_time(g, 50.0, 0.2)).t.size == 0


def test_position_spikes_are_not_clock_jumps():
    from slamnav.sim.nav_faults import random_spikes
    rng = np.random.default_rng(4)
    g = _circle(rng)
    spiky, idx = random_spikes(g, rng, 6, 25.0, np.arange(20, 380))
    assert idx.size == 6 and time_tag_jumps(spiky).t.size == 0
    # and a real jump among the spikes is still found
    j = time_tag_jumps(shift_gnss_time(spiky, g.t[idx[3]] + 1.3, 0.5))
    assert j.t.size == 1 and j.jump_s[0] == pytest.approx(0.5, abs=0.05)


@pytest.mark.parametrize("along_m", [25.0, -25.0, 5.0])
def test_a_burst_of_offset_fixes_is_not_a_clock_jump(along_m):
    """Five consecutive fixes moved together along the track (multipath, a 1.25 s burst):
    their first and last steps read as jumps of +-17 s, an interval the motion cannot have."""
    from slamnav.sim.nav_faults import spike_gnss
    g = _circle(np.random.default_rng(5))
    u = g.vel_n[200] / np.linalg.norm(g.vel_n[200])
    burst = spike_gnss(g, np.arange(200, 205), along_m * u)
    assert time_tag_jumps(burst).t.size == 0
    j = time_tag_jumps(shift_gnss_time(burst, 70.0, 0.5))  # a real jump elsewhere is still found
    assert j.t.size == 1 and j.jump_s[0] == pytest.approx(0.5, abs=0.05)
