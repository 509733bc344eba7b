"""The batch smoother never returns an unconverged initial guess silently."""

import logging

import gtsam
import numpy as np
import pytest

from slamnav.errors import EstimatorError
from slamnav.graph import batch as bt


def _prior_graph(mean, sigma):
    g = gtsam.NonlinearFactorGraph()
    g.add(gtsam.PriorFactorPoint3(1, gtsam.Point3(*mean), gtsam.noiseModel.Isotropic.Sigma(3, sigma)))
    return g


def test_residual_dims_counts_every_factor():
    g = _prior_graph([0, 0, 0], 1.0)
    g.add(gtsam.PriorFactorPose3(2, gtsam.Pose3(), gtsam.noiseModel.Isotropic.Sigma(6, 1.0)))
    assert bt.residual_dims(g) == 9


def test_initial_guess_at_the_optimum_is_accepted():
    """0 iterations is right when the initial guess already fits: LM has nothing to do."""
    g = _prior_graph([1.0, 2.0, 3.0], 0.1)
    init = gtsam.Values()
    init.insert(1, gtsam.Point3(1.0, 2.0, 3.0))
    rep = bt.SolveReport()
    res = bt.optimize(g, init, "CHOLESKY", 50, rep)
    assert rep.iterations == 0 and rep.final_error == 0.0
    np.testing.assert_allclose(res.atPoint3(1), [1, 2, 3])


def test_unmoved_guess_that_does_not_fit_is_refused():
    # 100 residuals at 10 sigma each: 2 * error / dims = 100 per residual; above the limit
    with pytest.raises(EstimatorError, match="could not improve its initial guess"):
        bt.check_converged(0, 5.1e3, 5.1e3, 100, False, bt.SolveReport())
    bt.check_converged(0, 40.0, 40.0, 100, False, bt.SolveReport())  # 0.8 per residual: fits


def _pose_problem():
    g = gtsam.NonlinearFactorGraph()
    g.add(gtsam.PriorFactorPose3(1, gtsam.Pose3(gtsam.Rot3.Ypr(0.3, -0.2, 0.1), gtsam.Point3(5, 0, 0)),
                                 gtsam.noiseModel.Isotropic.Sigma(6, 1e-3)))
    init = gtsam.Values()
    init.insert(1, gtsam.Pose3(gtsam.Rot3.Ypr(2.9, 1.2, -2.5), gtsam.Point3(1e3, -1e3, 1e3)))
    return g, init


def test_iteration_limit_is_reported(caplog):
    """A far initial rotation (nonlinear) with 1 iteration allowed: LM stops while improving."""
    g, init = _pose_problem()
    rep = bt.SolveReport()
    with caplog.at_level(logging.WARNING):
        bt.optimize(g, init, "CHOLESKY", 1, rep)
    assert rep.iterations == 1
    assert "iteration limit (1) before converging" in caplog.text
    assert any("iteration limit" in e for e in rep.events)


def test_converged_at_the_limit_is_not_reported(caplog):
    """A linear problem is solved by its first step: stopping there is convergence."""
    g = _prior_graph([5.0, 0.0, 0.0], 1e-3)
    init = gtsam.Values()
    init.insert(1, gtsam.Point3(1e3, -1e3, 1e3))
    rep = bt.SolveReport()
    with caplog.at_level(logging.WARNING):
        res = bt.optimize(g, init, "CHOLESKY", 1, rep)
    np.testing.assert_allclose(res.atPoint3(1), [5, 0, 0], atol=1e-3)
    assert "iteration limit" not in caplog.text and not rep.events
