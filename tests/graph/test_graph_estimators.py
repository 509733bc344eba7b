"""The three GTSAM estimators on a small independent simulation (graph_simkit): noiseless
accuracy, robustness to GNSS spikes, iSAM2 smoothed == batch, outage bridging, Earth model."""

import dataclasses

import gtsam
import numpy as np
import pytest

from graph_simkit import pos_error_m, simulate
from slamnav import frames
from slamnav.config import default_config
from slamnav.errors import EstimatorError, UnknownEstimatorError
from slamnav.graph import batch as bt
from slamnav.graph.estimator import make_estimator
from slamnav.graph.keys import L, X
from slamnav.imu_presets import preset
from slamnav.types import GnssFixes


def _cfg(**graph):
    c = default_config()
    return dataclasses.replace(c, graph=dataclasses.replace(c.graph, **graph))


def _att_err_deg(tr, truth, t_from=-1.0):
    idx = np.clip(np.searchsorted(truth.t, tr.t), 0, truth.t.size - 1)
    ok = (np.abs(truth.t[idx] - tr.t) < 1e-6) & (tr.t >= t_from)
    return np.degrees(np.abs(frames.attitude_error_n(tr.R_nb[ok], truth.R_nb[idx[ok]])))


@pytest.fixture(scope="module")
def noiseless():
    return simulate(duration=40.0, rate=100.0, gnss_rate=5.0)


@pytest.fixture(scope="module")
def noisy():
    return simulate(duration=60.0, rate=100.0, gnss_rate=5.0, add_noise=True,
                    noise=preset("industrial-mems"), rng=np.random.default_rng(11),
                    outages=[(25.0, 45.0)])


@pytest.mark.parametrize("name", ["batch", "isam2", "fixed-lag"])
def test_noiseless_flight_near_zero_error(noiseless, name):
    r = make_estimator(name).run(noiseless, default_config(), None)
    tr = r.trajectory
    assert tr.t[0] == pytest.approx(0.0) and tr.t[-1] == pytest.approx(40.0)
    assert len(tr) >= 3999  # IMU rate
    # smoothed solutions: everywhere; online ones once the start-up heading has converged
    best = tr if name == "batch" else r.extra_trajectories.get("smoothed", tr)
    t_from = -1.0 if name != "fixed-lag" else 10.0
    assert np.abs(pos_error_m(best, noiseless.truth)).max() < 0.03
    assert _att_err_deg(best, noiseless.truth, t_from).max() < (0.04 if name != "fixed-lag" else 0.1)
    t, e = pos_error_m(tr, noiseless.truth, with_t=True)
    assert np.abs(e[t > 10.0]).max() < 0.05
    assert _att_err_deg(tr, noiseless.truth, 10.0).max() < (0.1 if name == "batch" else 0.5)
    if name == "batch":
        assert tr.nav_cov is not None and tr.nav_cov.shape[1:] == (9, 9)
        assert r.diagnostics.values["factorization"] == "CHOLESKY"
    else:
        lat = r.diagnostics.latencies_s
        assert lat is not None and lat.size == r.diagnostics.counters["keyframes"]


def test_earth_rate_and_gravity_model_matter(noiseless):
    """Without the Earth's rotation in the preintegration (``graph.earth_rotation = false``) the
    same noiseless flight is solved worse: the per-interval Earth model is what makes it
    near-exact."""
    base = np.abs(pos_error_m(make_estimator("batch").run(noiseless, default_config(), None)
                              .trajectory, noiseless.truth)).max()
    e_nocor = np.abs(pos_error_m(make_estimator("batch").run(noiseless, _cfg(earth_rotation=False), None)
                                 .trajectory, noiseless.truth)).max()
    assert e_nocor > 1.5 * base


def test_gnss_spikes_do_not_pull_the_solution(noisy):
    g = noisy.gnss
    lla = g.lla.copy()
    bad = np.array([20, 60, 61, 100, 180])
    lla[bad, 2] += 40.0  # 40 m height spikes
    lla[bad, 0] += 30.0 / 6.37e6
    spiky = noisy.replace(gnss=GnssFixes(g.t, lla, g.pos_sigma_n, g.vel_n, g.vel_sigma_n, g.quality))
    err = {}
    for kern in ("none", "huber"):  # the kernel alone: outlier removal off
        r = make_estimator("batch").run(spiky, _cfg(gnss_robust=kern, use_gnss_velocity=False,
                                                    gnss_gate_prob=0.0), None)
        err[kern] = np.abs(pos_error_m(r.trajectory, noisy.truth)).max()
        if kern == "huber":
            w = r.diagnostics.series["gnss_kernel_weight"]
            spike_t = g.t[bad]
            ws = w.values[np.isin(np.round(w.t, 6), np.round(spike_t, 6))]
            assert ws.size and ws.max() < 0.1  # the spikes are down-weighted
            assert np.median(w.values) == 1.0
            assert r.diagnostics.counters["gnss_downweighted"] >= bad.size
            assert r.diagnostics.counters["gnss_outliers"] == 0
    assert err["huber"] < 0.5
    assert err["none"] > 2.0 * err["huber"]
    # outlier removal (default on) without any kernel: exactly the spikes in the graph (12.2 s
    # is closer than keyframe_dt_s to 12.0 s: unused) are taken out
    r = make_estimator("batch").run(spiky, _cfg(gnss_robust="none", use_gnss_velocity=False), None)
    rej = r.diagnostics.series["gnss_outlier_rejected"]
    in_graph = np.round(g.t[bad][np.isin(np.round(g.t[bad], 6), np.round(rej.t, 6))], 6)
    assert in_graph.size == bad.size - 1
    assert r.diagnostics.counters["gnss_outliers"] == in_graph.size
    np.testing.assert_array_equal(np.round(rej.t[rej.values > 0.5], 6), in_graph)
    assert np.abs(pos_error_m(r.trajectory, noisy.truth)).max() <= err["huber"]


def test_isam2_smoothed_matches_batch_and_outage_is_bridged(noisy):
    cfg = default_config()
    rb = make_estimator("batch").run(noisy, cfg, None)
    ri = make_estimator("isam2").run(noisy, cfg, None)
    t, eb = pos_error_m(rb.trajectory, noisy.truth, with_t=True)
    es = pos_error_m(ri.extra_trajectories["smoothed"], noisy.truth)
    ec = pos_error_m(ri.trajectory, noisy.truth)
    d = np.abs(eb - es).max()
    assert d < 0.05, d
    inside = (t > 25.0) & (t < 45.0)
    out_b = np.linalg.norm(eb[inside], axis=1).max()
    out_c = np.linalg.norm(ec[inside], axis=1).max()
    assert out_b < out_c  # smoothing beats the causal estimate inside the outage
    assert out_b < 0.3
    # the batch sigmas grow inside the outage and are consistent with the errors
    tt = rb.trajectory.t
    sd = rb.trajectory.pos_sigma_n[np.isin(np.round(tt, 6), np.round(t, 6))]
    assert sd.shape == eb.shape
    assert sd[inside].max() > 1.3 * sd[~inside].max()
    nees = np.mean(np.sum((eb / sd) ** 2, axis=1))
    assert 0.2 < nees / 3 < 3.0


def test_underconstrained_graph_raises_naming_the_variable():
    g = gtsam.NonlinearFactorGraph()
    g.add(gtsam.PriorFactorPose3(X(0), gtsam.Pose3(), gtsam.noiseModel.Isotropic.Sigma(6, 0.1)))
    g.add(gtsam.BearingFactor3D(X(0), L(7), gtsam.Unit3(np.array([1.0, 0, 0])),
                                gtsam.noiseModel.Isotropic.Sigma(2, 0.01)))
    v = gtsam.Values()
    v.insert(X(0), gtsam.Pose3())
    v.insert(L(7), np.array([10.0, 0.0, 0.0]))
    rep = bt.SolveReport()
    # LM "succeeds" on the under-constrained graph (its damping regularises it) ...
    res = bt.optimize(g, v, "CHOLESKY", 10, rep)
    assert res.exists(L(7))
    # ... and the marginals are where it shows: reported, not raised
    assert bt.marginals(g, res, "CHOLESKY", rep) is None
    assert "l7" in rep.unobservable


def test_unknown_name_and_no_gnss(noiseless):
    with pytest.raises(UnknownEstimatorError):
        make_estimator("ekf")
    with pytest.raises(EstimatorError, match="GNSS"):
        make_estimator("batch").run(noiseless.replace(gnss=None), default_config(), None)
