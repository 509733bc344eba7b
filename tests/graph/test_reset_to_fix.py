"""The reset-to-fix rule shared by the offline dead reckoning and the live keyframes
(slamnav/graph/gnss.py reset_to_fix): against positions and velocities worked out by hand."""

import numpy as np
import pytest

from slamnav.frames import euler_to_dcm
from slamnav.graph.gnss import MAX_DIFF_S, reset_to_fix

R = euler_to_dcm(np.array([0.0, 0.0, np.pi / 2]))  # heading east: body x = n0 y
ARM_B = np.array([1.0, 0.0, -0.5])  # antenna 1 m forward, 0.5 m up
P_ANT = np.array([10.0, 20.0, -3.0])
V_DR = np.array([0.1, 0.2, 0.3])


def test_position_is_the_body_origin_under_the_antenna():
    p, _ = reset_to_fix(R, V_DR, 5.0, P_ANT, ARM_B, None, None)
    # forward is +y (east) in n0, up is -z: the origin 1 m west of and 0.5 m below the antenna
    assert p == pytest.approx([10.0, 19.0, -2.5])


def test_velocity_from_the_fix_wins():
    v_fix = np.array([0.0, 12.0, 0.0])
    _, v = reset_to_fix(R, V_DR, 5.0, P_ANT, ARM_B, v_fix, (4.0, P_ANT - 1.0))
    assert v == pytest.approx(v_fix)


def test_mean_velocity_since_the_previous_fix():
    prev = (3.0, P_ANT - np.array([4.0, -2.0, 1.0]))
    _, v = reset_to_fix(R, V_DR, 5.0, P_ANT, ARM_B, None, prev)
    assert v == pytest.approx([2.0, -1.0, 0.5])  # 2 s for the displacement


def test_without_a_recent_previous_fix_the_dead_reckoned_velocity_stays():
    assert reset_to_fix(R, V_DR, 5.0, P_ANT, ARM_B, None, None)[1] is V_DR
    old = (5.0 - MAX_DIFF_S - 0.1, P_ANT - 1.0)
    assert reset_to_fix(R, V_DR, 5.0, P_ANT, ARM_B, None, old)[1] is V_DR
    edge = (5.0 - MAX_DIFF_S, P_ANT - MAX_DIFF_S)
    assert reset_to_fix(R, V_DR, 5.0, P_ANT, ARM_B, None, edge)[1] == pytest.approx([1.0, 1.0, 1.0])
