"""PX4 ULog aircraft sensors: barometer, magnetometer, airspeed (instance 0 of each topic).

- Barometer: ``vehicle_air_data.baro_alt_meter`` (m above mean sea level by the ISA with PX4's
  QNH), else ``sensor_baro.pressure`` (Pa) turned into ISA pressure altitude
  (:func:`.atmosphere.pressure_altitude_m`, standard sea-level pressure).
- Magnetometer: ``vehicle_magnetometer.magnetometer_ga[3]`` (calibrated, gauss, body FRD), else
  ``sensor_mag`` ``x, y, z`` (gauss, rotated to the board's FRD by PX4's driver but without the
  hard/soft-iron calibration: logged as a warning).
- Airspeed: ``airspeed_validated.true_airspeed_m_s`` where a real sensor was selected
  (``selected_airspeed_index > 0`` and ``airspeed_sensor_measurement_valid``, where logged), else
  ``airspeed.true_airspeed_m_s``.

Stamps: ``timestamp_sample`` where logged and non-zero, else ``timestamp``; on the clock of the
IMU and GNSS of the same log (:func:`.ulog.to_clock`). Rows with a non-finite value are dropped
(logged). Sigmas: the log's EKF2 tuning (``EKF2_BARO_NOISE`` m, ``EKF2_MAG_NOISE`` gauss,
``EKF2_EAS_NOISE`` m/s) where the log records it, else NaN for the manifest to fill.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from .assembly import sensor_stream
from .atmosphere import pressure_altitude_m
from .streams import MAX_HEIGHT_M, MAX_SPEED_MPS, SensorStream
from .ulog import first_field, log_params, to_clock, topics_of

log = logging.getLogger(__name__)

BARO_TOPICS = ("vehicle_air_data", "sensor_baro")
MAG_TOPICS = ("vehicle_magnetometer", "sensor_mag")
AIRSPEED_TOPICS = ("airspeed_validated", "airspeed")
#: a field beyond this is garbage, not the Earth's (0.25 .. 0.65 G)
MAX_MAG_GAUSS = 100.0

def present_topic(topics: dict, names: tuple[str, ...]) -> tuple[str, dict] | None:
    """The first of ``names`` with at least one message, as (name, fields)."""
    for n in names:
        if n in topics and topics[n].get("timestamp", np.zeros(0)).size:
            return n, topics[n]
    return None


def sample_stamps(d: dict) -> np.ndarray:
    """``timestamp_sample`` where logged and non-zero throughout, else ``timestamp`` (us)."""
    ts = first_field(d, "timestamp_sample")
    if ts is None or not (ts > 0).all():
        ts = d["timestamp"]
    return ts.astype(np.int64)


def _field(d: dict, name: str, topic: str, path) -> np.ndarray:
    if name not in d:
        raise LogFormatError(f"{topic} has no {name} field (found {', '.join(sorted(d))[:200]})",
                             path=path)
    return d[name].astype(float)


def _stream(kind: str, path: Path, topics: dict, topic: str, ts: np.ndarray, values: np.ndarray,
            sigma: float | None, axes: str | None = None) -> SensorStream:
    return sensor_stream(kind, path, topic, ts, values, sigma,
                         lambda us: to_clock(us, topics, path), axes)


def _require(topics: dict, names: tuple[str, ...], what: str, path) -> tuple[str, dict]:
    got = present_topic(topics, names)
    if got is None:
        raise LogFormatError(f"no {what} topic ({' or '.join(names)}) in the log", path=path)
    return got


def read_ulog_baro(path: str | Path, opts=None) -> SensorStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        topics = topics_of(path)
        name, d = _require(topics, BARO_TOPICS, "barometer", path)
        if name == "vehicle_air_data":
            h = _field(d, "baro_alt_meter", name, path)
        else:
            h = pressure_altitude_m(_field(d, "pressure", name, path))
        if (np.abs(np.nan_to_num(h)) > MAX_HEIGHT_M).any():
            raise LogFormatError(f"{name}: barometric height beyond {MAX_HEIGHT_M:g} m: not a "
                                 f"plausible value (message {int(np.argmax(np.abs(h) > MAX_HEIGHT_M))})",
                                 path=path)
        return _stream("baro", path, topics, name, sample_stamps(d), h,
                       log_params(path).get("EKF2_BARO_NOISE"))


def read_ulog_mag(path: str | Path, opts=None) -> SensorStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        topics = topics_of(path)
        name, d = _require(topics, MAG_TOPICS, "magnetometer", path)
        cols = ([f"magnetometer_ga[{i}]" for i in range(3)] if name == "vehicle_magnetometer"
                else ["x", "y", "z"])
        b = np.column_stack([_field(d, c, name, path) for c in cols])
        big = np.linalg.norm(np.nan_to_num(b), axis=1) > MAX_MAG_GAUSS
        if big.any():
            raise LogFormatError(f"{name}: field beyond {MAX_MAG_GAUSS:g} gauss at message "
                                 f"{int(np.argmax(big))}: not a plausible value", path=path)
        if name == "sensor_mag":
            log.warning("%s: no vehicle_magnetometer: the raw sensor_mag is used, without the "
                        "autopilot's hard/soft-iron calibration", path)
        return _stream("mag", path, topics, name, sample_stamps(d), b,
                       log_params(path).get("EKF2_MAG_NOISE"), axes="frd")


def _validated_rows(d: dict) -> np.ndarray:
    """Rows of ``airspeed_validated`` that are a real sensor's measurement."""
    n = d["timestamp"].size
    ok = np.ones(n, bool)
    sel = first_field(d, "selected_airspeed_index")
    if sel is not None:
        ok &= sel.astype(np.int64) > 0
    valid = first_field(d, "airspeed_sensor_measurement_valid")
    if valid is not None:
        ok &= valid.astype(bool)
    return ok


def read_ulog_airspeed(path: str | Path, opts=None) -> SensorStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        topics = topics_of(path)
        name, d = _require(topics, AIRSPEED_TOPICS, "airspeed", path)
        if name == "airspeed_validated":
            rows = _validated_rows(d)
            if not rows.any() and present_topic(topics, ("airspeed",)) is not None:
                log.info("%s: airspeed_validated has no sensor measurement: airspeed used", path)
                name, d, rows = "airspeed", topics["airspeed"], None
            if rows is not None:
                d = {k: v[rows] for k, v in d.items()}
        tas = _field(d, "true_airspeed_m_s", name, path)
        if (np.abs(np.nan_to_num(tas)) > MAX_SPEED_MPS).any():
            raise LogFormatError(f"{name}: airspeed beyond {MAX_SPEED_MPS:g} m/s: not a plausible "
                                 "value", path=path)
        return _stream("airspeed", path, topics, name, sample_stamps(d), tas,
                       log_params(path).get("EKF2_EAS_NOISE"))
