"""ArduPilot DataFlash ``.bin`` through pymavlink's DFReader, on logs the tests write with
tests/io/dataflash_writer.py (pymavlink has no DataFlash writer)."""

import numpy as np
import pytest

from slamnav.errors import LogFormatError
from slamnav.frames import quat_to_euler
from slamnav.io.manifest import load_manifest
from slamnav.io.readers import READERS
from slamnav.io.readers.atmosphere import eas_to_tas

import dataflash_data as D
from dataflash_writer import write_dataflash

DF = READERS["dataflash"]


@pytest.fixture(scope="module")
def binlog(tmp_path_factory):
    return D.write(tmp_path_factory.mktemp("df") / "flight.bin")


def test_imu_on_gps_time(binlog):
    s = DF.imu(binlog)
    assert len(s) == 600 and s.axes == "frd" and s.clock == "gpst"
    np.testing.assert_allclose(s.gyro, np.tile(D.GYRO, (600, 1)), rtol=1e-6)
    np.testing.assert_allclose(s.accel, np.tile(D.ACCEL, (600, 1)), rtol=1e-6)
    # GPS week and ms of week tie the boot clock to GPS time
    ts = D.BOOT0_US + np.arange(600) * 5000
    np.testing.assert_allclose(s.t0_s + s.t, D.gps_seconds(ts), atol=1e-6)


def test_gnss_instance_zero_fix_types_heights_velocity_sigmas(binlog):
    g = DF.gnss(binlog)
    assert len(g) == 29  # the first row has no fix (Status 1); instance 1 is not read
    np.testing.assert_array_equal(g.quality, 5)
    np.testing.assert_allclose(np.degrees(g.lla[:, 0]), D.LAT0 + 1e-6 * 20 * np.arange(1, 30),
                               atol=1e-9)
    np.testing.assert_allclose(g.lla[:, 2], D.ALT_MSL - D.UND, atol=1e-4)  # ellipsoidal
    c = np.radians(D.CRS_DEG)
    np.testing.assert_allclose(g.vel_n[0], [D.SPD * np.cos(c), D.SPD * np.sin(c), D.VZ],
                               atol=1e-5)
    np.testing.assert_allclose(g.pos_sigma_n[0], [0.9, 0.9, 1.7], rtol=1e-6)
    np.testing.assert_allclose(g.vel_sigma_n[0], 0.25, rtol=1e-6)
    assert g.clock == DF.imu(binlog).clock


def test_baro_mag_airspeed(binlog):
    b, m, a = DF.baro(binlog), DF.mag(binlog), DF.airspeed(binlog)
    assert len(b) == len(m) == len(a) == 60
    np.testing.assert_allclose(b.values[:, 0], 0.05 * np.arange(0, 600, 10) * 0.005, atol=1e-6)
    np.testing.assert_allclose(m.values, np.tile(np.array(D.MAG_MG) / 1000.0, (60, 1)))
    np.testing.assert_allclose(m.sigma, 0.03, rtol=1e-6)  # the log's EK3_MAG_M_NSE
    assert np.isnan(b.sigma).all()
    # EAS -> TAS at the ISA 2000 m state: the table's density 1.0066 kg/m^3
    np.testing.assert_allclose(a.values[:, 0], D.EAS * np.sqrt(1.225 / D.RHO2000), rtol=2e-4)
    np.testing.assert_allclose(eas_to_tas(10.0, 101325.0, 15.0), 10.0, rtol=1e-4)


@pytest.mark.parametrize("with_pos", [True, False], ids=["POS", "ORGN+XKF1"])
def test_onboard(tmp_path, with_pos):
    p = D.write(tmp_path / "f.bin", with_pos=with_pos)
    o = DF.onboard(p)
    tt = (D.BOOT0_US + 400 + np.arange(60) * 50_000 - D.BOOT0_US) / 1e6
    assert len(o) == 60 and o.clock == "gpst"
    rpy = np.degrees(quat_to_euler(o.q_nb))
    np.testing.assert_allclose(rpy[:, :2], np.tile([1.5, -2.0], (60, 1)), atol=1e-4)
    np.testing.assert_allclose(rpy[:, 2], 90.0 + 10.0 * (tt - 400e-6), atol=0.011)
    np.testing.assert_allclose(o.vel_n, np.tile([10.0, 5.0, -0.5], (60, 1)), atol=1e-5)
    h = D.ALT_MSL + 1.0 - D.UND if with_pos else D.ALT_MSL + 2.0 - D.UND
    np.testing.assert_allclose(o.lla[:, 2], h, atol=1e-3)


def test_manifest_reads_every_stream_from_the_bin(tmp_path):
    D.write(tmp_path / "f.bin")
    (tmp_path / "m.toml").write_text('[imu]\npath = "f.bin"\nformat = "dataflash"\n'
                                     'noise = { preset = "consumer-mems" }\n')
    log = load_manifest(tmp_path / "m.toml")
    assert (len(log.gnss), len(log.baro), len(log.mag), len(log.airspeed), len(log.onboard)) \
        == (29, 60, 60, 60, 60)
    assert log.meta.time_system == "gpst"


def test_bad_files_are_log_format_errors(tmp_path):
    empty = tmp_path / "empty.bin"
    empty.write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty"):
        DF.imu(empty)
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a dataflash log" * 50)
    with pytest.raises(LogFormatError, match="junk.bin") as ei:
        DF.imu(junk)
    assert "IMU" in str(ei.value)
    imu_only = write_dataflash(tmp_path / "imu.bin", [r for r in D.rows() if r[0] == "IMU"])
    with pytest.raises(LogFormatError, match="no BARO messages"):
        DF.baro(imu_only)
    assert DF.available(imu_only) == {"imu"}
