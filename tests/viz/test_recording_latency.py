"""Latency accounting of the incremental estimators: run.json ``update_latency`` (count, median,
p95, max) and the latency-over-time series in the rerun recording, with a view in its
blueprint; the two agree, one latency per keyframe update, within the online loop's wall time."""

import json
from pathlib import Path

import numpy as np
import pytest

import viz_rrd_tools as rrd_tools
from slamnav.config import default_config
from slamnav.pipeline import run_log_to_dir
from slamnav.sim import loads_scenario, simulate

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def log():
    return simulate(loads_scenario((REPO / "datasets" / "paper_uav.toml").read_text()),
                    seed=4, duration_s=30.0)


@pytest.mark.parametrize("name", ["isam2", "fixed-lag"])
def test_latency_stats_and_series_agree(tmp_path, log, name):
    rrd = tmp_path / "run.rrd"
    run_log_to_dir(log, name, tmp_path / "out", default_config(), rerun_path=rrd)
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    stats = run["update_latency"]
    t, lat = rrd_tools.scalars(rrd, f"/plots/diagnostics/{name}/update_latency")
    lat = lat[:, 0]
    assert stats["count"] == lat.size == run["counters"]["keyframes"]
    assert np.all(np.diff(t) > 0) and np.all(lat > 0)
    assert stats["median_s"] == pytest.approx(np.median(lat), rel=1e-6)
    assert stats["p95_s"] == pytest.approx(np.percentile(lat, 95), rel=1e-6)
    assert stats["max_s"] == pytest.approx(lat.max(), rel=1e-6)
    assert stats["median_s"] <= stats["p95_s"] <= stats["max_s"]
    # every update is part of the online loop: their sum cannot exceed its wall time
    assert lat.sum() <= run["values"]["time_online_loop_s"] * (1 + 1e-9)
    origins = {o for _, o in rrd_tools.blueprint_views(rrd)}
    assert f"plots/diagnostics/{name}/update_latency" in origins
