"""Online solvers (isam2, fixed-lag) with landmarks: QR through the start-up, then one rebuild with CHOLESKY
(``landmark_online_cholesky_after_s``, docs/graph.md "Solvers").

At the first keyframes the landmarks placed from the start-up attitude (tilt and yaw priors of
degrees, ranges of ~100 m) leave a mode of information ~1e-4 while the gyro bias random walk
between 0.1 s keyframes gives ~1e12: Cholesky of that system is indeterminant (condition
beyond 1/eps), QR on the Jacobian is not. Once GNSS and motion observe the attitude the
system is well conditioned and Cholesky holds."""

import dataclasses

import numpy as np
import pytest

from graph_simkit import pos_error_m
from slamnav import sim
from slamnav.config import default_config
from slamnav.errors import ConfigError
from slamnav.graph.estimator import make_estimator


def _cfg(**graph):
    c = default_config()
    return dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph))


@pytest.fixture(scope="module")
def log():
    """The start of the shipped survey flight (tactical IMU, range/bearing and pixel
    landmarks from ~100 m above ground)."""
    return sim.simulate(sim.load_scenario(sim.scenario_path("survey_grid")), seed=0,
                        duration_s=12.0)


def _rms(r, log):
    return float(np.sqrt(np.mean(np.sum(pos_error_m(r.trajectory, log.truth) ** 2, axis=1))))


def test_cholesky_from_the_start_is_indeterminant_at_the_first_keyframes(log):
    r = make_estimator("isam2").run(log, _cfg(incremental_factorization="CHOLESKY"), None)
    assert r.diagnostics.counters["solver_fallbacks"] >= 1
    t_first = min(t for t, e in r.diagnostics.events if "indeterminant" in e)
    assert t_first - log.imu.t[0] < 1.0, t_first


@pytest.mark.parametrize("name", ["isam2", "fixed-lag"])
def test_cholesky_after_the_qr_start_up_holds_and_matches_qr_accuracy(log, name):
    qr = make_estimator(name).run(log, default_config(), None)
    ch = make_estimator(name).run(log, _cfg(landmark_online_cholesky_after_s=5.0), None)
    c, v = ch.diagnostics.counters, ch.diagnostics.values
    assert c["solver_fallbacks"] == 0 and v["factorization"] == "CHOLESKY"
    t_sw = [t for t, e in ch.diagnostics.events if "rebuilt with CHOLESKY" in e]
    assert len(t_sw) == 1 and 5.0 <= t_sw[0] - log.imu.t[0] < 5.5
    # the same least-squares problem: the causal error against the truth is QR's
    assert _rms(ch, log) == pytest.approx(_rms(qr, log), rel=0.1)
    if name == "isam2":
        assert ch.landmark_map is not None and len(ch.landmark_map) == len(qr.landmark_map)


def test_the_switch_time_must_be_positive():
    with pytest.raises(ConfigError, match="landmark_online_cholesky_after_s"):
        _cfg(landmark_online_cholesky_after_s=-1.0)
