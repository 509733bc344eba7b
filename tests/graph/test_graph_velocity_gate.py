"""The GNSS velocity factors' own gate in the batch (``graph.gnss_velocity_gate_prob``,
slamnav/graph/batch_outliers.py ``velocity_outliers``): a velocity spike is taken out alone (its
fix's position factor stays) and the velocity there is then estimated as well as without the
spike; on clean, correctly weighted fixes the gate takes out about its false-alarm share."""

import dataclasses

import numpy as np
import pytest

from graph_simkit import simulate
from slamnav.chi2 import chi2_ppf
from slamnav.config import default_config
from slamnav.errors import ConfigError
from slamnav.config.graph import GraphConfig
from slamnav.graph.estimator import make_estimator
from slamnav.imu_presets import preset
from slamnav.progress import Progress

SPIKE_AT_S = 20.0
SPIKE_MPS = np.array([4.0, -3.0, 1.5])  # 260 sigma of the 0.02 m/s fixes


def _batch(log, **graph):
    """The batch run of ``log`` with the ``[graph]`` settings ``graph``."""
    c = default_config()
    return make_estimator("batch").run(
        log, dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph)), Progress())


@pytest.fixture(scope="module")
def flight():
    return simulate(duration=40.0, rate=100.0, gnss_rate=5.0, add_noise=True,
                    noise=preset("tactical"), rng=np.random.default_rng(11))


def _spiked(log):
    g = log.gnss
    j = int(np.argmin(np.abs(g.t - SPIKE_AT_S)))
    vel = g.vel_n.copy()
    vel[j] += SPIKE_MPS
    return log.replace(gnss=dataclasses.replace(g, vel_n=vel)), float(g.t[j])


def _vel_error_at(r, truth, t: float) -> float:
    tr = r.trajectory
    i, k = int(np.argmin(np.abs(tr.t - t))), int(np.argmin(np.abs(truth.t - t)))
    return float(np.linalg.norm(tr.vel_n[i] - truth.vel_n[k]))


def test_a_velocity_spike_is_removed_alone(flight):
    """Without a robust kernel (which only bounds the spike's pull), so the pull shows."""
    spiked, t_spike = _spiked(flight)
    gated = _batch(spiked, gnss_velocity_gate_prob=0.9999, gnss_robust="none")
    plain = _batch(spiked, gnss_velocity_gate_prob=0.0, gnss_robust="none")
    clean = _batch(flight, gnss_velocity_gate_prob=0.0, gnss_robust="none")
    c = gated.diagnostics.counters
    assert c["gnss_velocity_outliers"] >= 1
    assert c["gnss_velocity_outliers"] <= 2  # the spike, and at most one false alarm
    assert c["gnss_outliers"] == 0  # the fix's position factor stays
    assert plain.diagnostics.counters["gnss_velocity_outliers"] == 0
    e_gated = _vel_error_at(gated, flight.truth, t_spike)
    e_plain = _vel_error_at(plain, flight.truth, t_spike)
    e_clean = _vel_error_at(clean, flight.truth, t_spike)
    assert e_plain > 3 * e_clean  # the spike pulls the velocity there
    assert e_gated < 1.5 * e_clean + 0.005


def test_clean_fixes_lose_about_the_false_alarm_share(flight):
    prob = 0.99
    r = _batch(flight, gnss_velocity_gate_prob=prob)
    c = r.diagnostics.counters
    n = c["gnss_velocity_factors"]
    # the residual at the smoothed solution is smaller than the fix's noise (the solution
    # follows it a little), so at most the chi-square share, with a binomial margin
    share = 1.0 - prob
    assert c["gnss_velocity_outliers"] <= n * share + 4 * np.sqrt(n * share * (1 - share)) + 1
    assert chi2_ppf(prob, 3) == pytest.approx(11.345, abs=1e-3)


def test_gate_probability_is_checked():
    with pytest.raises(ConfigError, match="gnss_velocity_gate_prob"):
        GraphConfig(gnss_velocity_gate_prob=1.0)
    with pytest.raises(ConfigError, match="gnss_velocity_gate_floor_mps"):
        GraphConfig(gnss_velocity_gate_floor_mps=-0.1)
