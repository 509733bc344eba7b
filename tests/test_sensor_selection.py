"""``slamnav run --ignore-sensor``: the named streams never reach the estimator."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from slamnav.errors import ConfigError
from slamnav.io.native import write_flightlog
from slamnav.sensor_selection import without_sensors
from slamnav.types import BaroSamples


def _with_baro(log):
    t = log.imu.t[::10]
    return log.replace(baro=BaroSamples(t, np.full(t.size, 100.0), np.full(t.size, 0.5)))


def test_without_sensors_drops_streams_and_gnss_velocity(tiny_log):
    log = _with_baro(tiny_log)
    out = without_sensors(log, ["baro", "gnss-velocity", "baro"])
    assert out.baro is None and log.baro is not None
    assert not out.gnss.has_vel.any() and log.gnss.has_vel.any()
    assert np.array_equal(out.gnss.lla, log.gnss.lla)
    assert without_sensors(log, []) is log
    with pytest.raises(ConfigError, match="unknown sensor 'lidar'"):
        without_sensors(log, ["lidar"])


def _run(*args):
    return subprocess.run([sys.executable, "-m", "slamnav", "run", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_cli_ignore_sensor_reaches_run_json_and_bad_names_exit_2(tiny_log, tmp_path):
    p = write_flightlog(_with_baro(tiny_log), tmp_path / "f.h5")
    r = _run(p, "-e", "ekf", "--out", tmp_path / "a", "--ignore-sensor", "baro",
             "--ignore-sensor", "gnss-velocity")
    assert r.returncode == 0, r.stderr
    run = json.loads((tmp_path / "a" / "run.json").read_text())
    assert run["ignored_sensors"] == ["baro", "gnss-velocity"]
    assert "baro_used" not in run["counters"] and run["counters"]["gnss_velocity_used"] == 0
    r = _run(p, "-e", "ekf", "--out", tmp_path / "b")
    run = json.loads((tmp_path / "b" / "run.json").read_text())
    assert run["counters"]["baro_used"] > 0 and run["counters"]["gnss_velocity_used"] > 0
    r = _run(p, "-e", "ekf", "--out", tmp_path / "c", "--ignore-sensor", "sonar")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "sonar" in r.stderr and not (tmp_path / "c").exists()
