"""EuRoC, KF-GINS and KITTI readers: values, time bases, malformed rows, unit warnings."""

import logging
import math

import numpy as np
import pytest

from slamnav.errors import LogFormatError
from slamnav.geo import lla_to_enu
from slamnav.io.readers.euroc import read_euroc_imu
from slamnav.io.readers.kfgins import read_kfgins_gnss, read_kfgins_imu
from slamnav.io.readers.kitti import DEFAULT_ORIGIN_LLA_DEG, read_kitti_gnss, read_kitti_imu
from slamnav.io.readers.streams import ReadOptions

EUROC_HDR = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1]," \
            "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
T0_NS = 1440437440960999936  # the walk log's first stamp


def _euroc(tmp_path, rows, name="imu.csv"):
    p = tmp_path / name
    p.write_text(EUROC_HDR + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return p


def test_euroc_values_and_nanosecond_precision(tmp_path):
    rows = [(T0_NS + k * 6_000_123, 0.01 * k, -0.02, 0.03, 0.1, 0.2, -9.8) for k in range(5)]
    s = read_euroc_imu(_euroc(tmp_path, rows))
    assert s.t0_s == T0_NS // 10**9 and s.clock == "gpst" and s.axes is None
    # offsets from the first whole second, exact to the nanosecond (float64 of small numbers)
    expect = [((T0_NS + k * 6_000_123) - s.t0_s * 10**9) / 1e9 for k in range(5)]
    np.testing.assert_allclose(s.t, expect, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.gyro[:, 0], 0.01 * np.arange(5))
    np.testing.assert_allclose(s.accel[3], [0.1, 0.2, -9.8])


def test_euroc_duplicates_dropped_backwards_refused(tmp_path, caplog):
    rows = [(T0_NS + k * 5_000_000, 0, 0, 0, 0, 0, -9.8) for k in range(4)]
    rows.insert(2, rows[1])
    with caplog.at_level(logging.WARNING):
        s = read_euroc_imu(_euroc(tmp_path, rows))
    assert len(s) == 4 and "repeat" in caplog.text
    rows = [(T0_NS + k * 5_000_000, 0, 0, 0, 0, 0, -9.8) for k in range(4)]
    rows[2] = (T0_NS, 0, 0, 0, 0, 0, -9.8)
    with pytest.raises(LogFormatError, match="backwards") as ei:
        read_euroc_imu(_euroc(tmp_path, rows))
    assert ei.value.line == 4


@pytest.mark.parametrize("bad, msg", [
    ((f"{T0_NS}.5", 0, 0, 0, 0, 0, -9.8), "integer nanoseconds"),
    ((T0_NS + 10**7, "nan", 0, 0, 0, 0, -9.8), "non-finite"),
    ((T0_NS + 10**7, 0, 0, 0, 0, -9.8), "expected 7 fields"),
    ((T0_NS + 10**7, 0, "x", 0, 0, 0, -9.8), "not a number"),
])
def test_euroc_malformed(tmp_path, bad, msg):
    rows = [(T0_NS, 0, 0, 0, 0, 0, -9.8), bad, (T0_NS + 2 * 10**7, 0, 0, 0, 0, 0, -9.8)]
    with pytest.raises(LogFormatError, match=msg) as ei:
        read_euroc_imu(_euroc(tmp_path, rows))
    assert ei.value.line == 3


def test_units_in_g_and_deg_per_s_warn(tmp_path, caplog):
    rows = [(T0_NS + k * 5_000_000, 30.0 * (-1) ** k, 0, 0, 0.0, 0.0, -1.0) for k in range(50)]
    with caplog.at_level(logging.WARNING):
        read_euroc_imu(_euroc(tmp_path, rows))
    assert "looks like g" in caplog.text and "deg/s" in caplog.text


def test_euroc_real_walk(walk_dir):
    s = read_euroc_imu(walk_dir / "imu.csv")
    assert len(s) == 20455
    assert 1 / np.median(np.diff(s.t)) == pytest.approx(166.6, abs=0.5)  # README: ~166 Hz
    # README: first static seconds read f ~ (0.07, 0.17, -9.92) m/s^2 in FRD
    np.testing.assert_allclose(s.accel[:100].mean(0), [0.07, 0.17, -9.92], atol=0.05)


# ---------------------------------------------------------------- KF-GINS

def test_kfgins_increments_become_rates(tmp_path):
    w, f, dt = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -9.8]), 0.005
    sow0 = 357000.0
    t = sow0 + dt * np.arange(11)
    rows = [f"{tk:.6f} " + " ".join(f"{v:.12e}" for v in np.r_[w * dt, f * dt]) for tk in t]
    p = tmp_path / "imu.txt"
    p.write_text("\n".join(rows) + "\n")
    s = read_kfgins_imu(p, ReadOptions(gps_week=2200))
    assert s.clock == "gpst" and s.axes == "frd" and len(s) == 10
    # float64 stamps near 3.6e5 s carry ~6e-11 s: ~1e-8 relative on a 5 ms interval
    np.testing.assert_allclose(s.gyro, np.tile(w, (10, 1)), rtol=1e-7)
    np.testing.assert_allclose(s.accel, np.tile(f, (10, 1)), rtol=1e-7)
    # average rates stamped at interval midpoints
    np.testing.assert_allclose(s.t0_s + s.t, 2200 * 604800 + t[:-1] + dt / 2, atol=1e-6)
    s2 = read_kfgins_imu(p)
    assert s2.clock == "gps-seconds-of-week"


def test_kfgins_gnss_with_and_without_velocity(tmp_path):
    p7 = tmp_path / "g7.txt"
    p7.write_text("357000.0 30.5 114.3 20.0 0.01 0.02 0.03\n357001.0 30.5001 114.3001 20.5 0 0.02 0.03\n")
    s = read_kfgins_gnss(p7, ReadOptions(gps_week=2200))
    np.testing.assert_allclose(np.degrees(s.lla[:, 0]), [30.5, 30.5001])
    np.testing.assert_allclose(s.pos_sigma_n[0], [0.01, 0.02, 0.03])
    assert np.isnan(s.pos_sigma_n[1, 0]) and np.isnan(s.vel_n).all()
    p13 = tmp_path / "g13.txt"
    p13.write_text("357000.0,30.5,114.3,20.0,0.01,0.02,0.03,1.0,2.0,-0.5,0.1,0.1,0.2\n"
                   "357001.0,30.5,114.3,20.0,0.01,0.02,0.03,1.5,2.0,-0.5,0.1,0.1,0.2\n")
    s = read_kfgins_gnss(p13)
    np.testing.assert_allclose(s.vel_n, [[1.0, 2.0, -0.5], [1.5, 2.0, -0.5]])
    np.testing.assert_allclose(s.vel_sigma_n[0], [0.1, 0.1, 0.2])
    p13.write_text("357000.0,30.5,114.3,20.0,0.01,0.02,0.03,1.0,2.0,-0.5,0.1,0.1,0.2\n"
                   "357001.0,30.5,114.3,20.0,0.01,0.02,0.03\n")
    with pytest.raises(LogFormatError, match="expected 13 fields") as ei:
        read_kfgins_gnss(p13)
    assert ei.value.line == 2


# ---------------------------------------------------------------- KITTI (gtsam wheel)

def test_kitti_real_files(kitti_files):
    imu_p, gps_p = kitti_files
    s = read_kitti_imu(imu_p)
    assert s.axes == "flu" and len(s) == 46968  # header + 46968 rows
    # FLU: specific force points up (+z) on a level car
    a = np.median(s.accel, axis=0)
    assert a[2] == pytest.approx(9.8, abs=0.3)
    g = read_kitti_gnss(gps_p)
    assert len(g) == 470 and g.clock == s.clock
    assert np.allclose(g.pos_sigma_n, math.sqrt(0.07))
    # X, Y, Z are east, north, up about the default origin
    o = np.array([math.radians(DEFAULT_ORIGIN_LLA_DEG[0]), math.radians(DEFAULT_ORIGIN_LLA_DEG[1]),
                  DEFAULT_ORIGIN_LLA_DEG[2]])
    first = [float(x) for x in gps_p.read_text().splitlines()[1].split(",")]
    np.testing.assert_allclose(lla_to_enu(g.lla[0], o), first[1:], atol=1e-6)
    # north 11.868 m south of the origin: latitude below it by 11.868 / R_M
    assert (g.lla[0, 0] - o[0]) * 6.3735e6 == pytest.approx(first[2], rel=2e-3)
    # the first GPS stamp equals the first IMU stamp in these files; each row at its own stamp
    # (the dt column is the backward difference, docstring)
    rows = np.loadtxt(imu_p, skiprows=1, max_rows=200)
    np.testing.assert_allclose(rows[1:, 0] - rows[1:, 1], rows[:-1, 0], atol=1e-9)
    assert g.t0_s + g.t[0] == pytest.approx(s.t0_s + s.t[0], abs=1e-9)
    np.testing.assert_allclose(s.t0_s + s.t[:200], rows[:, 0], rtol=0, atol=1e-9)


def test_kitti_origin_and_sigma_options(tmp_path):
    p = tmp_path / "gps.txt"
    p.write_text("Time,X,Y,Z\n10.0,0,0,0\n11.0,100.0,0,0\n")
    g = read_kitti_gnss(p, ReadOptions(origin_lla_deg=(0.0, 0.0, 0.0), sigma_m=0.5))
    np.testing.assert_allclose(g.lla[0], [0, 0, 0], atol=1e-12)
    # 100 m east on the equator: 100 / a rad of longitude
    assert g.lla[1, 1] == pytest.approx(100.0 / 6378137.0, rel=1e-6)
    assert np.allclose(g.pos_sigma_n, 0.5)


def test_kitti_per_fix_sigma_column(tmp_path):
    """A ``Time,X,Y,Z,sigma`` file: each fix its own sigma (over ``sigma_m``); a sigma <= 0 is an
    error at its line."""
    p = tmp_path / "gps.txt"
    p.write_text("Time,X,Y,Z,sigma\n10.0,0,0,0,1.0\n11.0,100.0,0,0,0.25\n")
    g = read_kitti_gnss(p, ReadOptions(sigma_m=0.5))
    np.testing.assert_array_equal(g.pos_sigma_n, [[1.0] * 3, [0.25] * 3])
    assert read_kitti_gnss(p).lla[1] == pytest.approx(read_kitti_gnss(p, ReadOptions()).lla[1])
    p.write_text("Time,X,Y,Z,sigma\n10.0,0,0,0,1.0\n11.0,100.0,0,0,0\n")
    with pytest.raises(LogFormatError, match="sigma must be > 0") as ei:
        read_kitti_gnss(p)
    assert ei.value.line == 3
    p.write_text("Time,X,Y,Z\n10.0,0,0,0,1.0\n")  # a fifth field without the header's column
    with pytest.raises(LogFormatError, match="expected 4 fields"):
        read_kitti_gnss(p)


def test_implausible_values_are_errors_at_their_line(tmp_path):
    rows = [(T0_NS + k * 5_000_000, 0, 0, 0, 0, 0, -9.8) for k in range(4)]
    rows[2] = (rows[2][0], 0, 0, 0, 2.0e5, 0, -9.8)  # 20000 g
    with pytest.raises(LogFormatError, match="specific force beyond") as ei:
        read_euroc_imu(_euroc(tmp_path, rows))
    assert ei.value.line == 4
    p = tmp_path / "g.txt"
    p.write_text("357000.0 30.5 114.3 20.0 0.01 0.02 0.03\n357001.0 30.5 114.3 2.0e7 0.01 0.02 0.03\n")
    with pytest.raises(LogFormatError, match="height") as ei:
        read_kfgins_gnss(p)
    assert ei.value.line == 2
