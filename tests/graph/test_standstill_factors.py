"""Zero-velocity / zero-motion factors in the detected standstills (slamnav/graph/
standstill_factors.py), on the synthetic car of tests/ekf/ground_kit.py: 60 s standing with a
600 deg/h z-gyro bias (spec: 50 deg/h), a drive, a stop, a drive with a 30 s GNSS outage."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.config.graph import GraphConfig
from slamnav.graph.estimator import make_estimator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ekf"))
from ground_kit import DPH, car_log  # noqa: E402


@pytest.fixture(scope="module")
def runs():
    log, _, bg = car_log(seed=4, outage=(70.0, 100.0))
    out = {}
    for on in (True, False):
        cfg = SlamnavConfig(graph=GraphConfig(standstill_factors=on))
        out[on] = make_estimator("batch").run(log.without_truth(), cfg, None)
    return log, bg, out


def test_factors_in_both_standstills(runs):
    _, _, out = runs
    c = out[True].diagnostics.counters
    assert c["standstills"] == 2 and c["standstills_confirmed"] == 2
    # every keyframe in the 60 s + 17 s of standstill (at least 2 per second), and one
    # zero-motion factor per consecutive pair inside each
    assert c["zero_velocity_factors"] >= 2 * 77
    assert c["zero_motion_factors"] == c["zero_velocity_factors"] - c["standstills_confirmed"]
    assert "zero_velocity_factors" not in out[False].diagnostics.counters
    st = out[True].diagnostics.standstills  # run.json "standstills"
    assert len(st) == 2 and st[0][0] == 0.0 and 59.0 < st[0][1] < 62.0


def test_standstill_factors_give_the_gyro_bias_and_help_the_outage(runs):
    log, bg, out = runs
    err = {}
    for on, res in out.items():
        tr = res.trajectory
        k = int(np.searchsorted(tr.t, 59.0))
        m = (tr.t > 70.0) & (tr.t < 100.0)
        d = geo.lla_diff_to_ned(tr.lla[m], log.truth.lla[np.searchsorted(log.truth.t, tr.t[m])])
        err[on] = (abs(tr.gyro_bias[k, 2] - bg[2]), float(np.hypot(d[:, 0], d[:, 1]).max()))
    assert err[True][0] < 0.05 * abs(bg[2]) < err[False][0]
    assert err[True][1] < 0.5 * err[False][1]
