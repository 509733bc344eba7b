"""The recording of a graph run shows the weight of every GNSS factor over time, with the
online gate's outliers at weight 0 and marked as rejected fixes (a real isam2 run)."""

from pathlib import Path

import numpy as np
import pytest

import viz_rrd_tools as rrd_tools
from slamnav.config import default_config
from slamnav.estimator import get_estimator
from slamnav.sim import loads_scenario, simulate
from slamnav.sim.nav_faults import spike_gnss
from slamnav.viz.recording import rejected_gnss_mask, write_recording

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def spiked_run(tmp_path_factory):
    txt = (REPO / "datasets" / "paper_uav.toml").read_text()
    log = simulate(loads_scenario(txt), seed=3, duration_s=40.0)
    idx = np.array([50, 120, 170])
    log = log.replace(gnss=spike_gnss(log.gnss, idx, np.array([30.0, -20.0, 0.0])))
    r = get_estimator("isam2").run(log, default_config())
    path = write_recording(tmp_path_factory.mktemp("rrd") / "run.rrd", log, {"isam2": r})
    return log, r, idx, path


def test_kernel_weight_of_every_gnss_factor_is_in_the_recording(spiked_run):
    log, r, idx, path = spiked_run
    assert r.diagnostics.counters["gnss_outliers"] == idx.size
    t, w = rrd_tools.scalars(path, "/plots/diagnostics/isam2/gnss_kernel_weight")
    assert t.size == r.diagnostics.counters["gnss_factors"]
    spiked = np.isin(np.round(t, 6), np.round(log.gnss.t[idx], 6))
    assert spiked.sum() == idx.size
    np.testing.assert_array_equal(w[spiked, 0], 0.0)
    assert np.all(w[~spiked, 0] > 0.0)


def test_gate_outliers_are_marked_as_rejected_fixes(spiked_run):
    log, r, idx, _ = spiked_run
    np.testing.assert_array_equal(np.flatnonzero(rejected_gnss_mask(log, {"isam2": r})), idx)
