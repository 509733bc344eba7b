"""The graph's initial values in a GNSS denial from the air data (slamnav/graph/air_initial.py),
against the simulator's truth: the zero-bias dead reckoning ends kilometres off, the air-data
navigation (compass heading, baro height, airspeed + the wind learnt under GNSS) stays close."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.eval.denial import denial_maxima
from slamnav.frames import euler_to_dcm
from slamnav.graph.air_initial import air_velocity_ne
from slamnav.graph.estimator import make_estimator
from slamnav.graph.problem import build_problem
from slamnav.resources import shipped_path
from slamnav.sensor_selection import without_sensors

DENIAL = (60.0, 180.0)


@pytest.mark.parametrize("euler_deg,u,w", [((0.0, 0.0, 30.0), 24.0, 0.0),
                                           ((35.0, 4.0, -120.0), 22.0, 1.5),
                                           ((-20.0, -6.0, 200.0), 28.0, -2.0)])
def test_air_velocity_is_the_zero_sideslip_velocity(euler_deg, u, w):
    R_nb = euler_to_dcm(np.radians(euler_deg))
    a_n = R_nb @ np.array([u, 0.0, w])  # body velocity without a y component: no sideslip
    got = air_velocity_ne(R_nb, float(np.linalg.norm(a_n)), float(a_n[2]))
    assert got == pytest.approx(a_n[:2], abs=1e-9)


def test_air_velocity_refuses_a_climb_faster_than_the_airspeed():
    assert air_velocity_ne(np.eye(3), 10.0, -12.0) is None


@lru_cache(maxsize=1)
def _denial_log():
    from slamnav.sim import loads_scenario, simulate
    txt = shipped_path("gnss_denied.toml").read_text().replace(
        "outages = [[200.0, 380.05]]", f"outages = [[{DENIAL[0]}, {DENIAL[1]}]]")
    return simulate(loads_scenario(txt), seed=1, duration_s=DENIAL[1])


def _initial_errors(log, aircraft):
    """Max horizontal and vertical error (m) of the keyframes' initial positions in the denial."""
    prob = build_problem(log.without_truth(), SlamnavConfig().graph, aircraft=aircraft)
    truth = log.truth
    k = np.clip(np.searchsorted(truth.t, prob.kf_t - 1e-9), 0, truth.t.size - 1)
    m = (prob.kf_t >= DENIAL[0]) & (prob.kf_t <= DENIAL[1])
    lla = np.array([prob.frame.to_lla(p) for p in prob.init_p[m]])
    ref = truth.lla[k][m][0]
    d = geo.lla_to_ned(lla, ref) - geo.lla_to_ned(truth.lla[k][m], ref)
    return float(np.hypot(d[:, 0], d[:, 1]).max()), float(np.abs(d[:, 2]).max())


def test_initial_values_in_the_denial_follow_the_air_data():
    log = _denial_log()
    air = SlamnavConfig().aircraft
    h_dr, v_dr = _initial_errors(without_sensors(log, ("baro", "mag", "airspeed")), air)
    h_air, v_air = _initial_errors(log, air)
    assert h_dr > 1000.0 and v_dr > 10.0, (h_dr, v_dr)  # the zero-bias dead reckoning
    # 120 s at 24 m/s: within about 1.5 m/s of the ground velocity on average (the gusts, the
    # wind learnt at the dead-reckoned attitude), the height within a few baro noise sigmas
    assert h_air < 0.1 * h_dr and h_air < 200.0, (h_air, h_dr)
    assert v_air < 3.0, v_air


def test_without_aircraft_settings_the_dead_reckoning_is_kept():
    log = _denial_log()
    a = build_problem(log.without_truth(), SlamnavConfig().graph)
    b = build_problem(without_sensors(log, ("baro", "mag", "airspeed")).without_truth(),
                      SlamnavConfig().graph, aircraft=SlamnavConfig().aircraft)
    np.testing.assert_array_equal(a.init_p, b.init_p)
    np.testing.assert_array_equal(a.init_R, b.init_R)


def test_batch_from_the_air_data_meets_the_bar_in_the_denial():
    """From the dead reckoning, LM ended at 265 m / 1.2° yaw / 2.0 m vertical here (16
    iterations); from the air data at 7 m / 0.7° / 0.15 m (4)."""
    log = _denial_log()
    res = make_estimator("batch").run(log.without_truth(), SlamnavConfig())
    m = denial_maxima(res.trajectory, log.truth, *DENIAL)
    # the bar of docs/aircraft.md (vertical <= 3 m, yaw <= 1 deg); horizontal: under 2 % of
    # the 2.9 km flown in the denial
    assert m.vertical_m <= 3.0 and m.yaw_deg <= 1.0 and m.horizontal_m < 60.0, m
