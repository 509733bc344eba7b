"""Smoothed covariances at covariance epochs: thinned to ``covariance_interval_s``; isam2's
smoothed marginals come from its own Bayes tree and must agree with ``gtsam.Marginals`` of the
batch solution of the same graph; the single [x, v, b] joint query equals gtsam's separate
queries."""

import dataclasses

import gtsam
import numpy as np
import pytest

from graph_simkit import simulate
from slamnav.config import default_config
from slamnav.graph import batch as bt
from slamnav.graph.estimator import make_estimator
from slamnav.graph.keys import B, V, X
from slamnav.graph.problem import build_problem
from slamnav.imu_presets import preset


def _cfg(**graph):
    c = default_config()
    return dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph))


@pytest.fixture(scope="module")
def flight():
    return simulate(duration=40.0, rate=100.0, gnss_rate=5.0, add_noise=True,
                    noise=preset("industrial-mems"), rng=np.random.default_rng(3),
                    outages=[(15.0, 27.0)])


@pytest.fixture(scope="module")
def runs(flight):
    return {name: make_estimator(name).run(flight, _cfg(covariance_interval_s=1.0), None)
            for name in ("batch", "isam2")}


def test_covariance_epochs_are_thinned_to_the_interval(runs):
    for tr in (runs["batch"].trajectory, runs["isam2"].extra_trajectories["smoothed"]):
        d = np.diff(tr.cov_t)
        assert d[:-1].min() >= 1.0 - 1e-9
        assert d.max() < 1.0 + 0.25 + 1e-9  # at most one keyframe interval beyond it
        assert tr.cov_t[-1] == pytest.approx(tr.t[-1])  # the last keyframe always has one


def test_isam2_tree_marginals_match_batch_marginals(runs):
    """Same graph, two solvers: LM + gtsam.Marginals (Cholesky) vs the iSAM2 QR Bayes tree
    after its final relinearisations. Sigmas grow inside the outage; they agree."""
    b, s = runs["batch"].trajectory, runs["isam2"].extra_trajectories["smoothed"]
    np.testing.assert_allclose(s.cov_t, b.cov_t)
    sb = np.sqrt(np.diagonal(b.nav_cov, axis1=1, axis2=2))
    ss = np.sqrt(np.diagonal(s.nav_cov, axis1=1, axis2=2))
    assert sb[:, :3].max() > 2.0 * sb[:, :3].min()  # the outage is in the test
    np.testing.assert_allclose(ss, sb, rtol=1e-3)
    # the pose-velocity cross-covariance is kept in the smoothed outputs
    corr = b.nav_cov[:, 0, 3] / (sb[:, 0] * sb[:, 3])
    corr_s = s.nav_cov[:, 0, 3] / (ss[:, 0] * ss[:, 3])
    assert np.abs(corr).max() > 0.3
    np.testing.assert_allclose(corr_s, corr, atol=1e-3)


def test_every_keyframe_when_interval_zero_and_thinning_selects_the_same_values(flight, runs):
    r0 = make_estimator("batch").run(flight, _cfg(covariance_interval_s=0.0), None)
    t0, t1 = r0.trajectory, runs["batch"].trajectory
    assert t0.cov_t.size == r0.diagnostics.counters["keyframes"]
    idx = np.searchsorted(t0.cov_t, t1.cov_t)
    np.testing.assert_allclose(t0.cov_t[idx], t1.cov_t)
    np.testing.assert_allclose(t0.nav_cov[idx], t1.nav_cov, rtol=1e-9, atol=1e-15)


def test_joint_xvb_query_equals_separate_queries(flight):
    cfg = default_config().graph
    prob = build_problem(flight.without_truth(), cfg)
    graph = gtsam.NonlinearFactorGraph()
    for fs in prob.factors:
        for f in fs:
            graph.add(f)
    res = bt.optimize(graph, prob.initial_values(), "CHOLESKY", 30, bt.SolveReport())
    marg = gtsam.Marginals(graph, res)
    idx = np.array([0, 40, 80, prob.n - 1])
    st = bt.extract_states(res, prob.kf_t, marg, idx, bt.SolveReport(), graph, joint=True)
    for i, k in enumerate(idx):
        k = int(k)
        xv = marg.jointMarginalCovariance(gtsam.KeyVector([X(k), V(k)])).fullMatrix()
        np.testing.assert_allclose(st.cov_xv[i], xv, rtol=1e-7, atol=1e-14)
        np.testing.assert_allclose(st.cov_b[i], marg.marginalCovariance(B(k)), rtol=1e-7, atol=1e-16)
