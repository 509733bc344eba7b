"""iSAM2's causal state on the real walk log equals the causal optimum: at the last keyframe
before a GNSS outage, the online estimate (``trajectory``, each keyframe right after its own
update) must be the batch solution of the same log cut at that keyframe -- both are the MAP
estimate given the data up to then, by two different solvers (Levenberg-Marquardt on the whole
cut graph vs the incremental Bayes tree).

The walk is a hard case for the incremental solver: the receiver is held ~100 deg off the
walking direction and the heading converges from that error in the seconds before the first
outage (15 s after the first fix). A wildfire threshold of 1.0 left the old keyframes' deltas
stale through that correction; iSAM2 decides relinearisation from those deltas, so the old IMU
factors stayed linearised at the wrong heading and the state entering the outage was 1.1 deg
(yaw) and 0.07 m/s^2 (accelerometer bias) off this optimum; the 20 s outage then grew to 30.5 m
instead of 13.3 m against the withheld RTK fixes (``scripts/bench_graph.py walk``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.eval.align import interpolate_trajectory
from slamnav.estimator import get_estimator
from slamnav.resources import walk_manifest


def _rpy_deg(tr, t):
    R = interpolate_trajectory(tr, np.array([t])).R_nb[0]
    return np.degrees([math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]),
                       math.atan2(R[1, 0], R[0, 0])])


@pytest.fixture(scope="module")
def runs():
    """(isam2 result with the first bench_graph outage withheld, batch trajectory of the log cut
    at the outage start, the withheld fixes' mask)."""
    from slamnav.io.manifest import load_manifest
    log = load_manifest(walk_manifest())
    g = log.gnss
    o0 = float(g.t[0]) + 15.0  # bench_graph walk's first outage: 20 s from here
    held = (g.t > o0) & (g.t < o0 + 20.0)
    isam = get_estimator("isam2").run(log.replace(gnss=g.select(~held)), SlamnavConfig())
    cut = log.replace(imu=log.imu.slice(log.imu.t[0], o0), gnss=g.select(g.t <= o0), truth=None)
    batch = get_estimator("batch").run(cut, SlamnavConfig()).trajectory
    return isam, batch, held, g


def test_walk_causal_state_before_the_outage_is_the_causal_optimum(runs):
    isam, batch, held, g = runs
    ca = isam.trajectory
    t = float(batch.t[-1])
    i = int(np.searchsorted(ca.t, t))
    assert abs(ca.t[i] - t) < 1e-6  # the same keyframe in both runs
    d_att = _rpy_deg(ca, t) - _rpy_deg(batch, t)
    d_att[2] = math.remainder(d_att[2], 360.0)
    d_ba = ca.accel_bias[i] - batch.accel_bias[-1]
    d_v = ca.vel_n[i] - batch.vel_n[-1]
    # the same MAP estimate up to solver tolerances; with stale linearisation points the
    # differences were 1.09 deg yaw, 0.071 m/s^2, 0.04 m/s
    assert np.abs(d_att).max() < 0.5, d_att
    assert np.abs(d_ba).max() < 0.02, d_ba
    assert np.abs(d_v).max() < 0.02, d_v
    # and the outage it enters: within the figure documented for this log (14.1 m,
    # docs/graph.md) against the withheld RTK-fixed positions, far below the 30.5 m of the
    # stale linearisation
    ref = held & (g.quality == 1)
    k = np.searchsorted(ca.t, g.t[ref])
    e = geo.lla_diff_to_ned(ca.lla[k], g.lla[ref])
    assert np.hypot(e[:, 0], e[:, 1]).max() < 15.0
