"""PX4 ULog aircraft sensors and navigation solutions, on ULog files the tests write
(tests/io/ulog_writer.py): values against the laws they were written with, the ISA table, and
the clock of the IMU of the same log."""

import logging

import numpy as np
import pytest

from slamnav.errors import LogFormatError
from slamnav.io.readers.atmosphere import pressure_altitude_m
from slamnav.io.readers.ulog import read_ulog_imu
from slamnav.io.readers.ulog_available import available_ulog
from slamnav.io.readers.ulog_nav import read_ulog_ground_truth, read_ulog_onboard
from slamnav.io.readers.ulog_sensors import read_ulog_airspeed, read_ulog_baro, read_ulog_mag

import ulog_aircraft_data as A
from test_ulog import BOOT0_US, LAT0, LON0, _imu
from ulog_writer import write_ulog

PARAMS = {"EKF2_BARO_NOISE": 2.5, "EKF2_MAG_NOISE": 0.07, "EKF2_EAS_NOISE": 1.2}


def _log(tmp_path, name="full.ulg", params=PARAMS, drop=(), **kw):
    topics = {k: v for k, v in A.full_log(**kw).items() if k.split("#")[0] not in drop}
    return write_ulog(tmp_path / name, topics, params=params)



def test_isa_pressure_altitude_against_the_standard_table():
    # ICAO standard atmosphere: 1013.25 hPa at 0 m, 898.746 hPa at 1000 m, 794.952 at 2000 m
    np.testing.assert_allclose(pressure_altitude_m([101325.0, 89874.6, 79495.2]),
                               [0.0, 1000.0, 2000.0], atol=0.5)


def test_baro_mag_airspeed_values_sigmas_and_clock(tmp_path):
    p = _log(tmp_path)
    imu = read_ulog_imu(p)
    b, m, a = read_ulog_baro(p), read_ulog_mag(p), read_ulog_airspeed(p)
    assert b.clock == m.clock == a.clock == imu.clock == "gpst"
    ts = A._stamps(60, 50_000, 3000)
    # on the IMU's clock: the offset of a stamp from the first IMU stamp is kept exactly
    for s in (b, m):
        np.testing.assert_allclose((s.t0_s + s.t) - (imu.t0_s + imu.t[0]),
                                   (ts - BOOT0_US) / 1e6, atol=1e-6)
    np.testing.assert_allclose(b.values[:, 0], A.H_BARO0 + 0.1 * A.tt(ts), atol=1e-4)
    np.testing.assert_allclose(m.values, np.tile(A.B_FRD, (60, 1)), rtol=1e-6)
    assert m.axes == "frd"
    # airspeed: only rows of a selected, valid sensor (index > 0, valid flag)
    keep = (np.arange(60) >= 5) & (np.arange(60) % 10 != 3)
    assert len(a) == keep.sum()
    np.testing.assert_allclose(a.values[:, 0], A.TAS, rtol=1e-6)
    # sigmas: the log's EKF2 tuning
    np.testing.assert_allclose(b.sigma, 2.5)
    np.testing.assert_allclose(m.sigma, 0.07, rtol=1e-6)
    np.testing.assert_allclose(a.sigma, 1.2, rtol=1e-6)


def test_fallback_topics_instance_zero_and_no_params(tmp_path, caplog):
    p = _log(tmp_path, "raw.ulg", params={},
             drop=("vehicle_air_data", "vehicle_magnetometer", "airspeed_validated"))
    with caplog.at_level(logging.INFO):
        b = read_ulog_baro(p)
        m = read_ulog_mag(p)
    # sensor_baro instance 0 (89874.6 Pa: 1000 m), not instance 1 (101325 Pa: 0 m)
    np.testing.assert_allclose(b.values[:, 0], 1000.0, atol=0.5)
    np.testing.assert_allclose(m.values, np.tile([1.0, 2.0, 3.0], (60, 1)))
    assert "hard/soft-iron" in caplog.text and "instance 0" in caplog.text
    np.testing.assert_allclose(read_ulog_airspeed(p).values[:, 0], 9.0)
    assert np.isnan(b.sigma).all()  # for the manifest to fill


def test_onboard_position_velocity_attitude(tmp_path):
    p = _log(tmp_path)
    o = read_ulog_onboard(p)
    tg = A._stamps(30, 100_000, 200_000)
    assert len(o) == 30 and o.height_known and o.label == "onboard"
    np.testing.assert_allclose(np.degrees(o.lla[:, 0]), LAT0 + 1e-6 * np.arange(30), atol=1e-9)
    np.testing.assert_allclose(o.lla[:, 2], A.H_ELL, atol=1e-4)  # ellipsoidal, not MSL
    # local velocity (25 Hz, linear in time) interpolated onto the 10 Hz position stamps
    np.testing.assert_allclose(o.vel_n[:, 0], A.V0[0] + A.A_N * A.tt(tg), atol=1e-5)
    np.testing.assert_allclose(o.vel_n[:, 1:], np.tile(A.V0[1:], (30, 1)), atol=1e-6)
    # Slerp of a constant-rate yaw is exact
    q = A.yaw_quat(tg)
    np.testing.assert_allclose(np.abs(np.sum(o.q_nb * q, axis=1)), 1.0, atol=1e-6)
    assert o.clock == read_ulog_imu(p).clock


def test_onboard_skips_repeated_attitude_and_velocity_stamps(tmp_path):
    topics = A.full_log()
    att = topics["vehicle_attitude"][1]
    lp = topics["vehicle_local_position"][1]
    for d in (att, lp):  # a logger artefact: one stamp repeated (its sample is skipped)
        d["timestamp_sample"] = d["timestamp_sample"].copy()
        d["timestamp_sample"][7] = d["timestamp_sample"][6]
    o = read_ulog_onboard(write_ulog(tmp_path / "dup.ulg", topics))
    tg = A._stamps(30, 100_000, 200_000)
    assert len(o) == 30 and np.isfinite(o.q_nb).all() and np.isfinite(o.vel_n).all()
    np.testing.assert_allclose(np.abs(np.sum(o.q_nb * A.yaw_quat(tg), axis=1)), 1.0, atol=1e-6)
    np.testing.assert_allclose(o.vel_n[:, 0], A.V0[0] + A.A_N * A.tt(tg), atol=1e-5)


def test_onboard_from_local_position_and_ground_truth_without_height(tmp_path, caplog):
    p = _log(tmp_path, "local.ulg", with_global=False)
    o = read_ulog_onboard(p)
    tl = A._stamps(79, 40_000, 120_000)
    assert len(o) == tl.size
    # 12 m north, 3 m west, 2 m up of the reference: one metre of latitude is 1/M_radius
    from slamnav.geo import radii
    r_m, r_n = radii(np.radians(LAT0))
    np.testing.assert_allclose(np.degrees(o.lla[0, 0]) - LAT0,
                               np.degrees(12.0 / (r_m + A.H_EKF)), rtol=1e-6)
    np.testing.assert_allclose(np.degrees(o.lla[0, 1]) - LON0,
                               np.degrees(-3.0 / ((r_n + A.H_EKF) * np.cos(np.radians(LAT0)))),
                               rtol=1e-6)
    np.testing.assert_allclose(o.lla[:, 2], A.H_EKF + 2.0, atol=1e-4)
    with caplog.at_level(logging.WARNING):
        g = read_ulog_ground_truth(p)
    assert not g.height_known and "no altitude" in caplog.text and g.label == "truth"


def test_available_streams_and_missing_topics(tmp_path):
    p = _log(tmp_path)
    assert available_ulog(p) == {"imu", "gnss", "baro", "mag", "airspeed", "onboard",
                                 "ground_truth"}
    bare = write_ulog(tmp_path / "imu_only.ulg", {"sensor_combined": _imu()})
    assert available_ulog(bare) == {"imu"}
    for fn, what in ((read_ulog_baro, "barometer"), (read_ulog_mag, "magnetometer"),
                     (read_ulog_airspeed, "airspeed"), (read_ulog_onboard, "vehicle_global")):
        with pytest.raises(LogFormatError, match=what) as ei:
            fn(bare)
        assert "imu_only.ulg" in str(ei.value)


def test_implausible_values_refused(tmp_path):
    topics = A.full_log()
    topics["vehicle_magnetometer"][1]["magnetometer_ga"][4] = [500.0, 0, 0]
    topics["vehicle_air_data"][1]["baro_alt_meter"][2] = 5e6
    p = write_ulog(tmp_path / "bad.ulg", topics)
    with pytest.raises(LogFormatError, match="gauss at message 4"):
        read_ulog_mag(p)
    with pytest.raises(LogFormatError, match="barometric height beyond"):
        read_ulog_baro(p)
