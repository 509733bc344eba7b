"""The noise spec's turn-on / misalignment fields in the native HDF5 log (round trip, older files
without them) and in the dataset manifest (explicit keys, line-numbered errors)."""

from __future__ import annotations

import dataclasses
import json
import math

import h5py
import pytest

from slamnav.errors import ConfigError
from slamnav.io import native
from slamnav.io.manifest import load_manifest

from test_manifest import _files, _manifest

DPH = math.pi / 180.0 / 3600.0


def test_native_round_trip_of_the_new_fields(tiny_log, tmp_path):
    noise = dataclasses.replace(tiny_log.meta.imu_noise, gyro_bias_turn_on_sigma=3.0 * DPH,
                                accel_bias_turn_on_sigma=9.8e-3, gyro_misalign_sigma=5e-4)
    log = tiny_log.replace(meta=dataclasses.replace(tiny_log.meta, imu_noise=noise))
    p = native.write_flightlog(log, tmp_path / "a.h5")
    back = native.read_flightlog(p).meta.imu_noise
    assert back.gyro_bias_turn_on_sigma == 3.0 * DPH
    assert back.accel_bias_turn_on_sigma == 9.8e-3
    assert back.gyro_misalign_sigma == 5e-4
    assert math.isnan(back.accel_misalign_sigma)  # unknown stays unknown
    assert back == noise


def test_older_file_without_the_fields_loads_with_the_old_meaning(tiny_log, tmp_path):
    p = native.write_flightlog(tiny_log, tmp_path / "old.h5")
    old = {k: v for k, v in dataclasses.asdict(tiny_log.meta.imu_noise).items()
           if k in ("gyro_arw", "accel_vrw", "gyro_bias_sigma", "accel_bias_sigma",
                    "bias_corr_time_s", "gyro_scale_sigma", "accel_scale_sigma", "preset")}
    with h5py.File(p, "r+") as f:  # the attribute as files written before the fields existed
        f["meta"].attrs["imu_noise"] = json.dumps(old)
        assert "turn_on" not in f["meta"].attrs["imu_noise"]
    back = native.read_flightlog(p).meta.imu_noise
    assert back.gyro_bias_turn_on_sigma == 0.0 and back.accel_bias_turn_on_sigma == 0.0
    assert math.isnan(back.gyro_misalign_sigma) and math.isnan(back.accel_misalign_sigma)
    assert back.gyro_bias_sigma == old["gyro_bias_sigma"]
    assert back.gyro_bias_total_sigma == old["gyro_bias_sigma"]  # all of it Gauss-Markov


def test_manifest_accepts_the_four_new_keys(tmp_path):
    _files(tmp_path)
    log = load_manifest(_manifest(tmp_path, noise=(
        '{ preset = "tactical", gyro_bias_sigma_deg_per_h = 0.35, '
        'gyro_bias_turn_on_deg_per_h = 1.0, accel_bias_sigma_mg = 0.05, '
        'accel_bias_turn_on_mg = 1.0, gyro_misalign_sigma_mrad = 0.5, '
        'accel_misalign_sigma_mrad = 0.4 }')))
    n = log.meta.imu_noise
    assert n.gyro_bias_sigma == pytest.approx(0.35 * DPH, rel=1e-14)
    assert n.gyro_bias_turn_on_sigma == pytest.approx(DPH, rel=1e-14)
    assert n.accel_bias_turn_on_sigma == pytest.approx(9.80665e-3, rel=1e-14)
    assert n.accel_bias_sigma == pytest.approx(0.05 * 9.80665e-3, rel=1e-14)
    assert (n.gyro_misalign_sigma, n.accel_misalign_sigma) == pytest.approx((5e-4, 4e-4))


@pytest.mark.parametrize("key, value", [("gyro_bias_turn_on_deg_per_h", "-1.0"),
                                        ("accel_misalign_sigma_mrad", "inf"),
                                        ("accel_bias_turn_on_mg", '"much"')])
def test_manifest_bad_new_value_names_key_and_line(tmp_path, key, value):
    _files(tmp_path)
    p = _manifest(tmp_path, noise=f'{{ preset = "tactical", {key} = {value} }}')
    line = [i + 1 for i, ln in enumerate(p.read_text().splitlines()) if ln.startswith("noise =")]
    assert len(line) == 1
    with pytest.raises(ConfigError) as ei:
        load_manifest(p)
    assert ei.value.key == f"imu.noise.{key}"
    assert f"flight.toml:{line[0]}" in str(ei.value)
