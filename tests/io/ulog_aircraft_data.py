"""Aircraft topics of PX4 ULog files for the reader tests (layouts: subsets of PX4's messages, in
their field order), with values that follow simple laws of time so that what the readers
interpolate has an exact expectation."""

from __future__ import annotations

import numpy as np

from test_ulog import BOOT0_US, LAT0, LON0, _gps, _imu

#: ISA: 1000 m pressure altitude <-> 898.746 hPa (ICAO standard atmosphere table)
P_1000M_PA = 89874.6
H_BARO0 = 500.0
B_FRD = (0.2, 0.01, 0.43)
TAS = 17.5
H_EKF = 488.5
H_ELL = 536.25
YAW_RATE = 0.1  # rad/s, onboard yaw = YAW_RATE * tt
V0 = np.array([1.0, -0.5, 0.2])
A_N = 0.3  # m/s^2, north velocity = V0[0] + A_N * tt

AIR_DATA = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
            ("float", "baro_alt_meter"), ("float", "baro_pressure_pa")]
SENSOR_BARO = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
               ("float", "pressure"), ("float", "temperature")]
VEHICLE_MAG = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
               ("float[3]", "magnetometer_ga")]
SENSOR_MAG = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("float", "x"),
              ("float", "y"), ("float", "z")]
AIRSPEED_VALIDATED = [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s"),
                      ("bool", "airspeed_sensor_measurement_valid"),
                      ("int8_t", "selected_airspeed_index")]
AIRSPEED = [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s")]
GLOBAL_POSITION = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                   ("double", "lat"), ("double", "lon"), ("float", "alt"),
                   ("float", "alt_ellipsoid")]
ATTITUDE = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("float[4]", "q")]
LOCAL_POSITION = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                  ("bool", "xy_valid"), ("bool", "z_valid"), ("bool", "v_xy_valid"),
                  ("bool", "v_z_valid"), ("float", "x"), ("float", "y"), ("float", "z"),
                  ("float", "vx"), ("float", "vy"), ("float", "vz"), ("bool", "xy_global"),
                  ("double", "ref_lat"), ("double", "ref_lon"), ("float", "ref_alt")]


def _stamps(n: int, period_us: int, start_us: int = 0) -> np.ndarray:
    return BOOT0_US + start_us + np.arange(n) * period_us


def tt(ts_us: np.ndarray) -> np.ndarray:
    return (np.asarray(ts_us) - BOOT0_US) / 1e6


def sensors(n: int = 60) -> dict:
    """Barometer (both topics, sensor_baro with a second instance), magnetometer (both), airspeed
    (both), over the 4 s of the IMU of test_ulog."""
    ts = _stamps(n, 50_000, 3000)
    z = np.zeros(n)
    return {
        "vehicle_air_data": (AIR_DATA, {"timestamp": ts + 500, "timestamp_sample": ts,
                                        "baro_alt_meter": H_BARO0 + 0.1 * tt(ts),
                                        "baro_pressure_pa": z + P_1000M_PA}),
        "sensor_baro": (SENSOR_BARO, {"timestamp": ts, "timestamp_sample": ts,
                                      "pressure": z + P_1000M_PA, "temperature": z + 20}),
        "sensor_baro#1": (SENSOR_BARO, {"timestamp": ts + 7, "timestamp_sample": ts + 7,
                                        "pressure": z + 101325.0, "temperature": z + 20}),
        "vehicle_magnetometer": (VEHICLE_MAG, {"timestamp": ts, "timestamp_sample": ts,
                                               "magnetometer_ga": np.tile(B_FRD, (n, 1))}),
        "sensor_mag": (SENSOR_MAG, {"timestamp": ts, "timestamp_sample": ts, "x": z + 1.0,
                                    "y": z + 2.0, "z": z + 3.0}),
        "airspeed_validated": (AIRSPEED_VALIDATED, {
            "timestamp": ts, "true_airspeed_m_s": z + TAS,
            "airspeed_sensor_measurement_valid": np.arange(n) % 10 != 3,
            "selected_airspeed_index": np.where(np.arange(n) < 5, 0, 1)}),
        "airspeed": (AIRSPEED, {"timestamp": ts, "true_airspeed_m_s": z + 9.0}),
    }


def yaw_quat(ts_us) -> np.ndarray:
    psi = YAW_RATE * tt(ts_us)
    return np.column_stack([np.cos(psi / 2), 0 * psi, 0 * psi, np.sin(psi / 2)])


def nav(suffix: str = "", n: int = 30, alt: float = H_EKF, alt_ell: float = H_ELL,
        with_global: bool = True) -> dict:
    """Global position at 10 Hz, attitude at 50 Hz (yaw at a constant rate), local position
    at 25 Hz (velocity linear in time); topic names with ``suffix`` (``_groundtruth``)."""
    tg = _stamps(n, 100_000, 200_000)
    ta = _stamps(5 * n, 20_000, 150_000)
    tl = _stamps(int(2.5 * n) + 4, 40_000, 120_000)
    m = tl.size
    x_n = 12.0 * np.ones(m)
    out = {
        f"vehicle_attitude{suffix}": (ATTITUDE, {"timestamp": ta, "timestamp_sample": ta,
                                                 "q": yaw_quat(ta)}),
        f"vehicle_local_position{suffix}": (LOCAL_POSITION, {
            "timestamp": tl, "timestamp_sample": tl, "xy_valid": np.ones(m, bool),
            "z_valid": np.ones(m, bool), "v_xy_valid": np.ones(m, bool),
            "v_z_valid": np.ones(m, bool), "x": x_n, "y": -3.0 + 0 * x_n, "z": -2.0 + 0 * x_n,
            "vx": V0[0] + A_N * tt(tl), "vy": V0[1] + 0 * x_n, "vz": V0[2] + 0 * x_n,
            "xy_global": np.ones(m, bool), "ref_lat": LAT0 + 0 * x_n, "ref_lon": LON0 + 0 * x_n,
            "ref_alt": alt + 0 * x_n}),
    }
    if with_global:
        out[f"vehicle_global_position{suffix}"] = (GLOBAL_POSITION, {
            "timestamp": tg, "timestamp_sample": tg, "lat": LAT0 + 1e-6 * np.arange(n),
            "lon": LON0 + 0 * tg, "alt": alt + 0 * tg, "alt_ellipsoid": alt_ell + 0 * tg})
    return out


def full_log(**nav_kw) -> dict:
    """IMU + GPS of test_ulog, the aircraft sensors, EKF2's estimate, SITL ground truth."""
    name, fields, d = _gps(True)
    return {"sensor_combined": _imu(), name: (fields, d), **sensors(), **nav(**nav_kw),
            **nav("_groundtruth", alt=0.0, alt_ell=0.0)}
