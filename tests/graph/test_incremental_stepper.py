"""The offline ``isam2`` / ``fixed-lag`` runs are a loop over the incremental stepper
(slamnav/graph/stepper.py). Their outputs must be those of the one-function loop they replace:
``data/incremental_before.npz`` holds that loop's outputs (recorded before the split, every 20th
row of each trajectory and the run's counters) on three short flights: GNSS outage, range-
bearing landmarks, pixel landmarks. They were recorded with ``isam2_wildfire_threshold`` 1.0,
the default then, and before ``isam2_recent_relinearization_keyframes`` (0: off), so the runs
here pin both (the comparison is of the loop, not of the settings)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from graph_simkit import simulate
from slamnav.config import default_config
from slamnav.graph.estimator import make_estimator
from slamnav.imu_presets import preset

GOLDEN = Path(__file__).parent / "data" / "incremental_before.npz"
COLS = ("t", "lla", "vel_n", "q_nb", "pos_sigma_n", "gyro_bias", "accel_bias")
EVERY = 20


def flights():
    def sim(d, name, seed, **kw):
        return simulate(duration=d, rate=100.0, gnss_rate=5.0, add_noise=True, noise=preset(name),
                        rng=np.random.default_rng(seed), **kw)
    return {"plain": sim(20.0, "consumer-mems", 3, outages=[(8.0, 11.0)]),
            "lm": sim(12.0, "tactical", 4, landmarks="range_bearing"),
            "px": sim(12.0, "tactical", 6, landmarks="pixel")}


def summary(result, prefix: str) -> dict[str, np.ndarray]:
    out = {}
    for name, tr in {"main": result.trajectory, **result.extra_trajectories}.items():
        for col in COLS:
            v = getattr(tr, col)
            if v is not None:
                out[f"{prefix}/{name}/{col}"] = np.asarray(v, float)[::EVERY]
    for k, v in result.diagnostics.counters.items():
        out[f"{prefix}/counter/{k}"] = np.array(float(len(v) if isinstance(v, (list, tuple)) else v))
    return out


@pytest.fixture(scope="module")
def outputs():
    out = {}
    cfg = default_config()
    graph = dataclasses.replace(cfg.graph, isam2_wildfire_threshold=1.0,
                                isam2_recent_relinearization_keyframes=0)
    cfg = dataclasses.replace(cfg, graph=graph)
    for fn, log in flights().items():
        for est in ("isam2", "fixed-lag"):
            out.update(summary(make_estimator(est).run(log, cfg), f"{fn}/{est}"))
    return out


def test_outputs_identical_to_the_loop_before_the_split(outputs):
    golden = np.load(GOLDEN)
    assert set(golden.files) == set(outputs)
    assert any("/lm/" in f"/{k}" and k.endswith("counter/landmark_factors") for k in golden.files)
    for k in golden.files:
        a, b = golden[k], outputs[k]
        assert a.shape == b.shape, k
        atol = 1e-13 if k.endswith("/lla") else 1e-9  # rad (6e-7 m), else SI units
        np.testing.assert_allclose(b, a, rtol=0, atol=atol, equal_nan=True, err_msg=k)
