"""Scenario files: shipped ones load; bad ones are refused with the key named."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from slamnav.errors import ConfigError
from slamnav.sim import load_scenario, scenario_path
from slamnav.sim.plan import make_plan
from slamnav.resources import scenario_names, shipped_path

from sim_kit import BASE, scenario_from

STRAIGHT = """
[[segment]]
kind = "straight"
duration_s = 100.0
"""

SHIPPED = scenario_names()


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_load(name):
    sc = load_scenario(scenario_path(name))
    assert sc.name == name
    assert make_plan(sc).duration_s > 60.0


def test_scenario_path_resolution(tmp_path):
    assert scenario_path("paper_uav") == shipped_path("paper_uav.toml")
    p = tmp_path / "x.toml"
    p.write_text(BASE + STRAIGHT)
    assert scenario_path(str(p)) == p
    with pytest.raises(ConfigError, match="unknown scenario"):
        scenario_path("no_such_scenario")
    with pytest.raises(ConfigError, match="not found"):
        scenario_path(str(tmp_path / "missing.toml"))


@pytest.mark.parametrize("extra,segments,key", [
    ("[imu.errors]\nbogus = 1\n", STRAIGHT, "imu.errors.bogus"),
    ("", STRAIGHT + "colour = 'red'\n", "segment[0].colour"),
    ("", STRAIGHT + "radius_m = 300.0\n", "segment[0].radius_m"),
    ("[gnss.periodic_outage]\nfirst_s = 10\nlength_s = -1\nperiod_s = 20\n", STRAIGHT,
     "gnss.periodic_outage.length_s"),
    ("", "[[segment]]\nkind = 'turn'\nturn_deg = 90.0\nrate_dps = 40.0\n", "segment[0].rate_dps"),
    ("", "[[segment]]\nkind = 'turn'\nturn_deg = 90.0\nradius_m = 20.0\n", "segment[0].radius_m"),
    ("", "[[segment]]\nkind = 'straight'\nduration_s = -5.0\n", "segment[0].duration_s"),
    ("", "[[segment]]\nkind = 'climb'\n", "segment[0].climb_m"),
    ("", "[[segment]]\nkind = 'warp'\n", "segment[0].kind"),
])
def test_bad_values_are_refused_with_the_key(extra, segments, key):
    with pytest.raises(ConfigError) as ei:
        scenario_from(segments, extra)
    assert ei.value.key == key
    assert key in str(ei.value)


def test_negative_rate_refused():
    text = BASE.replace("rate_hz = 200.0", "rate_hz = -200.0") + STRAIGHT
    with pytest.raises(ConfigError) as ei:
        scenario_from("", base=text)
    assert ei.value.key == "imu.rate_hz"


def test_gnss_rate_and_outage_outside_flight():
    base = BASE.replace("enabled = false", "enabled = true\nrate_hz = -1.0")
    with pytest.raises(ConfigError) as ei:
        scenario_from(STRAIGHT, base=base)
    assert ei.value.key == "gnss.rate_hz"
    base = BASE.replace("enabled = false",
                        "enabled = true\noutages = [[50.0, 60.0], [90.0, 130.0]]")
    with pytest.raises(ConfigError) as ei:
        scenario_from(STRAIGHT, base=base)
    assert ei.value.key == "gnss.outages[1]"
    assert "outside the flight" in str(ei.value)


def test_error_names_the_file(tmp_path: Path):
    p = tmp_path / "bad.toml"
    p.write_text(BASE + STRAIGHT + "unknown_key = 3\n")
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert str(p) in str(ei.value) and "segment[0].unknown_key" in str(ei.value)


def test_terminal_must_be_last():
    seg = """
[[segment]]
kind = "terminal"
north_m = 3000.0
east_m = 0.0
h_m = 300.0
flight_path_deg = -10.0
""" + STRAIGHT
    with pytest.raises(ConfigError) as ei:
        scenario_from(seg)
    assert ei.value.key == "segment[1].kind"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_simulate(name):
    from slamnav.sim import simulate
    log = simulate(load_scenario(scenario_path(name)), duration_s=15.0)
    assert len(log.imu) == 15 * 200 + 1 and log.imu.rate_hz == pytest.approx(200.0)
    assert log.meta.time_system == "sim" and log.meta.scenario.startswith("name = ")


def test_shipped_scenarios_meet_their_briefs():
    import numpy as np

    from slamnav import geo
    from slamnav.sim.dynamics import fly, start_lla
    from slamnav.sim.gnss import outage_windows
    # paper_uav: >= 150 s of continuous GNSS, then an outage, ending in the terminal phase
    sc = load_scenario(scenario_path("paper_uav"))
    plan = make_plan(sc)
    wins = outage_windows(sc.gnss, plan.duration_s)
    assert wins[0][0] >= 150.0 and plan.terminal is not None
    assert sc.segment[-1].kind == "terminal" and 300.0 <= plan.duration_s <= 400.0
    # gnss_outages: 60 s outages every 180 s
    sc = load_scenario(scenario_path("gnss_outages"))
    wins = outage_windows(sc.gnss, make_plan(sc).duration_s)
    assert len(wins) >= 5
    assert all(b - a == 60.0 for a, b in wins) and np.allclose(np.diff([a for a, _ in wins]), 180.0)
    # long_flight: one hour, within 20 km of the start
    sc = load_scenario(scenario_path("long_flight"))
    plan = make_plan(sc)
    assert plan.duration_s >= 3600.0 and sc.imu.rate_hz == 200.0 and sc.gnss.rate_hz == 10.0
    knots = fly(sc, plan)
    d = geo.lla_to_ned(knots.lla[::500], start_lla(sc))
    assert np.hypot(d[:, 0], d[:, 1]).max() < 20_000.0
    assert sc.landmarks.count > 0 and sc.landmarks.sensor
    # survey_grid: landmarks and at least one outage
    sc = load_scenario(scenario_path("survey_grid"))
    assert sc.landmarks.count > 0 and outage_windows(sc.gnss, make_plan(sc).duration_s)


def test_infinite_correlation_time_is_accepted():
    """``[imu.errors] bias_corr_time_s = inf`` (TOML inf): the flight simulates, and the
    estimators are told the random walk whose std reaches the instability after one hour."""
    from slamnav.sim import simulate
    sc = scenario_from(STRAIGHT, extra="[imu.errors]\ngyro_bias_instability_dph = 0.5\n"
                       "bias_corr_time_s = inf\n", base=BASE.replace('"perfect"', '"tactical"'))
    assert math.isinf(sc.imu.errors.bias_corr_time_s)
    log = simulate(sc, duration_s=2.0)
    noise = log.meta.imu_noise
    assert math.isinf(noise.bias_corr_time_s)
    # strict JSON (no Infinity) in imu_errors_truth.json
    assert log.imu_errors_truth["bias_corr_time_s"] is None
    json.dumps(log.imu_errors_truth, allow_nan=False)
    assert noise.gyro_bias_rw * 60.0 == pytest.approx(math.radians(0.5) / 3600.0, rel=1e-12)
