"""The newest keyframes' full relinearisation after each iSAM2 relinearisation check
(slamnav/graph/isam2_recent.py): exactly the states of the newest ``n`` keyframes are
relinearised, and a landmark is held."""

from __future__ import annotations

import gtsam
import numpy as np

from slamnav.graph.isam2_recent import RecentRelinearization
from slamnav.graph.keys import X

N, SKIP, K = 6, 4, 30
LM = gtsam.symbol("l", 0)


def _keyframe(k: int, rng):
    """Keyframe k of a pose chain (a prior at k = 0, odometry from k-1) whose initial value is
    off by a rotation and translation, so that every relinearisation moves it; at k = 3 a
    landmark with a prior, off by 0.5 m."""
    g, v = gtsam.NonlinearFactorGraph(), gtsam.Values()
    noise = gtsam.noiseModel.Isotropic.Sigma(6, 0.1)
    step = gtsam.Pose3(gtsam.Rot3.Yaw(0.05), np.array([1.0, 0.0, 0.0]))
    truth = gtsam.Pose3()
    for _ in range(k):
        truth = truth.compose(step)
    off = gtsam.Pose3(gtsam.Rot3.Rodrigues(rng.normal(0, 0.05, 3)), rng.normal(0, 0.3, 3))
    v.insert(X(k), truth.compose(off))
    if k == 0:
        g.add(gtsam.PriorFactorPose3(X(0), truth, noise))
    else:
        g.add(gtsam.BetweenFactorPose3(X(k - 1), X(k), step, noise))
    if k == 3:
        v.insert(LM, np.array([3.0, 2.0, 0.0]))
        g.add(gtsam.PriorFactorPoint3(LM, np.array([3.0, 2.0, 0.5]),
                                      gtsam.noiseModel.Isotropic.Sigma(3, 1.0)))
    return g, v


def test_exactly_the_newest_keyframes_are_relinearised_at_the_checks():
    rng = np.random.default_rng(1)
    params = gtsam.ISAM2Params()
    params.relinearizeSkip = SKIP
    params.setRelinearizeThreshold(1e9)  # the thresholded check relinearises nothing
    isam = gtsam.ISAM2(params)
    rr = RecentRelinearization(N, SKIP)
    checks = []
    for k in range(K):
        g, v = _keyframe(k, rng)
        rr.add(v)
        isam.update(g, v)
        if rr.due():
            before = gtsam.Values(isam.getLinearizationPoint())
            rr.update(isam)
            after = gtsam.Values(isam.getLinearizationPoint())
            moved = {j for j in range(k + 1)
                     if not before.atPose3(X(j)).equals(after.atPose3(X(j)), 1e-12)}
            checks.append(k)
            assert moved == set(range(max(0, k + 1 - N), k + 1))
            if k >= 3:  # the landmark is held, though its estimate is 0.5 m from it
                assert np.array_equal(before.atPoint3(LM), after.atPoint3(LM))
                est = isam.calculateEstimate().atPoint3(LM)
                assert abs(est[2] - after.atPoint3(LM)[2]) > 0.4
    # a check every SKIP updates, the extra ones counted
    assert checks[0] == SKIP - 1 and len(checks) >= K // SKIP - 1
    assert rr.calls == K + len(checks)


def test_the_heading_sigma_is_the_spread_of_the_navigation_frame_yaw():
    """observe() takes gtsam's body-frame attitude covariance to the navigation frame: against
    the spread of the vertical axis of Log(R Exp(d) R^T) over samples d of that covariance."""
    rng = np.random.default_rng(2)
    R_nb = gtsam.Rot3.RzRyRx(0.3, -0.4, 1.2)
    A = rng.normal(0.0, 0.05, (3, 3))
    cov_theta_b = A @ A.T + np.diag([1e-4, 4e-4, 9e-4])
    rr = RecentRelinearization(N, SKIP, heading_sigma_max_rad=0.01)
    rr.observe(R_nb.matrix(), cov_theta_b)
    d_b = rng.multivariate_normal(np.zeros(3), cov_theta_b, size=20000)
    yaw_n = [gtsam.Rot3.Logmap(R_nb.compose(gtsam.Rot3.Expmap(d)).compose(R_nb.inverse()))[2]
             for d in d_b]
    assert abs(rr.heading_sigma_rad / np.std(yaw_n) - 1.0) < 0.03


def test_the_extra_update_runs_only_while_the_heading_is_weakly_observed():
    """Before the first covariance epoch and while the heading 1-sigma is above the gate, each
    relinearisation check carries the extra update; below it, none."""
    rng = np.random.default_rng(3)
    params = gtsam.ISAM2Params()
    params.relinearizeSkip = SKIP
    params.setRelinearizeThreshold(1e9)
    isam = gtsam.ISAM2(params)
    gate = 0.02
    rr = RecentRelinearization(N, SKIP, heading_sigma_max_rad=gate)
    sigma_at = {10: 0.5 * gate, 20: 2.0 * gate}  # heading observed at 10, lost again at 20
    ran, gated = [], []
    for k in range(K):
        if k in sigma_at:
            rr.observe(np.eye(3), np.diag([1e-6, 1e-6, sigma_at[k] ** 2]))
        g, v = _keyframe(k, rng)
        rr.add(v)
        isam.update(g, v)
        if rr.due():
            rr.update(isam)
            ran.append(k)
        elif rr.calls % SKIP == 0:  # a relinearisation check without the extra update
            gated.append(k)
    assert any(k < 10 for k in ran) and any(k >= 20 for k in ran)
    assert gated and all(10 <= k < 20 for k in gated) and all(k < 10 or k >= 20 for k in ran)
    assert rr.extra == len(ran) and rr.calls == K + len(ran)
