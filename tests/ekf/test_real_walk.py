"""The EKF on the real handheld walk (consumer MEMS IMU at ~166 Hz, RTK GNSS at 4 Hz), no truth:
initialisation from the data alone, and withheld RTK-fixed epochs as the reference."""

from __future__ import annotations

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.resources import walk_manifest


@pytest.fixture(scope="module")
def walk():
    from slamnav.io.manifest import load_manifest
    return load_manifest(walk_manifest())


def test_walk_initialises_without_truth_and_stays_finite(walk):
    res = make_estimator("ekf").run(walk, SlamnavConfig())
    tr = res.trajectory
    assert np.isfinite(tr.lla).all() and np.isfinite(tr.q_nb).all() and np.isfinite(tr.nav_cov).all()
    ev = " | ".join(e for _, e in res.diagnostics.events)
    assert "static levelling" in ev and "heading initialised by velocity matching" in ev
    # consumer gyros: no gyrocompassing; the heading comes once the walker moves
    assert res.diagnostics.counters["heading_resets"] == 1
    assert res.diagnostics.counters["gnss_used"] > 0.8 * len(walk.gnss)


@pytest.mark.parametrize("lo,hi", [(40.0, 50.0), (60.0, 70.0)])
def test_walk_withheld_rtk_epochs(walk, lo, hi):
    """10 s of fixes withheld: the forward filter coasts within a few metres of the withheld
    RTK-fixed positions (cm-level reference) and the RTS smoother closer still, below 1 m."""
    g = walk.gnss
    out = (g.t >= lo) & (g.t < hi)
    res = make_estimator("ekf-rts").run(walk.replace(gnss=g.select(~out)), SlamnavConfig())
    ref = out & (g.quality == 1)
    assert ref.sum() >= 20
    errs = {}
    for name, tr in (("forward", res.extra_trajectories["forward"]), ("rts", res.trajectory)):
        k = np.searchsorted(tr.t, g.t[ref])
        d = geo.lla_diff_to_ned(tr.lla[k], g.lla[ref])
        errs[name] = np.hypot(d[:, 0], d[:, 1]).max()
    assert errs["forward"] < 5.0
    assert errs["rts"] <= errs["forward"] and errs["rts"] < 1.0


def test_walk_heading_by_velocity_matching_agrees_with_the_smoother(walk):
    """The walker holds the receiver about 100 deg off the walking direction at the start, so
    the GNSS course is no heading; velocity matching finds the heading the batch smoother (all
    the data, both directions) has there, within 3 of its sigmas, and no fix is locked out."""
    import math
    import re

    from slamnav.eval.align import interpolate_trajectory
    from slamnav.estimator import get_estimator
    res = make_estimator("ekf").run(walk, SlamnavConfig())
    t0, msg = next((t, e) for t, e in res.diagnostics.events if "velocity matching" in e)
    sigma = float(re.search(r"1-sigma ([0-9.]+) deg", msg).group(1))

    def yaw(tr, t):
        R = interpolate_trajectory(tr, np.array([t + 0.05])).R_nb[0]
        return math.degrees(math.atan2(R[1, 0], R[0, 0]))

    ekf_yaw = yaw(res.trajectory, t0)
    smoothed_yaw = yaw(get_estimator("batch").run(walk, SlamnavConfig()).trajectory, t0)
    course = math.degrees(math.atan2(*walk.gnss.vel_n[np.searchsorted(walk.gnss.t, t0), 1::-1]))
    assert abs(math.remainder(ekf_yaw - smoothed_yaw, 360.0)) <= 3.0 * sigma
    assert abs(math.remainder(course - smoothed_yaw, 360.0)) > 60.0  # the course would be wrong
    assert not any("consecutive gate rejections" in e for _, e in res.diagnostics.events)
