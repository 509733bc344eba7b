"""Denial maxima: an estimate displaced by a known offset scores that offset."""

import numpy as np
import pytest

from slamnav import geo
from slamnav.eval.denial import denial_maxima
from slamnav.frames import euler_to_quat
from slamnav.types import Trajectory


def test_denial_maxima_recover_a_known_offset():
    t = np.arange(0.0, 10.0, 0.1)
    lla = np.column_stack([np.full(t.size, 0.8), np.full(t.size, 0.15), 300.0 + t])
    q = euler_to_quat(np.column_stack([np.zeros(t.size), np.zeros(t.size), 0.1 * t]))
    truth = Trajectory(t, lla, np.zeros((t.size, 3)), q)
    off = np.where((t > 4.0)[:, None], [3.0, 4.0, -2.0], 0.0)
    est_lla = geo.ned_offset_to_lla(lla, off)
    est_q = euler_to_quat(np.column_stack([np.zeros(t.size), np.zeros(t.size),
                                           0.1 * t + np.radians(0.5) * (t > 4.0)]))
    est = Trajectory(t, est_lla, np.zeros((t.size, 3)), est_q)
    m = denial_maxima(est, truth, 5.0, 9.0)
    assert (m.horizontal_m, m.vertical_m, m.yaw_deg) == pytest.approx((5.0, 2.0, 0.5), abs=1e-6)
    assert denial_maxima(est, truth, 0.0, 3.9).horizontal_m == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="no epoch"):
        denial_maxima(est, truth, 20.0, 30.0)
