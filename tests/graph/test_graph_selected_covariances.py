"""Covariances of selected variables in one top-down pass over the Bayes tree
(slamnav/graph/covariance.py) against gtsam's own ``Marginals`` queries on a landmark graph
(dense separators, thousands of cliques), on a plain trajectory graph and on one with the
estimated IMU scale factors / misalignments (whose last bias shares no factor with its pose);
Cholesky and QR."""

import dataclasses

import gtsam
import numpy as np
import pytest

from graph_simkit import simulate
from slamnav.config import default_config
from slamnav.graph import batch as bt
from slamnav.graph.batch_outliers import without_fixes
from slamnav.graph.covariance import SelectedMarginals, selected_covariances
from slamnav.graph.estimator import batch_landmarks
from slamnav.graph.keys import B, V, X
from slamnav.graph.landmark_factors import LandmarkBuilder, landmark_epochs
from slamnav.graph.problem import build_problem
from slamnav.imu_presets import preset


def _solved(landmarks, calibration=False):
    log = simulate(duration=25.0, rate=100.0, gnss_rate=5.0, add_noise=True,
                   noise=preset("consumer-mems"), rng=np.random.default_rng(5),
                   outages=[(8.0, 20.0)], landmarks=landmarks).without_truth()
    cfg = dataclasses.replace(default_config().graph, estimate_imu_scale_misalignment=calibration)
    lmb = LandmarkBuilder(log.landmarks, cfg) if landmarks else None
    prob = build_problem(log, cfg, landmark_epochs(log, cfg) if lmb else None)
    init, lm_facs = batch_landmarks(prob, lmb)
    graph = without_fixes(prob.factors + [lm_facs], prob.gnss_records, set())
    res = bt.optimize(graph, init, "CHOLESKY", 30, bt.SolveReport())
    return prob, lmb, graph, res


@pytest.fixture(scope="module", params=[(None, False), ("range_bearing", False), (None, True)],
                ids=["plain", "landmarks", "calibration"])
def solved(request):
    return _solved(*request.param)


@pytest.mark.parametrize("factorization", ["CHOLESKY", "QR"])
def test_blocks_equal_gtsam_marginals(solved, factorization):
    prob, lmb, graph, res = solved
    idx = np.array([0, prob.n // 3, prob.n // 2, prob.n - 1])
    lm_keys = lmb.landmark_keys(res) if lmb is not None else []
    if lmb is not None:
        assert len(lm_keys) >= 5
    groups = bt.covariance_groups(idx, lm_keys)
    # every group the outputs read lies in one clique: no fallback elimination by gtsam
    assert all(c is not None for c in selected_covariances(graph, res, groups, factorization))
    sel = SelectedMarginals(graph, res, groups, factorization)
    ref = gtsam.Marginals(graph, res)
    for k in idx:
        k = int(k)
        want = ref.jointMarginalCovariance(gtsam.KeyVector([X(k), V(k)])).fullMatrix()
        got = sel.jointMarginalCovariance(gtsam.KeyVector([X(k), V(k)])).fullMatrix()
        # atol 1e-10 of the largest entry: a near-zero cross term (-8.3e-9 of a 8e-3 block)
        # differs by 2.4e-14 between the two eliminations at LM's solution (float64 round-off)
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-10 * np.abs(want).max())
        want_b = ref.marginalCovariance(B(k))
        np.testing.assert_allclose(sel.marginalCovariance(B(k)), want_b, rtol=1e-6,
                                   atol=1e-10 * np.abs(want_b).max())
        # a sub-group of a computed group, in another key order
        np.testing.assert_allclose(sel.jointMarginalCovariance([V(k), X(k)]).fullMatrix(),
                                   ref.jointMarginalCovariance(gtsam.KeyVector([V(k), X(k)])).fullMatrix(),
                                   rtol=1e-6, atol=1e-12 * np.abs(want).max())
    for key in lm_keys[:: max(1, len(lm_keys) // 15)]:
        want = ref.marginalCovariance(key)
        np.testing.assert_allclose(sel.marginalCovariance(key), want, rtol=1e-6,
                                   atol=1e-12 * np.abs(want).max())


def test_only_the_requested_blocks_are_answered(solved):
    prob, _, graph, res = solved
    sel = SelectedMarginals(graph, res, bt.covariance_groups(np.array([2])))
    assert sel.marginalCovariance(B(2)).shape == (6, 6)
    with pytest.raises(KeyError, match="key"):
        sel.marginalCovariance(X(3))


def test_batch_map_sigmas_come_from_the_selected_blocks():
    prob, lmb, graph, res = _solved("range_bearing")
    marg = bt.marginals(graph, res, "CHOLESKY", bt.SolveReport(),
                        bt.covariance_groups(np.array([0]), lmb.landmark_keys(res)))
    m = lmb.landmark_map(res, marg, prob.frame)
    ref = lmb.landmark_map(res, gtsam.Marginals(graph, res), prob.frame)
    np.testing.assert_allclose(m.sigma_n, ref.sigma_n, rtol=1e-6)


def test_the_pass_gathers_rows_and_columns_as_fancy_indexing_does():
    """The pass's index helpers: the rows of keys in a laid-out matrix (runs of each key's
    dimensions, any key order) and the gathered block (a slice when contiguous, a copy unless
    asked for a view) against numpy's ``ix_`` indexing."""
    from slamnav.graph import covariance as cv
    dims = {10: 6, 11: 3, 12: 6, 13: 3}
    where = cv._offsets([10, 11, 12, 13], dims)
    np.testing.assert_array_equal(cv._positions(where, [12, 10]), list(range(9, 15)) + list(range(6)))
    S = np.random.default_rng(2).normal(size=(18, 18))
    for keys in ([12, 10], [11, 12], [13], [10, 11, 12, 13]):
        idx = cv._positions(where, keys)
        got = cv._gather(S, idx)
        np.testing.assert_array_equal(got, S[np.ix_(idx, idx)])
        assert not np.shares_memory(got, S)
    idx = cv._positions(where, [11, 12])
    assert np.shares_memory(cv._gather(S, idx, copy=False), S)
