"""Barometer, magnetometer, pitot and wind models of the simulator, against independent
expectations: the truth they were drawn from, the WMM's published declination, a ramp's
steady-state lag, and the kinematics of the wind."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_kit import scenario_from

from slamnav.errors import ConfigError
from slamnav.frames import quat_to_dcm
from slamnav.sim import simulate
from slamnav.sim.baro import first_order_lag

SEGMENTS = """
[[segment]]
kind = "straight"
duration_s = 20.0
[[segment]]
kind = "turn"
turn_deg = 180.0
radius_m = 300.0
[[segment]]
kind = "straight"
duration_s = 10.0
"""
SENSORS = """
[baro]
preset = "ms5611"
[mag]
preset = "rm3100"
[airspeed]
preset = "ms4525do"
[wind]
north_mps = 5.0
east_mps = -3.0
gust_sigma_mps = 0.5
"""


@pytest.fixture(scope="module")
def flight():
    return simulate(scenario_from(SEGMENTS, SENSORS), seed=3)


def test_first_order_lag_of_a_ramp_trails_by_tau():
    t = np.arange(0.0, 5.0, 0.04)
    y = first_order_lag(t, 2.0 * t, 0.1)
    late = t > 1.5  # after 15 time constants the lag of a ramp r is r tau
    assert np.allclose(2.0 * t[late] - y[late], 0.2, atol=1e-6)


def test_baro_is_truth_plus_the_drawn_offset_and_noise(flight):
    b, tr = flight.baro, flight.imu_errors_truth["baro"]
    h = np.interp(b.t, flight.truth.t, flight.truth.lla[:, 2])
    bias = np.interp(b.t, tr["bias_t_s"], tr["bias_m"])
    resid = b.height_m - h - bias
    assert abs(resid.mean()) < 0.05 and resid.std() == pytest.approx(0.3, rel=0.1)
    assert abs(tr["bias_m"][0]) > 0.1  # a turn-on offset was drawn (20 m 1-sigma)


def test_magnetometer_gives_the_heading_with_the_wmm_declination(flight):
    m = flight.mag
    k = np.searchsorted(flight.truth.t, m.t)
    R_nb = quat_to_dcm(flight.truth.q_nb[k])
    m_level = np.einsum("nij,nj->ni", R_nb, m.field_b)  # the measured field in NED axes
    decl = math.degrees(math.atan2(m_level[:, 1].mean(), m_level[:, 0].mean()))
    # WMM2025 at 48.0 N 11.0 E, 0.5 km, 2025.5: about 3.9 deg east (NOAA calculator)
    assert decl == pytest.approx(3.9, abs=0.4)
    assert np.linalg.norm(m.field_b, axis=1).mean() == pytest.approx(0.483, abs=0.01)


def test_pitot_reads_air_speed_not_ground_speed(flight):
    a, w = flight.airspeed, flight.imu_errors_truth["wind"]
    k = np.searchsorted(flight.truth.t, a.t)
    v_n = flight.truth.vel_n[k]
    w_n = np.column_stack([np.interp(a.t, w["t_s"], w["north_mps"]),
                           np.interp(a.t, w["t_s"], w["east_mps"]), np.zeros(a.t.size)])
    tas = np.linalg.norm(v_n - w_n, axis=1) * (1 + flight.imu_errors_truth["airspeed"]["scale"])
    assert np.std(a.tas_mps - tas) == pytest.approx(0.3, rel=0.15)
    gap = np.linalg.norm(v_n, axis=1) - a.tas_mps
    # heading 30 deg into a (5, -3) m/s wind: +2.8 m/s tail wind, then -2.8 after the turn
    assert gap.max() > 2.3 and gap.min() < -2.3


def test_wind_enters_the_kinematics(flight):
    """The ground velocity is the air velocity plus the wind, and the IMU sees its derivative:
    the truth's velocity is the time integral of the accelerations the IMU was made from."""
    from slamnav.sim.dynamics import fly, start_lla
    from slamnav.sim.plan import make_plan
    from slamnav.sim.truth import TruthModel
    from slamnav.sim.wind import make_wind
    sc = scenario_from(SEGMENTS, SENSORS)
    t = np.arange(0.0, 40.0, 0.005)
    wind = make_wind(sc.wind, 41.0, sc.start.speed_mps, np.random.default_rng(1))
    tm = TruthModel(fly(sc, make_plan(sc)), start_lla(sc), t, wind)
    st = tm.state(t)
    dv = np.diff(st.v_n, axis=0) / 0.005
    a_mid = 0.5 * (st.a_n[1:] + st.a_n[:-1])
    assert np.abs(dv - a_mid).max() < 1e-3
    assert np.allclose(st.v_n - tm.air_velocity(t), wind.at(t)[0])


def test_same_seed_same_sensors_and_sensors_do_not_shift_other_noise(flight):
    again = simulate(scenario_from(SEGMENTS, SENSORS), seed=3)
    for name, k in (("baro", "height_m"), ("mag", "field_b"), ("airspeed", "tas_mps")):
        assert np.array_equal(getattr(getattr(again, name), k), getattr(getattr(flight, name), k))
    bare = simulate(scenario_from(SEGMENTS, SENSORS.split("[wind]")[0].replace(
        "[baro]\npreset", "[baro]\nnoise_m = 0.5\npreset")), seed=3)
    assert bare.baro.sigma_m[0] == 0.5
    no_sensors = simulate(scenario_from(SEGMENTS), seed=3)
    assert np.array_equal(no_sensors.imu.gyro, bare.imu.gyro)
    assert no_sensors.baro is None and "baro" not in no_sensors.imu_errors_truth


@pytest.mark.parametrize("extra, key", [
    ('[baro]\npreset = "nope"\n', "baro.preset"),
    ("[mag]\nnoise_gauss = -1.0\n", "mag.noise_gauss"),
    ("[airspeed]\nrate_hz = 500.0\n", "airspeed.rate_hz"),
    ("[wind]\nnorth_mps = 30.0\n", "wind"),
    ("[baro]\nwhat = 1\n", "baro"),
])
def test_bad_sensor_sections_name_the_key(extra, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        scenario_from(SEGMENTS, extra)
