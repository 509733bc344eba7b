"""Configuration: dump-config output is accepted back; unknown keys and bad values are named."""

import dataclasses

import pytest

from slamnav.config import OutputConfig, default_config, dumps_config, loads_config, load_config
from slamnav.config.ekf import EkfConfig
from slamnav.config.graph import GraphConfig
from slamnav.configtools import from_dict, to_dict
from slamnav.errors import ConfigError


def test_default_round_trip():
    cfg = default_config()
    assert loads_config(dumps_config(cfg)) == cfg
    assert from_dict(type(cfg), to_dict(cfg)) == cfg


def test_partial_config_overrides_only_given_keys():
    cfg = loads_config("[graph]\nkeyframe_dt_s = 0.5\n")
    assert cfg.graph.keyframe_dt_s == 0.5
    assert cfg.ekf == default_config().ekf


@pytest.mark.parametrize("text, key", [
    ("[ekf]\nbogus = 1\n", "ekf.bogus"),
    ("[nosuchsection]\n", "nosuchsection"),
    ("[graph]\nkeyframe_dt_s = 'fast'\n", "graph.keyframe_dt_s"),
    ("[graph]\nkeyframe_dt_s = -1.0\n", "graph.keyframe_dt_s"),
    ("[output]\nrate_hz = 0.5\n", "output.rate_hz"),
    ("[ekf]\nuse_gnss_velocity = 1\n", "ekf.use_gnss_velocity"),
    ("[aircraft]\ngraph_window_s = 0\n", "aircraft.graph_window_s"),
    ("[aircraft]\ngraph_correlated_fraction = 1.0\n", "aircraft.graph_correlated_fraction"),
])
def test_bad_configs_name_the_key(text, key):
    with pytest.raises(ConfigError) as e:
        loads_config(text, source="cfg.toml")
    assert key in str(e.value) and "cfg.toml" in str(e.value)


def test_toml_syntax_error_and_missing_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[ekf\n")
    with pytest.raises(ConfigError, match="bad.toml: invalid TOML.*line 1"):
        load_config(p)
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "none.toml")


def test_every_section_field_is_dumped():
    text = dumps_config(default_config())
    for sec in dataclasses.fields(default_config()):
        for f in dataclasses.fields(getattr(default_config(), sec.name)):
            assert f"{f.name} = " in text, f"{sec.name}.{f.name} missing from dump-config"


@pytest.mark.parametrize("text", [
    "[ekf]\ngyro_misalign_sigma_mrad = -1.0\naccel_misalign_sigma_mrad = -1.0\n"
    "gyro_bias_instability_dph = -1.0\naccel_bias_instability_mg = -2.5\n"
    "gyro_aniso_sigma_dph_per_g2 = -1.0\ngyro_gdep_sigma_dph_per_g = 0.0\n",
    "[graph]\nprior_accel_bias_sigma = 0.0\nprior_gyro_bias_sigma = 0.0\n"
    "unmodelled_gyro_misalign_mrad = -1.0\nunmodelled_accel_misalign_mrad = -1.0\n",
])
def test_older_sentinels_load_as_unset(text):
    """A configuration written with the older 'from the spec' sentinels (negative, or 0 for the
    g-dependent drift and the graph's bias priors) loads to the defaults: unset (None)."""
    assert loads_config(text) == default_config()
    assert default_config().ekf.gyro_misalign_sigma_mrad is None


def test_zero_still_switches_a_consider_term_off():
    cfg = loads_config("[ekf]\ngyro_misalign_sigma_mrad = 0.0\ngyro_aniso_sigma_dph_per_g2 = 0.0\n")
    assert cfg.ekf.gyro_misalign_sigma_mrad == 0.0 and cfg.ekf.gyro_aniso_sigma_dph_per_g2 == 0.0


@pytest.mark.parametrize("build, key", [
    (lambda: EkfConfig(gate_probability=1.0), "ekf.gate_probability"),
    (lambda: EkfConfig(init_pos_sigma_m=2e6), "ekf.init_pos_sigma_m"),
    (lambda: GraphConfig(gnss_robust="tukey"), "graph.gnss_robust"),
    (lambda: GraphConfig(keyframe_dt_s=0.0), "graph.keyframe_dt_s"),
    (lambda: OutputConfig(rate_hz=0.5), "output.rate_hz"),
])
def test_a_section_built_directly_is_validated(build, key):
    """Validation happens when a section is built, so a script's EkfConfig(...) is checked as a
    loaded file is (the load-time-only pass is gone)."""
    with pytest.raises(ConfigError) as e:
        build()
    assert e.value.key == key


def test_a_bad_value_names_file_and_line(tmp_path):
    p = tmp_path / "my.toml"
    p.write_text("# settings\n[graph]\nkeyframe_dt_s = 0.25\ngnss_robust = 'tukey'\n")
    with pytest.raises(ConfigError, match=r"my.toml:4: \[graph.gnss_robust\] must be one of"):
        load_config(p)
