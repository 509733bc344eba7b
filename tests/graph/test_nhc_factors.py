"""The car's non-holonomic constraint as a graph factor: the error and its Jacobians against
central differences through gtsam's own retraction."""

import numpy as np
import gtsam

from slamnav.frames import euler_to_dcm
from slamnav.graph.keys import V, X
from slamnav.graph.nhc_factors import nhc_error, nhc_factor


def _values(R, p, v):
    vals = gtsam.Values()
    vals.insert(X(3), gtsam.Pose3(gtsam.Rot3(R), p))
    vals.insert(V(3), v)
    return vals


def test_jacobians_against_central_differences_through_the_retraction():
    R = euler_to_dcm(np.radians([4.0, -7.0, 120.0]))
    p, v = np.array([10.0, -3.0, 2.0]), np.array([-8.0, 11.0, 0.6])
    R_vb = euler_to_dcm(np.radians([1.0, 2.0, -3.0]))
    f = nhc_factor(3, R_vb, 0.1)
    lin = f.linearize(_values(R, p, v))
    A, b = lin.jacobian()
    e0 = nhc_error(R, v, R_vb)[0]
    assert np.allclose(-b * 0.1, e0, atol=1e-12)  # gtsam's b = -whitened error
    num = np.zeros((2, 9))
    h = 1e-6
    for j in range(9):
        d = np.zeros(9)
        d[j] = h
        def e(s):
            pose = gtsam.Pose3(gtsam.Rot3(R), p).retract(s * d[:6])
            return nhc_error(pose.rotation().matrix(), v + s * d[6:], R_vb)[0]
        num[:, j] = (e(1.0) - e(-1.0)) / (2 * h)
    assert np.allclose(A * 0.1, num, atol=1e-7)


def test_a_car_driving_straight_ahead_violates_nothing():
    R = euler_to_dcm(np.radians([0.0, 0.0, 30.0]))
    v = R @ np.array([15.0, 0.0, 0.0])
    e, _, _ = nhc_error(R, v, np.eye(3))
    assert np.allclose(e, 0.0, atol=1e-12)
    e, _, _ = nhc_error(R, R @ np.array([15.0, 0.5, -0.2]), np.eye(3))
    assert np.allclose(e, [0.5, -0.2])
