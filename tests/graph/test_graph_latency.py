"""The estimated GNSS latency: its factors' Jacobians against central differences, and a
constant latency of a simulated flight (the simulator's ``[gnss] latency_s``) recovered."""

import dataclasses
from pathlib import Path

import gtsam
import numpy as np
import pytest

from graph_numdiff import check_factor
from slamnav import frames
from slamnav.config import default_config
from slamnav.errors import EstimatorError
from slamnav.estimator import get_estimator
from slamnav.graph import latency as lat
from slamnav.graph.keys import V, X
from slamnav.sim import loads_scenario, simulate

REPO = Path(__file__).resolve().parents[2]
ARM = np.array([0.4, 0.0, -0.3])


def _values(rng, tau=0.2):
    v = gtsam.Values()
    v.insert(X(3), gtsam.Pose3(gtsam.Rot3(frames.so3_exp(rng.normal(0, 0.7, 3))), rng.normal(0, 50, 3)))
    v.insert(V(3), rng.normal(0, 20, 3))
    v.insert(lat.D(0), np.array([tau]))
    return v


def test_latency_factors_jacobians():
    rng = np.random.default_rng(4)
    vals = _values(rng)
    cov = np.diag([1.0, 2.0, 4.0])
    check_factor(lat.latency_position_factor(3, rng.normal(0, 50, 3), gtsam.noiseModel.Gaussian.Covariance(cov), ARM), vals)
    check_factor(lat.latency_velocity_factor(3, rng.normal(0, 20, 3), gtsam.noiseModel.Gaussian.Covariance(cov * 0.01),
                                             rng.normal(0, 3, 3)), vals)


def test_latency_position_factor_is_zero_at_the_delayed_antenna():
    rng = np.random.default_rng(5)
    vals = _values(rng, tau=0.25)
    pose, v = vals.atPose3(X(3)), vals.atVector(V(3))
    z = pose.translation() + pose.rotation().matrix() @ ARM - 0.25 * v
    f = lat.latency_position_factor(3, z, gtsam.noiseModel.Isotropic.Sigma(3, 1.0), ARM)
    np.testing.assert_allclose(f.unwhitenedError(vals), 0.0, atol=1e-9)


def _flight(latency_s):
    txt = (REPO / "datasets" / "paper_uav.toml").read_text()
    txt = txt.replace("[gnss]\n", f"[gnss]\nlatency_s = {latency_s}\n", 1)
    return simulate(loads_scenario(txt), seed=0, duration_s=120.0)


def _cfg(**graph):
    c = default_config()
    return dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph))


@pytest.mark.parametrize("latency_s", [0.0, 0.2])
def test_a_constant_latency_is_recovered_within_20_ms(latency_s):
    log = _flight(latency_s)
    r = get_estimator("batch").run(log, _cfg(estimate_gnss_latency=True))
    v = r.diagnostics.values
    assert abs(v["gnss_latency_s"] - latency_s) <= 0.020
    assert 0.0 < v["gnss_latency_sigma_s"] < 0.02
    assert abs(v["gnss_latency_s"] - latency_s) <= 4.0 * v["gnss_latency_sigma_s"]
    late = [w for w in r.diagnostics.warnings if w.startswith("GNSS latency")]
    assert len(late) == (1 if latency_s > 0 else 0)
    if late:
        assert "time_offset_s = -0.2" in late[0]


def test_online_solvers_refuse_the_latency_variable():
    log = _flight(0.0)
    for name in ("isam2", "fixed-lag"):
        with pytest.raises(EstimatorError, match="batch only"):
            get_estimator(name).run(log, _cfg(estimate_gnss_latency=True))


def test_latency_through_the_command_line(tmp_path):
    """``slamnav simulate`` a flight whose fixes are 0.2 s late, ``slamnav run -e batch`` with
    ``[graph] estimate_gnss_latency = true``: the estimate and the warning are in run.json."""
    import json
    import subprocess
    import sys
    txt = (REPO / "datasets" / "paper_uav.toml").read_text().replace("[gnss]\n", "[gnss]\nlatency_s = 0.2\n", 1)
    (tmp_path / "late.toml").write_text(txt)
    (tmp_path / "cfg.toml").write_text("[graph]\nestimate_gnss_latency = true\n")

    def slamnav(*args):
        p = subprocess.run([sys.executable, "-m", "slamnav", *map(str, args)], capture_output=True,
                           text=True, cwd=REPO, timeout=600)
        assert p.returncode == 0, p.stderr
    slamnav("simulate", tmp_path / "late.toml", "--out", tmp_path / "sim", "--duration", 120)
    slamnav("run", tmp_path / "sim" / "flight.h5", "-e", "batch", "--out", tmp_path / "out",
            "--config", tmp_path / "cfg.toml")
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert abs(run["values"]["gnss_latency_s"] - 0.2) <= 0.020
    assert any(w.startswith("GNSS latency") for w in run["warnings"])


def test_fix_segments_break_every_segment_and_at_the_given_times():
    t = np.arange(0.0, 50.0, 0.5)
    seg = lat.fix_segments(t, 20.0, np.array([31.2]))
    assert seg[0] == 0 and seg[-1] == 3 and np.all(np.diff(seg) >= 0)
    assert t[seg == 1].min() == 20.0 and t[seg == 2].min() == 31.5 and t[seg == 3].min() == 40.0
    np.testing.assert_array_equal(lat.fix_segments(t, np.inf, np.zeros(0)), 0)


def _antenna_rmse(r, log) -> float:
    from slamnav.eval.errors import nav_errors, rms
    return float(rms(nav_errors(r.trajectory, log.truth).horizontal_m))


@pytest.mark.slow
def test_a_clock_jump_is_found_and_corrected_by_the_segment_latencies():
    """Time tags +0.2 s from t = 61.3 s on (a receiver clock jump; the fixes carry the antenna of
    0.2 s earlier): the batch estimate with segment latencies reports the step, recovers both
    latencies within 20 ms, and its error against truth stays near the clean run's, while the
    constant-latency model cannot follow."""
    from slamnav.sim.nav_faults import shift_gnss_time
    log = _flight(0.0)
    jumped = log.replace(gnss=shift_gnss_time(log.gnss, 61.3, 0.2))
    est = get_estimator("batch")
    r = est.run(jumped, _cfg(estimate_gnss_latency=True))
    steps = [w for w in r.diagnostics.warnings if "latency steps" in w]
    assert len(steps) == 1, r.diagnostics.warnings
    assert "near t=61.6 s" in steps[0]  # the first late fix: 61.4 s, tagged 61.6 s (5 Hz)
    v = r.diagnostics.values
    assert abs(v["gnss_latency_s"]) <= 0.02 and abs(v["gnss_latency_final_s"] - 0.2) <= 0.02
    assert v["gnss_latency_steps"] == 1
    tau = r.diagnostics.series["gnss_latency"]  # per segment: each near its regime's value
    t_mid, val, sig = tau.t, tau.values[:, 0], tau.values[:, 1]
    assert np.all(np.abs(val[t_mid < 61.3]) <= 4 * sig[t_mid < 61.3] + 0.01)
    assert np.all(np.abs(val[t_mid > 61.6] - 0.2) <= 4 * sig[t_mid > 61.6] + 0.01)
    clean = _antenna_rmse(est.run(log, _cfg(estimate_gnss_latency=True)), log)
    single = _antenna_rmse(est.run(jumped, _cfg(estimate_gnss_latency=True,
                                                gnss_latency_segment_s=np.inf)), log)
    fixed = _antenna_rmse(r, log)
    assert fixed <= 1.3 * clean + 0.02 and single > 1.5 * fixed, (clean, fixed, single)
