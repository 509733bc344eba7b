"""The KF-GINS input writer (slamnav/io/kfgins.py) read back by independent parsers (numpy's
text reader, PyYAML) against the simulated log it was written from, in KF-GINS's documented
units."""

import math

import numpy as np
import pytest
import yaml

from slamnav.errors import SlamnavError
from slamnav.imu_presets import preset
from slamnav.io.kfgins import write_kfgins_inputs
from slamnav.sim import simulate
from slamnav.sim.textlog_case import GPS_START_S, IMU_GRADE, car_size_scenario, write_car_size_case

WEEK_S = 604_800


@pytest.fixture(scope="module")
def sim_log():
    return simulate(car_size_scenario(), seed=0, duration_s=20.0)


@pytest.fixture(scope="module")
def written(sim_log, tmp_path_factory):
    out = tmp_path_factory.mktemp("kfgins")
    return write_kfgins_inputs(sim_log, out, gps_start_s=GPS_START_S, noise=preset(IMU_GRADE))


def test_imu_file_holds_the_trapezoid_increments(sim_log, written):
    rows = np.loadtxt(written.config.parent / "imu.txt")
    imu = sim_log.imu
    assert rows.shape == (len(imu), 7)
    np.testing.assert_allclose(rows[:, 0], GPS_START_S % WEEK_S + imu.t, rtol=0, atol=1e-9)
    dt = 1.0 / imu.rate_hz  # 100 Hz, no gaps: every interval is the nominal one
    for cols, x in ((slice(1, 4), imu.gyro), (slice(4, 7), imu.accel)):
        np.testing.assert_allclose(rows[1:, cols], 0.5 * (x[:-1] + x[1:]) * dt, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(rows[0, cols], x[0] * dt, rtol=1e-9, atol=1e-15)


def test_slamnavs_kfgins_reader_reads_the_files_back(sim_log, written):
    """The repository's own reader of the format (slamnav/io/readers/kfgins.py, written for
    i2Nav's data sets): midpoint-stamped average rates and the fixes, in seconds of week."""
    from slamnav.io.readers.kfgins import read_kfgins_gnss, read_kfgins_imu
    folder, imu, g = written.config.parent, sim_log.imu, sim_log.gnss
    back = read_kfgins_imu(folder / "imu.txt")
    sow0 = GPS_START_S % WEEK_S
    np.testing.assert_allclose(back.t0_s + back.t, sow0 + 0.5 * (imu.t[:-1] + imu.t[1:]),
                               rtol=0, atol=1e-9)
    # the reader divides by differences of ~2.6e5 s stamps (1e-11 s of rounding in 0.01 s)
    np.testing.assert_allclose(back.gyro, 0.5 * (imu.gyro[:-1] + imu.gyro[1:]), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(back.accel, 0.5 * (imu.accel[:-1] + imu.accel[1:]), rtol=1e-8,
                               atol=1e-12)
    fixes = read_kfgins_gnss(folder / "gnss.txt")
    np.testing.assert_allclose(fixes.t0_s + fixes.t, sow0 + g.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fixes.lla, g.lla, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fixes.pos_sigma_n, g.pos_sigma_n)


def test_gnss_file_holds_the_fixes_in_degrees(sim_log, written):
    rows = np.loadtxt(written.config.parent / "gnss.txt")
    g = sim_log.gnss
    assert rows.shape == (len(g), 7)
    np.testing.assert_allclose(rows[:, 0], GPS_START_S % WEEK_S + g.t, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(rows[:, 1:3], np.degrees(g.lla[:, :2]))
    np.testing.assert_array_equal(rows[:, 3], g.lla[:, 2])
    np.testing.assert_array_equal(rows[:, 4:7], g.pos_sigma_n)


def test_config_in_kfgins_units(sim_log, written):
    cfg = yaml.safe_load(written.config.read_text())
    assert cfg["imudatarate"] == 100 and cfg["imudatalen"] == 7 and cfg["endtime"] == -1
    assert cfg["starttime"] == pytest.approx(written.start_sow) == GPS_START_S % WEEK_S
    # the consumer-mems preset's boundary figures (slamnav/imu_presets.py), mg -> mGal: x 980.665
    noise = cfg["imunoise"]
    assert noise["arw"] == pytest.approx([0.24] * 3)
    assert noise["vrw"] == pytest.approx([0.059] * 3)
    assert noise["gbstd"] == pytest.approx([180.0] * 3)
    assert noise["abstd"] == pytest.approx([10.0 * 980.665] * 3)
    assert noise["gsstd"] == pytest.approx([5000.0] * 3)
    assert noise["corrtime"] == pytest.approx(300.0 / 3600.0)
    assert cfg["initbgstd"] == pytest.approx([180.0] * 3)
    assert cfg["antlever"] == list(sim_log.meta.lever_arm_b)
    tr = sim_log.truth
    assert cfg["initpos"] == pytest.approx([math.degrees(tr.lla[0, 0]), math.degrees(tr.lla[0, 1]),
                                            tr.lla[0, 2]], abs=1e-12)
    assert cfg["initvel"] == pytest.approx(list(tr.vel_n[0]), abs=1e-12)
    # the truth flies level and north at the start: roll, pitch and yaw ~ 0
    assert cfg["initatt"] == pytest.approx([0.0, 0.0, 0.0], abs=1.0)
    for key in ("imupath", "gnsspath", "outputpath"):
        assert (written.config.parent / cfg[key]).exists()


def test_a_log_without_truth_is_refused(sim_log, tmp_path):
    with pytest.raises(SlamnavError, match="truth"):
        write_kfgins_inputs(sim_log.without_truth(), tmp_path, gps_start_s=GPS_START_S,
                            noise=preset(IMU_GRADE))


def test_the_benchmark_case_writes_the_truth_and_the_kfgins_files(tmp_path):
    manifest = write_car_size_case(tmp_path, kfgins=True, duration_s=10.0)
    truth = np.load(tmp_path / "truth.npz")
    assert truth["t"][0] == GPS_START_S and truth["lla"].shape == (truth["t"].size, 3)
    assert (tmp_path / "kfgins" / "kf-gins.yaml").exists() and manifest.exists()
