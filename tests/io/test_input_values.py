"""Every numeric input of a manifest is validated at load time, naming the key, file and line."""

import math

import pytest

from slamnav.errors import ConfigError
from slamnav.imu_presets import PLAUSIBLE, PRESETS, noise_from_spec
from slamnav.io.manifest import load_manifest

from test_manifest import _files, _manifest

NOISE_LINE = 7  # the `noise = ...` line of test_manifest._manifest
LEVER_LINE = 12


@pytest.mark.parametrize("value", ["0.0", "-0.1", "1e308", "nan", "inf", "-inf"])
@pytest.mark.parametrize("key", ["gyro_arw_deg_per_sqrt_h", "accel_vrw_mps_per_sqrt_h",
                                 "gyro_bias_sigma_deg_per_h", "accel_bias_sigma_mg"])
def test_noise_sigma_refused_with_key_file_and_line(tmp_path, key, value):
    _files(tmp_path)
    p = _manifest(tmp_path, noise=f'{{ preset = "consumer-mems", {key} = {value} }}')
    with pytest.raises(ConfigError) as ei:
        load_manifest(p)
    assert ei.value.key == f"imu.noise.{key}"
    assert str(ei.value).startswith(f"{p}:{NOISE_LINE}: [imu.noise.{key}] {key} must be > 0")


@pytest.mark.parametrize("value", ["0.0", "-5.0", "nan", "1e308", "-inf"])
def test_bias_correlation_time_refused(tmp_path, value):
    _files(tmp_path)
    p = _manifest(tmp_path, noise=f'{{ preset = "consumer-mems", bias_corr_time_s = {value} }}')
    with pytest.raises(ConfigError, match="or inf \\(random walk\\)") as ei:
        load_manifest(p)
    assert f"{p}:{NOISE_LINE}:" in str(ei.value)


def test_bias_correlation_time_inf_is_a_random_walk(tmp_path):
    _files(tmp_path)
    log = load_manifest(_manifest(tmp_path, noise='{ preset = "consumer-mems", '
                                                   'bias_corr_time_s = inf }'))
    assert math.isinf(log.meta.imu_noise.bias_corr_time_s)


@pytest.mark.parametrize("key", ["gyro_scale_sigma_ppm", "accel_misalign_sigma_mrad",
                                 "gyro_bias_turn_on_deg_per_h"])
def test_optional_terms_may_be_zero_but_not_huge(key):
    assert noise_from_spec({"preset": "tactical", key: 0.0})
    with pytest.raises(ConfigError, match=f"{key} must be >= 0"):
        noise_from_spec({"preset": "tactical", key: 1e308})


def test_every_preset_inside_the_plausible_ranges():
    for name, values in PRESETS.items():
        for k, v in values.items():
            lo, hi, _ = PLAUSIBLE[k]
            assert lo < v <= hi, (name, k)


@pytest.mark.parametrize("arm", ["[0.0, 0.0, 1e308]", "[150.0, 0.0, 0.0]", "[0.0, -100.0, 0.0]",
                                 "[nan, 0.0, 0.0]"])
def test_lever_arm_below_100_m(tmp_path, arm):
    _files(tmp_path)
    p = _manifest(tmp_path)
    p.write_text(p.read_text().replace("lever_arm_m = [0.1, -0.2, 0.3]", f"lever_arm_m = {arm}"))
    with pytest.raises(ConfigError, match="below 100 m|magnitude <= 1e[+]15") as ei:
        load_manifest(p)
    assert str(ei.value).startswith(f"{p}:{LEVER_LINE}: [gnss.lever_arm_m")


def test_lever_arm_of_a_car_accepted(tmp_path):
    _files(tmp_path)
    p = _manifest(tmp_path)
    p.write_text(p.read_text().replace("lever_arm_m = [0.1, -0.2, 0.3]",
                                       "lever_arm_m = [1.5, 0.0, -1.6]"))
    assert load_manifest(p).meta.lever_arm_b.tolist() == [1.5, 0.0, -1.6]


@pytest.mark.parametrize("extra", ["sigma_m = 0.0", "sigma_m = 1e308", "vel_sigma_mps = 1e9"])
def test_gnss_default_sigmas_refused(tmp_path, extra):
    _files(tmp_path)
    key = "gnss." + extra.split(" ")[0]
    with pytest.raises(ConfigError, match="must be > 0 and <=|magnitude <= 1e[+]15") as ei:
        load_manifest(_manifest(tmp_path, gnss_extra=extra))
    assert ei.value.key == key and f"flight.toml:{LEVER_LINE + 1}:" in str(ei.value)


@pytest.mark.parametrize("key, value", [("ekf.init_pos_sigma_m", "1e308"),
                                        ("graph.integration_sigma", "1e12"),
                                        ("ekf.gnss_pos_sigma_floor_m", "nan"),
                                        ("graph.prior_tilt_sigma_deg", "-1e9")])
def test_run_config_numbers_refused_with_file_line_and_key(tmp_path, key, value):
    from slamnav.config import load_config
    sec, leaf = key.split(".")
    p = tmp_path / "cfg.toml"
    p.write_text(f"# my settings\n[output]\nrate_hz = 0.0\n\n[{sec}]\n{leaf} = {value}\n")
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    assert ei.value.key == key and str(ei.value).startswith(f"{p}:6: [{key}] ")
