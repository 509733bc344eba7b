"""The dataset manifest: sections, axes, noise, clocks, offsets, spans, GNSS defaults, truth."""

import math
import shutil

import numpy as np
import pytest

from slamnav.errors import ConfigError, DataValidationError, SlamnavError
from slamnav.frames import euler_to_quat
from slamnav.imu_presets import PRESETS
from slamnav.io.manifest import DEFAULT_SIGMA_BY_Q, load_manifest
from slamnav.io.readers import gpstime
from slamnav.io.trajectory_csv import write_trajectory_csv
from slamnav.types import Trajectory

from test_rtklib import GPS0, HDR, ROWS, _row

from ulog_writer import write_ulog
from test_ulog import _gps, _imu

T0_NS = (int(GPS0) - 1) * 10**9  # IMU starts at 17:30:38.000, before the first fix (39.749)


def _files(d, f_imu=(0.0, 0.0, -9.8), n=400, t0_ns=T0_NS):
    rows = [f"{t0_ns + k * 10_000_000},0.01,0.02,0.03,{f_imu[0]},{f_imu[1]},{f_imu[2]}"
            for k in range(n)]
    (d / "imu.csv").write_text("#timestamp [ns],wx,wy,wz,ax,ay,az\n" + "\n".join(rows) + "\n")
    times = ["2025/08/28 17:30:39.749", "2025/08/28 17:30:39.999", "2025/08/28 17:30:40.249"]
    (d / "gnss.pos").write_text(HDR.format(ts="GPST") + "\n"
                                + "\n".join(_row(t, r) for t, r in zip(times, ROWS)) + "\n")


def _manifest(d, imu_extra='axes = "frd"', gnss_extra="", top="", noise='{ preset = "tactical" }'):
    text = f"""{top}
name = "test"
[imu]
path = "imu.csv"
format = "euroc"
{imu_extra}
noise = {noise}

[gnss]
path = "gnss.pos"
format = "rtklib-pos"
lever_arm_m = [0.1, -0.2, 0.3]
{gnss_extra}
"""
    p = d / "flight.toml"
    p.write_text(text)
    return p


def test_real_walk_manifest(walk_dir):
    log = load_manifest(walk_dir / "flight.toml")
    m = log.meta
    assert m.time_system == "gpst" and m.time_ref_s == float(int(m.time_ref_s))
    # time_ref is the whole second at/before the first sample (GNSS 17:30:39.749 GPST)
    assert gpstime.gps_seconds_to_calendar(m.time_ref_s, 0) == "2025/08/28 17:30:39"
    assert 0 <= log.imu.t[0] < 3 and log.imu.t[-1] < 140
    assert m.imu_noise.preset == "consumer-mems"
    assert len(log.imu) == 20455
    # fixes outside the IMU span are dropped; the rest keep their Q and sigmas
    assert log.gnss.t[0] >= log.imu.t[0] and log.gnss.t[-1] <= log.imu.t[-1]
    assert set(np.unique(log.gnss.quality)) == {1, 2}
    assert log.gnss.has_vel.all()
    assert (log.gnss.pos_sigma_n[log.gnss.quality == 1] < 0.05).all()


def test_values_offsets_and_lever_arm(tmp_path):
    _files(tmp_path)
    log = load_manifest(_manifest(tmp_path))
    assert log.meta.time_ref_s == GPS0 - 0.749 - 1
    np.testing.assert_allclose(log.imu.t[:2], [0.0, 0.01], atol=1e-9)
    np.testing.assert_allclose(log.gnss.t, 1.749 + np.array([0, 0.25, 0.5]), atol=1e-9)
    np.testing.assert_allclose(log.meta.lever_arm_b, [0.1, -0.2, 0.3])
    # missing sigma (row 3, Q=5) filled with the per-Q default
    np.testing.assert_allclose(log.gnss.pos_sigma_n[2], DEFAULT_SIGMA_BY_Q[5])
    log2 = load_manifest(_manifest(tmp_path, gnss_extra="time_offset_s = 0.5\nsigma_m = 7.0"))
    np.testing.assert_allclose(log2.gnss.t, log.gnss.t + 0.5, atol=1e-9)
    np.testing.assert_allclose(log2.gnss.pos_sigma_n[2], 7.0)
    np.testing.assert_allclose(log2.gnss.pos_sigma_n[0], log.gnss.pos_sigma_n[0])


def test_axes_by_name_and_matrix(tmp_path):
    # IMU mounted FLU: gravity reaction reads +9.8 on its z; in the body FRD it is -9.8 on z,
    # and +0.5 on its y (left) is -0.5 on the body's y (right)
    _files(tmp_path, f_imu=(1.0, 0.5, 9.8))
    log = load_manifest(_manifest(tmp_path, imu_extra='axes = "flu"'))
    np.testing.assert_allclose(log.imu.accel[0], [1.0, -0.5, -9.8])
    np.testing.assert_allclose(log.imu.gyro[0], [0.01, -0.02, -0.03])
    log2 = load_manifest(_manifest(
        tmp_path, imu_extra="R_body_imu = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]"))
    np.testing.assert_allclose(log2.imu.accel, log.imu.accel)
    np.testing.assert_allclose(log2.meta.R_body_imu, np.diag([1.0, -1, -1]))
    # IMU x to the right, y forward, z up ("rfu")
    log3 = load_manifest(_manifest(tmp_path, imu_extra='axes = "rfu"'))
    np.testing.assert_allclose(log3.imu.accel[0], [0.5, 1.0, -9.8])


@pytest.mark.parametrize("kw, key", [
    (dict(imu_extra=""), "imu.axes"),
    (dict(imu_extra='axes = "fru"'), "imu.axes"),
    (dict(imu_extra='axes = "frd"\nR_body_imu = [[1,0,0],[0,1,0],[0,0,1]]'), "imu.axes"),
    (dict(imu_extra="R_body_imu = [[1,0,0],[0,1,0],[0,0,2]]"), "imu.R_body_imu"),
    (dict(imu_extra='axes = "frd"\nrate = 100'), "imu.rate"),
    (dict(gnss_extra="lever_arm = [0, 0, 0]"), "gnss.lever_arm"),
    (dict(gnss_extra="max_q = 9"), "gnss.max_q"),
    (dict(gnss_extra="sigma_m = -1.0"), "gnss.sigma_m"),
    (dict(top="colour = 'red'"), "colour"),
    (dict(noise='{ preset = "tactical", gyro_arw = 1.0 }'), "imu.noise.gyro_arw"),
    (dict(noise='{ preset = "phone" }'), "imu.noise.preset"),
    (dict(noise='{ gyro_arw_deg_per_sqrt_h = 0.1 }'), "imu.noise.accel_vrw_mps_per_sqrt_h"),
])
def test_config_errors_name_the_key(tmp_path, kw, key):
    _files(tmp_path)
    with pytest.raises(ConfigError) as ei:
        load_manifest(_manifest(tmp_path, **kw))
    assert ei.value.key == key
    assert f"[{key}]" in str(ei.value) and "flight.toml" in str(ei.value)


def test_missing_noise_and_format_errors(tmp_path):
    _files(tmp_path)
    p = _manifest(tmp_path)
    p.write_text(p.read_text().replace('noise = { preset = "tactical" }', ""))
    with pytest.raises(ConfigError, match="preset") as ei:
        load_manifest(p)
    assert ei.value.key == "imu.noise"
    p.write_text(p.read_text().replace('format = "euroc"', 'format = "rtklib-pos"'))
    with pytest.raises(ConfigError, match="no imu stream") as ei:
        load_manifest(p)
    p.write_text(p.read_text().replace('format = "rtklib-pos"\n', 'format = "csv"\n', 1))
    with pytest.raises(ConfigError, match="unknown format"):
        load_manifest(p)


def test_explicit_noise_overrides_preset(tmp_path):
    _files(tmp_path)
    log = load_manifest(_manifest(
        tmp_path, noise='{ preset = "tactical", gyro_arw_deg_per_sqrt_h = 0.5 }'))
    n = log.meta.imu_noise
    assert n.gyro_arw == pytest.approx(math.radians(0.5) / 60)
    assert n.accel_vrw == pytest.approx(PRESETS["tactical"]["accel_vrw_mps_per_sqrt_h"] / 60)


def test_infinite_correlation_time_is_the_random_walk(tmp_path):
    """``bias_corr_time_s = inf`` (TOML inf) is read as the random walk the docs describe: the
    bias std reaches the bias sigma after one hour, as with the old advice ``1e9``."""
    _files(tmp_path)
    n = {}
    for tau in ("inf", "1e9"):
        n[tau] = load_manifest(_manifest(
            tmp_path, noise=f'{{ preset = "tactical", bias_corr_time_s = {tau} }}')).meta.imu_noise
    sg = PRESETS["tactical"]["gyro_bias_sigma_deg_per_h"] * math.pi / 180 / 3600
    assert math.isinf(n["inf"].bias_corr_time_s)
    assert n["inf"].gyro_bias_rw ** 2 * 3600.0 == pytest.approx(sg ** 2, rel=1e-12)
    assert n["inf"].accel_bias_rw == pytest.approx(n["1e9"].accel_bias_rw, rel=1e-12)
    for bad in ("0.0", "-inf", "nan", "-5.0"):
        with pytest.raises(ConfigError, match="bias_corr_time_s") as ei:
            load_manifest(_manifest(
                tmp_path, noise=f'{{ preset = "tactical", bias_corr_time_s = {bad} }}'))
        assert "flight.toml" in str(ei.value)


def test_non_overlapping_spans_refused_with_absolute_spans(tmp_path):
    _files(tmp_path, t0_ns=T0_NS + 3600 * 10**9)  # IMU an hour late
    with pytest.raises(DataValidationError) as ei:
        load_manifest(_manifest(tmp_path))
    msg = str(ei.value)
    assert "does not overlap" in msg and "GPST 2025/08/28 17:30:39.749" in msg
    assert "GPST 2025/08/28 18:30:38.000" in msg  # the IMU's first sample, absolute
    # the offset brings it back
    log = load_manifest(_manifest(tmp_path, imu_extra='axes = "frd"\ntime_offset_s = -3600.0'))
    assert len(log.gnss) == 3


def test_quality_filter_and_velocity_switch(tmp_path):
    _files(tmp_path)
    log = load_manifest(_manifest(tmp_path, gnss_extra="max_q = 1\nuse_velocity = false"))
    assert len(log.gnss) == 1 and (log.gnss.quality == 1).all()
    assert not log.gnss.has_vel.any()
    log = load_manifest(_manifest(tmp_path, gnss_extra="vel_sigma_mps = 0.9"))
    # row 3 has velocity but zero sigmas: the given default is used
    np.testing.assert_allclose(log.gnss.vel_sigma_n[2], 0.9)
    np.testing.assert_allclose(log.gnss.vel_n[0], [0.5, -0.25, -0.125])


def test_truth_csv_relative_to_time_ref(tmp_path):
    _files(tmp_path)
    ref = GPS0 - 1.749
    t_abs = ref + np.array([0.5, 1.0, 1.5])
    lla = np.tile([math.radians(40.0), math.radians(-105.0), 1600.0], (3, 1))
    tr = Trajectory(t=t_abs - ref, lla=lla, vel_n=np.zeros((3, 3)),
                    q_nb=euler_to_quat(np.tile([0.0, 0.0, 0.3], (3, 1))))
    write_trajectory_csv(tr, tmp_path / "truth.csv", time_ref_s=ref)
    p = _manifest(tmp_path)
    p.write_text(p.read_text() + '\n[truth]\npath = "truth.csv"\nformat = "slamnav-csv"\n')
    log = load_manifest(p)
    np.testing.assert_allclose(log.truth.t, [0.5, 1.0, 1.5], atol=1e-6)
    np.testing.assert_allclose(log.truth.euler[:, 2], 0.3, atol=1e-9)


def test_different_clocks_refused(tmp_path, kitti_files):
    _files(tmp_path)
    p = tmp_path / "flight.toml"
    p.write_text(f"""
[imu]
path = "{kitti_files[0]}"
format = "kitti-gtsam"
noise = {{ preset = "tactical" }}
[gnss]
path = "gnss.pos"
format = "rtklib-pos"
""")
    with pytest.raises(ConfigError, match="different clocks") as ei:
        load_manifest(p)
    assert ei.value.key == "gnss.format"


def test_kitti_manifest_absolute_paths(tmp_path, kitti_files):
    p = tmp_path / "kitti.toml"
    p.write_text(f"""
name = "kitti"
[imu]
path = "{kitti_files[0]}"
format = "kitti-gtsam"
noise = {{ preset = "tactical" }}
[gnss]
path = "{kitti_files[1]}"
format = "kitti-gtsam"
origin_lla = [49.0, 8.4, 100.0]
sigma_m = 0.5
""")
    log = load_manifest(p)
    assert log.meta.time_system == "file" and log.meta.time_ref_s == 46534.0
    np.testing.assert_allclose(log.meta.R_body_imu, np.diag([1.0, -1, -1]))
    # FLU -> FRD: the car's specific force points down in the body
    assert np.median(log.imu.accel[:, 2]) == pytest.approx(-9.8, abs=0.3)
    assert np.allclose(log.gnss.pos_sigma_n, 0.5) and len(log.gnss) == 470


def test_ulog_manifest_one_file_two_streams(tmp_path):
    name, fields, d = _gps(True)
    write_ulog(tmp_path / "f.ulg", {"sensor_combined": _imu(), name: (fields, d)})
    p = tmp_path / "px4.toml"
    p.write_text('[imu]\npath = "f.ulg"\nformat = "ulog"\nnoise = { preset = "consumer-mems" }\n'
                 '[gnss]\npath = "f.ulg"\nformat = "ulog"\n')
    log = load_manifest(p)
    assert log.meta.time_system == "gpst" and len(log.gnss) == 8
    np.testing.assert_allclose(log.imu.accel[0, 2], -9.81, atol=1e-5)
    assert 0 <= log.imu.t[0] < 1 and log.gnss.t[0] > log.imu.t[0]


def test_missing_files_and_bad_toml(tmp_path):
    _files(tmp_path)
    p = _manifest(tmp_path)
    shutil.move(tmp_path / "gnss.pos", tmp_path / "other.pos")
    with pytest.raises(SlamnavError, match="gnss.pos: file not found"):
        load_manifest(p)
    p.write_text("[imu\npath=")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_manifest(p)
    p.write_text('name = "x"\n')
    with pytest.raises(ConfigError) as ei:
        load_manifest(p)
    assert ei.value.key == "imu"


def test_imported_log_survives_the_native_format(tmp_path, kitti_files, walk_dir):
    from slamnav.io.native import read_flightlog, write_flightlog
    p = tmp_path / "kitti.toml"
    p.write_text(f'[imu]\npath = "{kitti_files[0]}"\nformat = "kitti-gtsam"\n'
                 f'noise = {{ preset = "tactical" }}\n[gnss]\npath = "{kitti_files[1]}"\n'
                 'format = "kitti-gtsam"\n')
    for man in (p, walk_dir / "flight.toml"):
        log = load_manifest(man)
        back = read_flightlog(write_flightlog(log, tmp_path / "f.h5"))
        assert back.meta.time_system == log.meta.time_system
        assert back.meta.time_ref_s == log.meta.time_ref_s
        np.testing.assert_array_equal(back.imu.accel, log.imu.accel)
        np.testing.assert_array_equal(back.gnss.pos_sigma_n, log.gnss.pos_sigma_n)
        np.testing.assert_array_equal(back.gnss.quality, log.gnss.quality)


def test_imu_range_is_kept_and_validated(tmp_path):
    from slamnav.ins.saturation import ImuRange
    _files(tmp_path)
    log = load_manifest(_manifest(tmp_path, imu_extra='axes = "frd"\nrange = { gyro_dps = 250, accel_mps2 = 78.5 }'))
    r = ImuRange.from_extra(log.meta.extra)
    assert r.gyro_rad_s == pytest.approx(math.radians(250.0)) and r.accel_mps2 == 78.5
    assert math.isnan(ImuRange.from_extra(load_manifest(_manifest(tmp_path)).meta.extra).accel_mps2)
    for bad, key in (("{ accel_g = 8 }", "imu.range.accel_g"), ("{ gyro_dps = 0 }", "imu.range.gyro_dps"),
                     ("{ accel_mps2 = -3 }", "imu.range.accel_mps2")):
        with pytest.raises(ConfigError) as ei:
            load_manifest(_manifest(tmp_path, imu_extra=f'axes = "frd"\nrange = {bad}'))
        assert ei.value.key == key and "flight.toml" in str(ei.value)
