"""Validation of the data model at construction: bad input is refused with its location."""

import dataclasses

import numpy as np
import pytest

from slamnav.errors import DataValidationError, SlamnavError
from slamnav.imu_presets import noise_from_spec, preset, PRESETS
from slamnav.errors import ConfigError
from slamnav.types import FlightLog, GnssFixes, ImuSamples, Trajectory, ImuNoiseSpec


def _imu(n=10):
    t = np.arange(n) * 0.01
    return t, np.zeros((n, 3)), np.tile([0, 0, -9.8], (n, 1))


def test_imu_nonfinite_is_refused_with_index():
    t, g, a = _imu()
    g[4, 1] = np.nan
    with pytest.raises(DataValidationError) as e:
        ImuSamples(t, g, a)
    assert e.value.stream == "imu" and e.value.index == 4
    assert "imu[4]" in str(e.value) and "gyro" in str(e.value)


def test_imu_time_backwards_and_duplicates():
    t, g, a = _imu()
    t2 = t.copy()
    t2[6] = t2[4]
    with pytest.raises(DataValidationError, match=r"imu\[6\].*backwards"):
        ImuSamples(t2, g, a)
    t3 = t.copy()
    t3[3] = t3[2]
    with pytest.raises(DataValidationError, match=r"imu\[3\].*duplicated"):
        ImuSamples(t3, g, a)


def test_mismatched_lengths():
    t, g, a = _imu()
    with pytest.raises(DataValidationError, match="rows"):
        ImuSamples(t, g[:-1], a)
    with pytest.raises(DataValidationError, match="shape"):
        ImuSamples(t, g[:, :2], a)


def test_arrays_are_read_only_and_copied():
    t, g, a = _imu()
    s = ImuSamples(t, g, a)
    g[0, 0] = 5.0  # mutating the input does not change the container
    assert s.gyro[0, 0] == 0.0
    with pytest.raises(ValueError):
        s.gyro[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.t = t


def test_gaps_are_reported_not_filled():
    t, g, a = _imu(100)
    t = t.copy()
    t[50:] += 1.0
    s = ImuSamples(t, g, a)
    gaps = s.gaps()
    assert len(gaps) == 1 and gaps[0][0] == pytest.approx(0.49) and gaps[0][1] == pytest.approx(1.50)
    assert len(s) == 100


def test_gnss_validation():
    t = np.arange(5.0)
    lla = np.tile([0.7, 0.2, 100.0], (5, 1))
    sig = np.ones((5, 3))
    g = GnssFixes(t, lla, sig)
    assert not g.has_vel.any() and (g.quality == 1).all()
    bad = sig.copy()
    bad[2, 0] = 0.0
    with pytest.raises(DataValidationError, match=r"gnss\[2\]"):
        GnssFixes(t, lla, bad)
    vel = np.ones((5, 3))
    vel[1, 0] = np.nan  # partially NaN row
    with pytest.raises(DataValidationError, match=r"gnss\[1\]"):
        GnssFixes(t, lla, sig, vel, np.ones((5, 3)))
    vel = np.ones((5, 3))
    with pytest.raises(DataValidationError, match="vel_sigma_n"):
        GnssFixes(t, lla, sig, vel, None)


def test_streams_must_overlap_imu(tiny_log):
    g = tiny_log.gnss
    far = GnssFixes(g.t + 1000.0, g.lla, g.pos_sigma_n)
    with pytest.raises(DataValidationError, match="does not overlap"):
        tiny_log.replace(gnss=far)


def test_trajectory_normalises_quaternions_and_checks_cov():
    n = 4
    q = np.tile([2.0, 0, 0, 0], (n, 1))
    tr = Trajectory(np.arange(n), np.zeros((n, 3)), np.zeros((n, 3)), q)
    np.testing.assert_allclose(tr.q_nb[:, 0], 1.0)
    with pytest.raises(DataValidationError, match="together"):
        Trajectory(np.arange(n), np.zeros((n, 3)), np.zeros((n, 3)), q, cov_t=np.arange(2))


def test_without_truth(tiny_log):
    est_view = tiny_log.without_truth()
    assert est_view.truth is None and est_view.landmarks_truth is None
    assert est_view.imu_errors_truth is None and est_view.imu is tiny_log.imu


def test_every_error_is_a_slamnav_error():
    assert issubclass(DataValidationError, SlamnavError)
    assert issubclass(ConfigError, SlamnavError)


def test_noise_units_round_trip():
    for name in PRESETS:
        spec = preset(name)
        back = ImuNoiseSpec.from_boundary_units(**spec.to_boundary_units(), preset=name)
        np.testing.assert_allclose(dataclasses.astuple(back)[:7], dataclasses.astuple(spec)[:7],
                                   rtol=1e-12)


def test_noise_unit_conversion_values():
    s = ImuNoiseSpec.from_boundary_units(gyro_arw_deg_per_sqrt_h=60.0, accel_vrw_mps_per_sqrt_h=60.0,
                                         gyro_bias_sigma_deg_per_h=3600.0, accel_bias_sigma_mg=1000.0,
                                         bias_corr_time_s=100.0)
    assert s.gyro_arw == pytest.approx(np.radians(1.0))  # 60 deg/sqrt(h) = 1 deg/sqrt(s)
    assert s.accel_vrw == pytest.approx(1.0)
    assert s.gyro_bias_sigma == pytest.approx(np.radians(1.0))  # 3600 deg/h = 1 deg/s
    assert s.accel_bias_sigma == pytest.approx(9.80665)
    assert s.gyro_bias_rw == pytest.approx(np.radians(1.0) * np.sqrt(2 / 100.0))


def test_noise_spec_errors_name_the_key():
    with pytest.raises(ConfigError, match="gyro_arw_deg_per_sqrt_hh"):
        noise_from_spec({"preset": "tactical", "gyro_arw_deg_per_sqrt_hh": 1.0})
    with pytest.raises(ConfigError, match="unknown IMU noise preset 'nope'"):
        noise_from_spec({"preset": "nope"})
    with pytest.raises(ConfigError, match="accel_vrw_mps_per_sqrt_h"):
        noise_from_spec({"gyro_arw_deg_per_sqrt_h": 0.1})
    with pytest.raises(ConfigError, match="accel_bias_sigma_mg"):
        noise_from_spec({"preset": "tactical", "accel_bias_sigma_mg": -1.0})
    s = noise_from_spec({"preset": "tactical", "accel_bias_sigma_mg": 2.0})
    assert s.accel_bias_sigma == pytest.approx(2e-3 * 9.80665)
    assert s.gyro_arw == preset("tactical").gyro_arw


# ----------------------------------------------------------------- aircraft sensor streams

def _imu_log(**streams):
    from slamnav.types import FlightLog, FlightMeta, ImuNoiseSpec, ImuSamples
    t = np.arange(0.0, 10.0, 0.01)
    imu = ImuSamples(t, np.zeros((t.size, 3)), np.zeros((t.size, 3)))
    noise = ImuNoiseSpec(1e-4, 1e-3, 1e-5, 1e-3, 3600.0)
    return FlightLog(meta=FlightMeta(name="x", imu_noise=noise), imu=imu, **streams)


def test_aircraft_streams_validate_and_ride_on_the_log():
    from slamnav.types import AirspeedSamples, BaroSamples, MagSamples
    t = np.arange(0.0, 10.0, 0.1)
    baro = BaroSamples(t, np.linspace(100, 110, t.size), np.full(t.size, 0.5))
    mag = MagSamples(t, np.tile([0.2, 0.0, 0.4], (t.size, 1)), np.full((t.size, 3), 0.005))
    arsp = AirspeedSamples(t, np.full(t.size, 18.0), np.full(t.size, 0.7))
    log = _imu_log(baro=baro, mag=mag, airspeed=arsp)
    assert len(log.baro) == len(log.mag) == len(log.airspeed) == t.size
    assert not log.mag.field_b.flags.writeable
    with pytest.raises(DataValidationError, match="sigma_m must be > 0"):
        BaroSamples(t, np.zeros(t.size), np.zeros(t.size))
    with pytest.raises(DataValidationError, match="time goes backwards"):
        AirspeedSamples(t[::-1], np.ones(t.size), np.ones(t.size))
    with pytest.raises(DataValidationError, match="does not overlap"):
        _imu_log(baro=BaroSamples(t + 100.0, np.zeros(t.size), np.ones(t.size)))


def test_without_truth_drops_the_onboard_estimate():
    from slamnav.types import Trajectory
    t = np.array([0.0, 1.0])
    onboard = Trajectory(t, np.zeros((2, 3)), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    log = _imu_log(onboard=onboard)
    assert log.onboard is not None and log.without_truth().onboard is None
