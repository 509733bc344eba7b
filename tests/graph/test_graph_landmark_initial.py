"""The batch's start-up with landmarks (slamnav/graph/landmark_initial.py): landmarks placed from
the solved navigation graph land on the truth, and the two-stage solve reaches the optimum of
LM on the whole graph from the dead-reckoning guess."""

import gtsam
import numpy as np
import pytest

from graph_simkit import simulate
from slamnav import frames, geo
from slamnav.config import default_config
from slamnav.graph import batch as bt
from slamnav.graph.batch_outliers import without_fixes
from slamnav.graph.estimator import batch_landmarks, make_estimator
from slamnav.graph.keys import L, X
from slamnav.graph.landmark_factors import LandmarkBuilder, landmark_epochs
from slamnav.graph.landmark_initial import landmark_values
from slamnav.graph.problem import build_problem
from slamnav.imu_presets import preset


def _problem(kind, add_noise):
    log = simulate(duration=30.0, rate=100.0, gnss_rate=5.0, add_noise=add_noise,
                   noise=preset("consumer-mems"), rng=np.random.default_rng(8),
                   landmarks=kind)
    cfg = default_config().graph
    lmb = LandmarkBuilder(log.landmarks, cfg)
    prob = build_problem(log.without_truth(), cfg, landmark_epochs(log, cfg))
    init, lm_facs = batch_landmarks(prob, lmb)
    return log, cfg, lmb, prob, init, lm_facs


def _truth_values(log, prob):
    """The true keyframe poses in the problem's frame n0, as gtsam Values."""
    tr = log.truth
    i = np.searchsorted(tr.t, prob.kf_t - 1e-9)
    assert np.allclose(tr.t[i], prob.kf_t, atol=1e-9)
    lla = tr.lla[i]
    R_n0b = prob.frame.R_n0n(lla) @ frames.quat_to_dcm(tr.q_nb[i])
    p_n0 = prob.frame.from_lla(lla)
    vals = gtsam.Values()
    for k in range(prob.n):
        vals.insert(X(k), gtsam.Pose3(gtsam.Rot3(R_n0b[k]), p_n0[k]))
    return vals


@pytest.mark.parametrize("kind", ["range_bearing", "pixel"])
def test_landmarks_placed_from_the_true_trajectory_are_the_true_points(kind):
    """Exact measurements and the true poses: every landmark placed from them (mean of the
    sighted points / intersection of all rays) is the true point; the first-sighting values
    from the dead reckoning are not."""
    log, cfg, lmb, prob, init, _ = _problem(kind, add_noise=False)
    placed = landmark_values(lmb, _truth_values(log, prob), init)
    truth = log.landmarks_truth
    ids = sorted(lmb.initialized)
    assert len(ids) >= 5

    def errors(values):
        lla = prob.frame.to_lla(np.array([values.atPoint3(L(j)) for j in ids]))
        return np.linalg.norm(geo.lla_diff_to_ned(lla, truth.lla[np.searchsorted(truth.landmark_id, ids)]), axis=1)

    e_placed, e_first = errors(placed), errors(init)
    assert e_placed.max() < 1e-3, e_placed.max()
    assert e_first.max() > 10 * e_placed.max()


@pytest.mark.parametrize("kind", ["range_bearing", "pixel"])
def test_two_stage_solve_reaches_the_one_stage_optimum(kind):
    """Noisy flight: batch (navigation graph first, then the whole graph from it) ends at the
    solution of LM on the whole graph from the dead-reckoning guess, within LM's tolerance."""
    log, cfg, lmb, prob, init, lm_facs = _problem(kind, add_noise=True)
    graph = without_fixes(prob.factors + [lm_facs], prob.gnss_records, set())
    one = bt.optimize(graph, init, "CHOLESKY", 100, bt.SolveReport())
    r = make_estimator("batch").run(log, default_config(), None)
    assert r.diagnostics.counters["gnss_outliers"] == 0
    two = prob.frame.to_lla(np.array([one.atPose3(X(k)).translation() for k in range(prob.n)]))
    at = np.searchsorted(r.trajectory.t, prob.kf_t)
    d = np.linalg.norm(geo.lla_diff_to_ned(r.trajectory.lla[at], two), axis=1)
    assert d.max() < 2e-3, d.max()
    m = r.landmark_map
    one_lm = prob.frame.to_lla(np.array([one.atPoint3(L(int(j))) for j in m.landmark_id]))
    assert np.linalg.norm(geo.lla_diff_to_ned(m.lla, one_lm), axis=1).max() < 1e-2
