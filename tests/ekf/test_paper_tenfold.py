"""The paper's conclusion, reduced: "coupling with GNSS reduces the systematic INS errors about
tenfold, given >= 150 s of continuous GNSS". scripts/reproduce_paper.py section 3
(slamnav.eval.outage_drift) over six
flights (seeds 1-6): free inertial over paper_uav's 60 s outage from the filter's state at
200 s, with the raw instrument errors against the filter's estimates.

Measured (docs/ekf.md): over seeds 1-20 the ratio of the RMS is 7.2x / 19.8x / 5.8x
(horizontal position / vertical position / horizontal velocity); the horizontal channel is
held below 10x by the gyro's angle random walk. So the vertical channel is asserted against
the paper's tenfold, the horizontal ones against the half of it they reach, as a guard."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def ratios():
    from slamnav.eval import outage_drift as od
    from slamnav.config import SlamnavConfig
    from slamnav.config.ekf import EkfConfig
    from slamnav.sim import load_scenario, scenario_path
    sc = load_scenario(scenario_path("paper_uav"))
    rows, pred = od.ensemble_drifts(sc, SlamnavConfig(ekf=EkfConfig()), range(1, 7), twin=False)
    return od.rms_ratio(rows[("recorded IMU", "filter@200s")]), rows, pred


def test_vertical_systematic_error_reduced_tenfold(ratios):
    r, _rows, _pred = ratios
    assert r[1] >= 10.0


def test_horizontal_systematic_error_reduced_at_least_fivefold(ratios):
    r, _rows, _pred = ratios
    assert r[0] >= 5.0 and r[2] >= 5.0


def test_aided_drift_inside_the_filters_own_prediction(ratios):
    """The realised aided horizontal drift (RMS over the flights) against the filter's own
    predicted horizontal sigma at the outage end: for a consistent filter the ratio squared is
    chi2(12)/12 over six flights (2 dof each), above 1.75 (ratio 1.32) in 5 % of the cases;
    a factor 2 fails only for a filter that is over-confident in the outage."""
    import numpy as np
    _r, rows, pred = ratios
    aided_h = np.sqrt(np.mean([b[0] ** 2 for _a, b in rows[("recorded IMU", "filter@200s")]]))
    assert aided_h < 2.0 * np.sqrt(np.mean(pred))
