"""The lever-arm model: the antenna velocity offset is the time derivative of the antenna
position offset under the body's rotation (central difference of R(t) l_b with
R(t) = R0 Exp(omega t)); the graph's and the EKF's GNSS models use this one function."""

import numpy as np

from slamnav import frames
from slamnav.ins.lever_arm import antenna_offset_n, antenna_velocity_offset_n


def test_velocity_offset_is_the_derivative_of_the_position_offset(rng):
    for _ in range(5):
        R0 = frames.so3_exp(rng.normal(size=3))
        w_b, l_b = rng.normal(size=3) * 0.5, rng.normal(size=3)
        h = 1e-6
        d = (antenna_offset_n(R0 @ frames.so3_exp(w_b * h), l_b)
             - antenna_offset_n(R0 @ frames.so3_exp(-w_b * h), l_b)) / (2 * h)
        np.testing.assert_allclose(antenna_velocity_offset_n(R0, w_b, l_b), d, rtol=1e-7, atol=1e-9)


def test_the_graph_and_the_ekf_share_it(rng):
    from slamnav.ekf import measurements
    from slamnav.graph import factors
    assert factors.lever_arm_velocity_n0 is antenna_velocity_offset_n
    assert measurements.antenna_velocity_offset_n is antenna_velocity_offset_n


def test_cross3_is_numpys_cross_bit_for_bit():
    from slamnav.ins.lever_arm import cross3
    rng = np.random.default_rng(5)
    for _ in range(200):
        a, b = rng.normal(size=3) * 10.0 ** rng.integers(-8, 8), rng.normal(size=3)
        assert np.array_equal(cross3(a, b), np.cross(a, b))
