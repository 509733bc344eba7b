"""The manifest's aircraft sections and the streams an autopilot log gives by default."""

import logging

import numpy as np
import pytest

from slamnav.errors import ConfigError, DataValidationError, LogFormatError
from slamnav.io.manifest import MIN_IMU_RATE_HZ, load_manifest
from slamnav.io.manifest_aircraft import DEFAULT_SIGMA

import ulog_aircraft_data as A
from test_ulog import _imu
from ulog_writer import write_ulog

HEAD = '[imu]\npath = "f.ulg"\nformat = "ulog"\nnoise = { preset = "consumer-mems" }\n'


def _setup(tmp_path, text=HEAD, topics=None, params=None):
    write_ulog(tmp_path / "f.ulg", A.full_log() if topics is None else topics, params=params)
    p = tmp_path / "flight.toml"
    p.write_text(text)
    return p


def test_every_stream_from_the_imu_file_by_default(tmp_path):
    log = load_manifest(_setup(tmp_path))
    assert len(log.gnss) > 0 and len(log.baro) == 60 and len(log.mag) == 60
    assert len(log.airspeed) == 50 and len(log.onboard) == 30 and len(log.truth) == 30
    # all on the log's clock: the first baro sample is 3 ms after the first IMU sample
    assert log.baro.t[0] - log.imu.t[0] == pytest.approx(0.003, abs=1e-6)
    np.testing.assert_allclose(log.baro.sigma_m, DEFAULT_SIGMA["baro"])  # no EKF2 params
    np.testing.assert_allclose(log.mag.field_b, np.tile(A.B_FRD, (60, 1)), rtol=1e-6)
    assert log.meta.extra["truth_height"] == "unknown"
    assert log.meta.extra["onboard_format"] == "ulog"
    assert log.without_truth().onboard is None


def test_sections_override_sigma_rotate_the_mag_and_opt_out(tmp_path):
    text = HEAD.replace("noise", 'axes = "flu"\nnoise') + (
        '[baro]\npath = "f.ulg"\nformat = "ulog"\nsigma_m = 0.8\n'
        '[mag]\npath = "f.ulg"\nformat = "ulog"\nsigma_gauss = 0.01\ntime_offset_s = 0.25\n')
    log = load_manifest(_setup(tmp_path, text, params={"EKF2_BARO_NOISE": 2.5}))
    np.testing.assert_allclose(log.baro.sigma_m, 0.8)
    np.testing.assert_allclose(log.mag.sigma, 0.01)
    # the IMU's axes say FLU: the magnetometer is rotated into FRD as the IMU is
    np.testing.assert_allclose(log.mag.field_b[0], [A.B_FRD[0], -A.B_FRD[1], -A.B_FRD[2]],
                               rtol=1e-6)
    base = load_manifest(_setup(tmp_path))
    np.testing.assert_allclose(log.mag.t[:10], base.mag.t[:10] + 0.25, atol=1e-9)
    log2 = load_manifest(_setup(tmp_path, "from_imu_file = false\n" + HEAD))
    assert log2.gnss is None and log2.baro is None and log2.onboard is None and log2.truth is None


def test_log_params_give_the_sigma_where_the_manifest_does_not(tmp_path):
    log = load_manifest(_setup(tmp_path, params={"EKF2_MAG_NOISE": 0.07}))
    np.testing.assert_allclose(log.mag.sigma, 0.07, rtol=1e-6)
    np.testing.assert_allclose(log.airspeed.sigma_mps, DEFAULT_SIGMA["airspeed"])


def test_unusable_onboard_warns_when_implied_fails_when_written(tmp_path, caplog):
    topics = A.full_log()
    lp = topics["vehicle_local_position"][1]
    lp["ref_lat"][:] = np.nan  # EKF2 never tied its frame to the globe
    del topics["vehicle_global_position"]
    with caplog.at_level(logging.WARNING):
        log = load_manifest(_setup(tmp_path, topics=topics))
    assert log.onboard is None and "no onboard trajectory read" in caplog.text
    written = HEAD + '[onboard]\npath = "f.ulg"\nformat = "ulog"\n'
    with pytest.raises(LogFormatError, match="fewer than 2 valid positions"):
        load_manifest(_setup(tmp_path, written, topics=topics))


@pytest.mark.parametrize("extra, key", [
    ('[baro]\npath = "f.ulg"\nformat = "ulog"\nsigma_m = -1.0\n', "baro.sigma_m"),
    ('[mag]\npath = "f.ulg"\nformat = "ulog"\nsigma_gauss = 50.0\n', "mag.sigma_gauss"),
    ('[airspeed]\npath = "f.ulg"\nformat = "euroc"\n', "airspeed.format"),
    ('[onboard]\npath = "f.ulg"\nformat = "ulog"\ncolour = 1\n', "onboard.colour"),
])
def test_section_errors_name_the_key(tmp_path, extra, key):
    with pytest.raises(ConfigError) as ei:
        load_manifest(_setup(tmp_path, HEAD + extra))
    assert ei.value.key == key and "flight.toml" in str(ei.value)


def test_low_rate_imu_is_a_clear_error(tmp_path):
    fields, d = _imu(n=40)
    d["timestamp"] = d["timestamp"][0] + np.arange(40) * 1_000_000  # 1 Hz
    with pytest.raises(DataValidationError, match=f"1 Hz, too low.*{MIN_IMU_RATE_HZ:g} Hz"):
        load_manifest(_setup(tmp_path, topics={"sensor_combined": (fields, d)}))
