"""Landmarks in the graph on the independent simulation: range/bearing (first-sighting
initialisation) and pixel (triangulation) sensors, map accuracy and covariance, the outage
trajectory with and without landmarks, and bad detections against the robust kernel."""

import dataclasses

import numpy as np
import pytest

from graph_simkit import pos_error_m, simulate
from slamnav import geo
from slamnav.config import default_config
from slamnav.graph.estimator import batch_landmarks, make_estimator
from slamnav.graph.landmark_factors import LandmarkBuilder
from slamnav.graph.problem import build_problem
from slamnav.imu_presets import preset
from slamnav.types import LandmarkObs


def _cfg(**graph):
    c = default_config()
    return dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph))


def _flight(kind):
    return simulate(duration=60.0, rate=100.0, gnss_rate=5.0, add_noise=True,
                    noise=preset("consumer-mems"), rng=np.random.default_rng(3),
                    outages=[(20.0, 50.0)], landmarks=kind)


def _map_errors(m, truth):
    idx = np.searchsorted(truth.landmark_id, m.landmark_id)
    return geo.lla_diff_to_ned(m.lla, truth.lla[idx])


def _outage_max(r, log):
    t, e = pos_error_m(r.trajectory, log.truth, with_t=True)
    return np.linalg.norm(e[(t > 20.0) & (t < 50.0)], axis=1).max()


@pytest.fixture(scope="module", params=["range_bearing", "pixel"])
def flight(request):
    return request.param, _flight(request.param)


def test_map_accuracy_and_covariance(flight):
    kind, log = flight
    r = make_estimator("batch").run(log, default_config(), None)
    m = r.landmark_map
    assert m is not None and len(m) == len(log.landmarks_truth)
    d = _map_errors(m, log.landmarks_truth)
    rmse = np.sqrt(np.mean(np.sum(d**2, axis=1)))
    assert rmse < 1.0, rmse
    nees = np.mean(np.sum((d / m.sigma_n) ** 2, axis=1)) / 3
    assert 0.1 < nees < 3.0, nees
    assert m.cov_n.shape == (len(m), 3, 3)
    c = r.diagnostics.counters
    assert c["landmark_obs_thinned"] > 0  # 2 Hz sightings thinned to one per landmark per second
    assert c["landmark_factors"] + c["landmark_obs_thinned"] == len(log.landmarks[0])
    assert c["landmark_obs_untriangulated"] == 0


def test_online_outage_is_better_with_landmarks(flight):
    kind, log = flight
    with_lm = _outage_max(make_estimator("isam2").run(log, _cfg(landmark_min_interval_s=0.0), None), log)
    without = _outage_max(make_estimator("isam2").run(log, _cfg(use_landmarks=False), None), log)
    assert with_lm < 0.3 * without, (with_lm, without)


def test_bad_detections_are_down_weighted():
    log = _flight("range_bearing")
    o = log.landmarks[0]
    vals = o.values.copy()
    bad = np.arange(5, vals.shape[0], 25)
    vals[bad, 0] += 60.0  # 60 m range blunders (120 sigma)
    log_bad = log.replace(landmarks=(LandmarkObs(o.sensor, o.t, o.landmark_id, vals, o.sigma),))
    rms = {}
    for kern in ("none", "cauchy"):
        r = make_estimator("batch").run(log_bad, _cfg(landmark_robust=kern, landmark_min_interval_s=0.0),
                                        None)
        d = _map_errors(r.landmark_map, log.landmarks_truth)
        rms[kern] = np.sqrt(np.mean(np.sum(d**2, axis=1)))
        if kern == "cauchy":
            w = r.diagnostics.series["landmark_kernel_weight"]
            assert np.median(w.values) > 0.5 and np.sort(w.values)[bad.size - 1] < 0.05
    assert rms["cauchy"] < 1.0 and rms["none"] > 2 * rms["cauchy"], rms


def test_pixel_factors_carry_their_own_sigmas_through_shared_noise_models():
    """Pixel factors share one noise model per distinct sigma pair: with two sigma levels in a
    set, each factor's whitened error is its own residual over its own sigmas (Cauchy kernel
    off, so the unwhitened/whitened ratio is the sigma), and only two models are made."""
    log = _flight("pixel")
    o = log.landmarks[0]
    sigma = o.sigma.copy()
    sigma[1::2] *= 3.0  # every other detection three times noisier
    log2 = log.replace(landmarks=(LandmarkObs(o.sensor, o.t, o.landmark_id, o.values, sigma),))
    cfg = _cfg(landmark_robust="none").graph
    lmb = LandmarkBuilder(log2.landmarks, cfg)
    prob = build_problem(log2.without_truth(), cfg, lmb.epochs())
    init, facs = batch_landmarks(prob, lmb)
    assert len(lmb.measurements(0)._models) == 2
    by_factor = {id(f): sigma[i] for (_, _, _, i), f in zip(lmb.sightings, facs)}
    for f in facs[:200]:
        e = f.unwhitenedError(init)
        w = f.whitenedError(init)
        np.testing.assert_allclose(w, e / by_factor[id(f)], rtol=1e-12)
