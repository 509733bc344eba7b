"""The text-log writer against the readers (EuRoC CSV, RTKLIB .pos, manifest), the EuRoC fast
path against the checked parser, and run.json's phase timings on a text log."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from slamnav.io.manifest import load_manifest
from slamnav.io.readers.euroc import read_euroc_imu
from slamnav.sim import simulate
from slamnav.sim.textlog_case import GPS_START_S, car_size_scenario, write_car_size_log


@pytest.fixture(scope="module")
def text_log(tmp_path_factory):
    return write_car_size_log(tmp_path_factory.mktemp("textlog"), duration_s=40.0)


@pytest.fixture(scope="module")
def sim_log():
    return simulate(car_size_scenario(), seed=0, duration_s=40.0)


def test_manifest_reads_back_what_was_simulated(text_log, sim_log):
    log = load_manifest(text_log)
    assert log.meta.time_system == "gpst" and log.meta.time_ref_s == GPS_START_S
    np.testing.assert_allclose(log.imu.t, sim_log.imu.t, rtol=0, atol=1e-9)  # ns stamps
    np.testing.assert_array_equal(log.imu.gyro, sim_log.imu.gyro)  # shortest text, exact
    np.testing.assert_array_equal(log.imu.accel, sim_log.imu.accel)
    g, s = log.gnss, sim_log.gnss
    np.testing.assert_allclose(g.t, s.t, rtol=0, atol=5e-4)  # .pos: milliseconds
    np.testing.assert_allclose(np.degrees(g.lla[:, :2]), np.degrees(s.lla[:, :2]), atol=6e-10)
    np.testing.assert_allclose(g.lla[:, 2], s.lla[:, 2], atol=6e-5)
    np.testing.assert_allclose(g.vel_n, s.vel_n, atol=6e-6)
    np.testing.assert_allclose(g.pos_sigma_n, s.pos_sigma_n, atol=6e-5)
    np.testing.assert_array_equal(log.meta.lever_arm_b, sim_log.meta.lever_arm_b)


def test_euroc_fast_path_equals_the_checked_parser(text_log, tmp_path):
    imu_csv = text_log.parent / "imu.csv"
    fast = read_euroc_imu(imu_csv)
    lines = imu_csv.read_text().splitlines(keepends=True)
    lines.insert(100, "\n")  # a blank line: the line-by-line parser reads this copy
    slow_csv = tmp_path / "imu.csv"
    slow_csv.write_text("".join(lines))
    slow = read_euroc_imu(slow_csv)
    assert fast.t0_s == slow.t0_s
    for name in ("t", "gyro", "accel"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))


def test_euroc_fast_path_names_the_line_of_a_backwards_stamp(text_log, tmp_path):
    from slamnav.errors import LogFormatError
    lines = (text_log.parent / "imu.csv").read_text().splitlines()
    lines[500], lines[501] = lines[501], lines[500]
    p = tmp_path / "imu.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError, match="backwards") as e:
        read_euroc_imu(p)
    assert e.value.line == 502


def test_run_json_has_the_phase_timings(text_log, tmp_path):
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "slamnav", "-q", "run", str(text_log), "-e", "ekf",
                        "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    t = run["timings_s"]
    assert list(t) == ["import", "load", "estimate", "write"]
    assert all(v > 0 for v in t.values()), t
    assert t["estimate"] == run["wall_time_s"]
    assert sum(t.values()) <= wall  # phases of the one process, which also wrote run.json
    # the peak resident memory at each phase's end: it only grows, numpy alone is > 15 MB
    m = run["peak_memory_mb_by_phase"]
    assert list(m) == list(t) and 15 < m["import"] <= m["load"] <= m["estimate"] <= m["write"]
    assert m["write"] <= run["peak_memory_mb"]


def test_euroc_crlf_file_reads_the_same(text_log, tmp_path):
    imu_csv = text_log.parent / "imu.csv"
    p = tmp_path / "imu.csv"
    p.write_bytes(imu_csv.read_bytes().replace(b"\n", b"\r\n"))
    a, b = read_euroc_imu(imu_csv), read_euroc_imu(p)
    for name in ("t", "gyro", "accel"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
