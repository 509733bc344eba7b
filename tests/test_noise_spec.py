"""ImuNoiseSpec's turn-on bias and misalignment fields: defaults that keep the old meaning,
validation, boundary-unit conversion, the derived sigmas/densities, and the preset/manifest keys."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slamnav.errors import ConfigError, DataValidationError
from slamnav.imu_presets import NOISE_KEYS, OPTIONAL_KEYS, PRESETS, noise_from_spec, preset
from slamnav.types import ImuNoiseSpec

DPH = math.pi / 180.0 / 3600.0  # independent: 1 deg/h in rad/s
MG = 9.80665e-3  # 1 mg in m/s^2 (standard gravity)

BASE = dict(gyro_arw=1e-4, accel_vrw=1e-3, gyro_bias_sigma=2e-6, accel_bias_sigma=5e-4,
            bias_corr_time_s=3600.0)


def test_defaults_keep_the_single_gauss_markov_meaning():
    s = ImuNoiseSpec(**BASE)
    assert s.gyro_bias_turn_on_sigma == 0.0 and s.accel_bias_turn_on_sigma == 0.0
    assert math.isnan(s.gyro_misalign_sigma) and math.isnan(s.accel_misalign_sigma)
    # no constant part: the whole bias is the Gauss-Markov process of *_bias_sigma
    assert s.gyro_bias_total_sigma == pytest.approx(2e-6, rel=1e-15)
    assert s.accel_bias_total_sigma == pytest.approx(5e-4, rel=1e-15)
    assert s.gyro_bias_rw == pytest.approx(2e-6 * math.sqrt(2.0 / 3600.0), rel=1e-14)
    # presets keep what they meant: one bias figure, no turn-on part, misalignment unknown
    for name in PRESETS:
        p = preset(name)
        assert p.gyro_bias_turn_on_sigma == 0.0 and math.isnan(p.gyro_misalign_sigma)
        assert p.gyro_bias_sigma == pytest.approx(
            PRESETS[name]["gyro_bias_sigma_deg_per_h"] * DPH, rel=1e-14)


@pytest.mark.parametrize("field, value", [
    ("gyro_bias_turn_on_sigma", -1e-6), ("accel_bias_turn_on_sigma", math.nan),
    ("gyro_bias_turn_on_sigma", math.inf), ("gyro_misalign_sigma", -1e-3),
    ("accel_misalign_sigma", math.inf)])
def test_invalid_new_fields_are_rejected(field, value):
    with pytest.raises(DataValidationError, match=field):
        ImuNoiseSpec(**BASE, **{field: value})


def test_total_sigma_and_driving_noise_split_the_bias():
    s = ImuNoiseSpec(**BASE, gyro_bias_turn_on_sigma=3e-6, accel_bias_turn_on_sigma=1.2e-3)
    assert s.gyro_bias_total_sigma == pytest.approx(math.sqrt(3e-6 ** 2 + 2e-6 ** 2), rel=1e-14)
    assert s.accel_bias_total_sigma == pytest.approx(math.sqrt(1.2e-3 ** 2 + 5e-4 ** 2), rel=1e-14)
    # driving noise from the in-run part alone: a discrete GM x_{k+1} = phi x_k + w with
    # var(w) = sigma^2 (1 - phi^2) has the continuous density q with q dt -> var(w) as dt -> 0
    dt = 1e-3
    phi = math.exp(-dt / 3600.0)
    q_discrete = 5e-4 ** 2 * (1 - phi * phi) / dt
    assert s.accel_bias_rw ** 2 == pytest.approx(q_discrete, rel=1e-5)
    rw = dataclasses.replace(s, bias_corr_time_s=math.inf)
    # random walk: std reaches sigma after 3600 s
    assert rw.gyro_bias_rw ** 2 * 3600.0 == pytest.approx(2e-6 ** 2, rel=1e-14)


def test_boundary_units_of_the_new_keys_and_round_trip():
    s = ImuNoiseSpec.from_boundary_units(
        gyro_arw_deg_per_sqrt_h=0.1, accel_vrw_mps_per_sqrt_h=0.03, gyro_bias_sigma_deg_per_h=0.35,
        accel_bias_sigma_mg=0.05, bias_corr_time_s=3600.0, gyro_bias_turn_on_deg_per_h=1.0,
        accel_bias_turn_on_mg=2.0, gyro_misalign_sigma_mrad=0.5, accel_misalign_sigma_mrad=0.25)
    assert s.gyro_bias_turn_on_sigma == pytest.approx(DPH, rel=1e-14)
    assert s.accel_bias_turn_on_sigma == pytest.approx(2.0 * MG, rel=1e-14)
    assert s.gyro_misalign_sigma == pytest.approx(5e-4, rel=1e-14)
    assert s.accel_misalign_sigma == pytest.approx(2.5e-4, rel=1e-14)
    bu = s.to_boundary_units()
    assert set(bu) == set(NOISE_KEYS)
    assert bu["gyro_bias_turn_on_deg_per_h"] == pytest.approx(1.0, rel=1e-14)
    assert bu["accel_misalign_sigma_mrad"] == pytest.approx(0.25, rel=1e-14)
    back = ImuNoiseSpec.from_boundary_units(**bu)
    for f in dataclasses.fields(ImuNoiseSpec):
        if f.name != "preset":
            assert getattr(back, f.name) == pytest.approx(getattr(s, f.name), rel=1e-13)
    # unknown misalignment survives the round trip as unknown, and NaN specs compare equal
    u = ImuNoiseSpec(**BASE)
    u2 = ImuNoiseSpec.from_boundary_units(**u.to_boundary_units())
    assert math.isnan(u2.gyro_misalign_sigma) and u2 == ImuNoiseSpec.from_boundary_units(
        **u.to_boundary_units()) and hash(u2) == hash(dataclasses.replace(u2))
    assert u2 != dataclasses.replace(u2, gyro_misalign_sigma=1e-3)


def test_noise_from_spec_accepts_the_new_keys():
    s = noise_from_spec({"preset": "tactical", "gyro_bias_sigma_deg_per_h": 0.35,
                         "gyro_bias_turn_on_deg_per_h": 1.0, "accel_bias_turn_on_mg": 1.0,
                         "accel_bias_sigma_mg": 0.05, "gyro_misalign_sigma_mrad": 0.5})
    assert s.gyro_bias_sigma == pytest.approx(0.35 * DPH, rel=1e-14)
    assert s.gyro_bias_turn_on_sigma == pytest.approx(DPH, rel=1e-14)
    assert s.accel_bias_turn_on_sigma == pytest.approx(MG, rel=1e-14)
    assert s.gyro_misalign_sigma == pytest.approx(5e-4, rel=1e-14)
    assert math.isnan(s.accel_misalign_sigma)
    # without a preset the new keys are optional
    explicit = {k: v for k, v in PRESETS["tactical"].items() if k not in OPTIONAL_KEYS}
    s2 = noise_from_spec(explicit)
    assert s2.gyro_bias_turn_on_sigma == 0.0 and math.isnan(s2.gyro_misalign_sigma)
    for bad in (-1.0, math.nan, math.inf, "x"):
        with pytest.raises(ConfigError) as ei:
            noise_from_spec({"preset": "tactical", "gyro_misalign_sigma_mrad": bad})
        assert ei.value.key == "gyro_misalign_sigma_mrad"


def test_presets_still_cover_every_required_key():
    for name, p in PRESETS.items():
        missing = [k for k in NOISE_KEYS if k not in p and k not in OPTIONAL_KEYS]
        assert not missing, (name, missing)
        assert np.isfinite(list(p.values())).all()
