"""Each MAVLink message type through a real loopback UDP socket: the decoded sample carries the
values sent, in slamnav's units (pymavlink packs and parses; the expectations are the inputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from slamnav.live.mavlink_codec import (UNKNOWN_VD_SIGMA_MPS, ImuScale, decode, encode_gps_input,
                                        encode_gps_raw_int, encode_imu)
from slamnav.live.samples import GnssSample, ImuSample
from slamnav.live.source import connection_spec, open_connection
from slamnav.units import G0_STD

from live_kit import free_udp_port

LLA = np.array([math.radians(55.7512345), math.radians(37.6198765), 612.345])
VEL = np.array([28.28, 28.29, -1.5])


@pytest.fixture()
def link():
    port = free_udp_port()
    rx = open_connection(f"udp://127.0.0.1:{port}")
    tx = open_connection(f"udp://127.0.0.1:{port}", sending=True)
    yield tx, rx
    tx.close()
    rx.close()


def _through(link, msg):
    tx, rx = link
    tx.mav.send(msg)
    got = rx.recv_match(type=msg.get_type(), blocking=True, timeout=5)
    assert got is not None, msg.get_type()
    return got


def test_highres_imu(link):
    s = ImuSample(12.345, np.array([0.01, -0.02, 0.5]), np.array([0.3, -0.1, -9.81]))
    d = decode(_through(link, encode_imu(s)))
    assert d.t == 12.345
    assert np.allclose(d.gyro_b, s.gyro_b, rtol=1e-7) and np.allclose(d.accel_b, s.accel_b, rtol=1e-7)


@pytest.mark.parametrize("kind", ["SCALED_IMU", "RAW_IMU"])
def test_scaled_and_raw_imu_take_the_scale(link, kind):
    if kind == "SCALED_IMU":  # mG and mrad/s
        msg = mav.MAVLink_scaled_imu_message(4321, 10, -20, -1000, 5, -7, 300, 0, 0, 0, 2500)
        d = decode(_through(link, msg))
        assert d.t == pytest.approx(4.321)
        assert np.allclose(d.accel_b, np.array([10, -20, -1000]) * 1e-3 * G0_STD)
        assert np.allclose(d.gyro_b, np.array([5e-3, -7e-3, 0.3]))
    else:
        scale = ImuScale(gyro=1e-4, accel=2e-3)
        msg = mav.MAVLink_raw_imu_message(7_000_000, 100, 200, -4900, 1, 2, 3, 0, 0, 0, 0, 0)
        d = decode(_through(link, msg), scale)
        assert d.t == 7.0
        assert np.allclose(d.accel_b, [0.2, 0.4, -9.8]) and np.allclose(d.gyro_b, [1e-4, 2e-4, 3e-4])


def test_gps_input(link):
    s = GnssSample(100.2, LLA, VEL, np.array([1.5, 1.5, 3.0]), np.full(3, 0.1), 1)
    d = decode(_through(link, encode_gps_input(s)))
    assert d.t == pytest.approx(100.2, abs=1e-9) and d.quality == 1
    assert abs(math.degrees(d.lla[0] - LLA[0])) <= 0.6e-7 and abs(math.degrees(d.lla[1] - LLA[1])) <= 0.6e-7
    assert d.lla[2] == pytest.approx(LLA[2], abs=1e-3)
    assert np.allclose(d.vel_n, VEL, atol=1e-5)
    assert np.allclose(d.pos_sigma_n, [1.5, 1.5, 3.0]) and np.allclose(d.vel_sigma_n, 0.1)


@pytest.mark.parametrize("second", [False, True])
def test_gps_raw_int_and_gps2_raw(link, second):
    s = GnssSample(50.0, LLA, VEL, np.array([0.8, 0.8, 1.6]), np.full(3, 0.05), 2)
    m = encode_gps_raw_int(s)
    if second:  # GPS2_RAW: the same fields (and two of its own)
        m = mav.MAVLink_gps2_raw_message(m.time_usec, m.fix_type, m.lat, m.lon, m.alt, m.eph,
                                         m.epv, m.vel, m.cog, m.satellites_visible, 0, 0, 0,
                                         m.alt_ellipsoid, m.h_acc, m.v_acc, m.vel_acc, 0)
    d = decode(_through(link, m))
    assert d.t == 50.0 and d.quality == 2
    assert d.lla[2] == pytest.approx(LLA[2], abs=1e-3)  # alt_ellipsoid, mm
    spd = math.hypot(VEL[0], VEL[1])
    assert math.hypot(d.vel_n[0], d.vel_n[1]) == pytest.approx(spd, abs=0.005)  # cm/s
    assert math.degrees(math.atan2(d.vel_n[1], d.vel_n[0])) == pytest.approx(
        math.degrees(math.atan2(VEL[1], VEL[0])), abs=0.006)  # cdeg
    assert d.vel_n[2] == 0.0 and d.vel_sigma_n[2] == UNKNOWN_VD_SIGMA_MPS
    assert np.allclose(d.pos_sigma_n, [0.8, 0.8, 1.6]) and np.allclose(d.vel_sigma_n[:2], 0.05)


def test_no_fix_is_not_a_sample(link):
    s = GnssSample(1.0, LLA, VEL, np.ones(3), np.ones(3), 1)
    m = encode_gps_raw_int(s)
    m.fix_type = 1  # GPS_FIX_TYPE_NO_FIX
    assert decode(_through(link, m)) is None


def test_published_estimate_round_trip(link):
    from slamnav.frames import euler_to_quat
    from slamnav.live.publish import Publisher
    port = free_udp_port()
    rx = open_connection(f"udp://127.0.0.1:{port}")
    pub = Publisher(f"udp://127.0.0.1:{port}")
    q = euler_to_quat(np.radians([2.0, -3.0, 135.0]))
    nav = np.concatenate([LLA, VEL, q])
    pub.send(20.5, nav)
    g = rx.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
    o = rx.recv_match(type="ODOMETRY", blocking=True, timeout=5)
    pub.close()
    rx.close()
    assert g.time_boot_ms == 20500 and g.lat == round(55.7512345e7) and g.alt == 612345
    assert (g.vx, g.vy, g.vz) == (2828, 2829, -150) and g.hdg == 13500
    assert o.time_usec == 20_500_000 and (o.x, o.y, o.z) == (0.0, 0.0, 0.0)  # the first point is the origin
    assert np.allclose(o.q, q, atol=1e-7)
    from slamnav.frames import quat_to_dcm
    assert np.allclose([o.vx, o.vy, o.vz], quat_to_dcm(q).T @ VEL, atol=1e-5)


def test_connection_urls():
    assert connection_spec("udp://0.0.0.0:14550") == ("udpin:0.0.0.0:14550", 921600)
    assert connection_spec("udp://10.0.0.2:14550", sending=True)[0] == "udpout:10.0.0.2:14550"
    assert connection_spec("tcp://127.0.0.1:5760")[0] == "tcp:127.0.0.1:5760"
    assert connection_spec("serial:/dev/ttyUSB0:57600") == ("/dev/ttyUSB0", 57600)
    from slamnav.errors import ConfigError
    with pytest.raises(ConfigError, match="not a connection URL"):
        connection_spec("http://x:1")
