"""PX4 ULog (``.ulg``) via pyulog: the IMU from ``sensor_combined``, GNSS from the GPS topic.

IMU (``sensor_combined``, multi-instance 0): ``gyro_rad[3]`` (older logs: ``gyro_rad_s[3]``) rad/s
at ``timestamp``; ``accelerometer_m_s2[3]`` m/s^2 at ``timestamp + accelerometer_timestamp_relative``
(interpolated onto the gyro stamps when the relative stamp is valid and non-zero). PX4's body
frame is FRD.

GNSS: ``sensor_gps`` (PX4 v1.14 and later) or ``vehicle_gps_position`` (all versions), whichever
has more messages (PX4 often logs one at a reduced rate), instance 0. Field names of both generations: ``lat``/``lon`` (int, 1e-7 deg) or ``latitude_deg``/
``longitude_deg``; ``alt_ellipsoid`` (mm) or ``altitude_ellipsoid_m``, falling back to the MSL
``alt``/``altitude_msl_m`` with a warning when no ellipsoidal height is logged; ``eph``/``epv`` (m)
as the north/east and down 1-sigma; ``vel_n_m_s, vel_e_m_s, vel_d_m_s`` where ``vel_ned_valid``
with ``s_variance_m_s`` (a speed 1-sigma, despite its name) per axis; ``timestamp_sample`` when
present, else ``timestamp``. ``fix_type`` maps to RTKLIB's Q: 6 RTK fixed -> 1, 5 RTK float -> 2,
4 DGPS -> 4, 3 3-D fix -> 5; rows with no 3-D fix (0, 1, 2, 8 extrapolated) are dropped.

Time system: ULog stamps are microseconds since boot. When the GPS topic logs ``time_utc_usec``
the boot clock is tied to UTC by the median of ``time_utc_usec - timestamp`` over the valid fixes
(receiver latency, a few tens of ms, is not corrected) and everything is put on GPS seconds
(leap seconds added). Without it the streams stay on that log's boot clock.

The aircraft sensors of the same log: :mod:`.ulog_sensors`; EKF2's estimate and the SITL ground
truth: :mod:`.ulog_nav`; which streams a file holds: :mod:`.ulog_available`.
"""

from __future__ import annotations

import contextlib
import functools
import io
import logging
import os
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...file_guards import MAX_BINARY_LOG_BYTES, check_regular_file, log_format_error
from .gpstime import gps_minus_utc
from .streams import (GnssStream, ImuStream, ReadOptions, check_gnss_units,
                      check_imu_units, boot_to_gps_clock, monotonic)

log = logging.getLogger(__name__)

IMU_TOPIC = "sensor_combined"
GPS_TOPICS = ("sensor_gps", "vehicle_gps_position")
_GYRO = ("gyro_rad", "gyro_rad_s")
_ACCEL = ("accelerometer_m_s2",)
_REL_INVALID = 2**31 - 1  # PX4's RELATIVE_TIMESTAMP_INVALID
_FIX_TO_Q = {6: 1, 5: 2, 4: 4, 3: 5}
_UNIX_TO_GPS_EPOCH_US = 315964800 * 1_000_000


#: the topics slamnav reads (the aircraft sensors and navigation solutions: ulog_sensors.py,
#: ulog_nav.py); only these are parsed
AIRCRAFT_TOPICS = ("vehicle_air_data", "sensor_baro", "vehicle_magnetometer", "sensor_mag",
                   "airspeed_validated", "airspeed")
NAV_TOPICS = ("vehicle_global_position", "vehicle_attitude", "vehicle_local_position",
              "vehicle_global_position_groundtruth", "vehicle_attitude_groundtruth",
              "vehicle_local_position_groundtruth")
#: EKF2 tuning parameters read from the log (default sigmas of the aircraft sensors)
PARAMS = ("EKF2_BARO_NOISE", "EKF2_MAG_NOISE", "EKF2_EAS_NOISE")


@functools.lru_cache(maxsize=4)
def _parse(path: str, mtime_ns: int, size: int) -> tuple[dict, dict]:
    """Topics of interest as {name: {field: array}} (instance 0: a second baro or magnetometer
    is not read), and the parameters of :data:`PARAMS` the log has. Cached per file version."""
    from pyulog import ULog

    out = io.StringIO()
    try:
        # open the file here: pyulog leaks its own handle when parsing fails
        with open(path, "rb") as fh, contextlib.redirect_stdout(out):
            ulog = ULog(fh, message_name_filter_list=[IMU_TOPIC, *GPS_TOPICS, *AIRCRAFT_TOPICS,
                                                      *NAV_TOPICS],
                        disable_str_exceptions=True)
    except Exception as e:  # pyulog raises assorted errors on corrupt files
        raise LogFormatError(f"not a readable ULog file ({type(e).__name__}: {e})"[:300],
                             path=path) from None
    if out.getvalue():
        log.debug("%s: pyulog said: %s", path, out.getvalue().strip()[:500])
    if getattr(ulog, "file_corruption", False) or getattr(ulog, "_file_corrupt", False):
        log.warning("%s: pyulog reports a corrupted section; the readable part is used", path)
    topics: dict = {}
    for d in ulog.data_list:
        if d.multi_id == 0 and d.name not in topics:
            topics[d.name] = {k: np.asarray(v) for k, v in d.data.items()}
    others = sorted({d.name for d in ulog.data_list if d.multi_id > 0})
    if others:
        log.info("%s: instance 0 read of the multi-instance topics %s", path, ", ".join(others))
    params = {k: ulog.initial_parameters[k] for k in PARAMS if k in ulog.initial_parameters}
    return topics, params


def topics_of(path: Path) -> dict:
    return _parsed(path)[0]


def log_params(path: Path) -> dict:
    """The EKF2 parameters of :data:`PARAMS` the log records (name -> value)."""
    return _parsed(path)[1]


def _parsed(path: Path) -> tuple[dict, dict]:
    check_regular_file(path, MAX_BINARY_LOG_BYTES, log_format_error)
    st = os.stat(path)
    return _parse(str(path), st.st_mtime_ns, st.st_size)


def _vec(topic: dict, names: tuple[str, ...], what: str, path) -> np.ndarray:
    for n in names:
        cols = [f"{n}[{i}]" for i in range(3)]
        if all(c in topic for c in cols):
            return np.column_stack([topic[c].astype(float) for c in cols])
    raise LogFormatError(f"{IMU_TOPIC} has no {what} field (looked for {', '.join(names)}; "
                         f"found {', '.join(sorted(topic))[:200]})", path=path)


def first_field(topic: dict, *names: str) -> np.ndarray | None:
    for n in names:
        if n in topic:
            return topic[n]
    return None


def _gps_topic(topics: dict) -> tuple[str, dict] | None:
    """The GPS topic with the most messages (PX4 logs the same receiver's fixes as both, often
    one of them at a reduced rate); ``sensor_gps`` on a tie."""
    best = None
    for name in GPS_TOPICS:
        n = topics[name].get("timestamp", np.zeros(0)).size if name in topics else 0
        if n and (best is None or n > best[0]):
            best = (n, name)
    return None if best is None else (best[1], topics[best[1]])


def _utc_offset_us(topics: dict) -> int | None:
    """Median of ``time_utc_usec - timestamp`` over the GPS rows that have UTC."""
    g = _gps_topic(topics)
    if g is None or "time_utc_usec" not in g[1]:
        return None
    ts = g[1]["timestamp"].astype(np.int64)
    utc = g[1]["time_utc_usec"].astype(np.int64)
    ok = (utc > 0) & (ts > 0)
    if not ok.any():
        return None
    return int(np.median(utc[ok] - ts[ok]))


def to_clock(boot_us: np.ndarray, topics: dict, path: Path) -> tuple[int, np.ndarray, str]:
    off = _utc_offset_us(topics)
    if off is not None and boot_us.size:  # UTC -> GPS: the epochs' difference and leap seconds
        utc0_us = int(boot_us[0]) + off - _UNIX_TO_GPS_EPOCH_US
        off = off - _UNIX_TO_GPS_EPOCH_US + gps_minus_utc(utc0_us / 1e6) * 1_000_000
    elif off is not None:
        off = off - _UNIX_TO_GPS_EPOCH_US
    return boot_to_gps_clock(boot_us, off, path, "ulog", "GPS UTC time")


def read_ulog_imu(path: str | Path, opts: ReadOptions = ReadOptions()) -> ImuStream:
    # casts of corrupted fields may overflow or give NaN: that is checked explicitly below
    with np.errstate(all="ignore"):
        return _read_ulog_imu(Path(path))


def read_ulog_gnss(path: str | Path, opts: ReadOptions = ReadOptions()) -> GnssStream:
    with np.errstate(all="ignore"):
        return _read_ulog_gnss(Path(path))


def _read_ulog_imu(path: Path) -> ImuStream:
    topics = topics_of(path)
    sc = topics.get(IMU_TOPIC)
    if sc is None or sc.get("timestamp", np.zeros(0)).size < 2:
        raise LogFormatError(f"no {IMU_TOPIC} messages (found topics: "
                             f"{', '.join(sorted(topics)) or 'none'})", path=path)
    ts = sc["timestamp"].astype(np.int64)
    gyro = _vec(sc, _GYRO, "gyro", path)
    accel = _vec(sc, _ACCEL, "accelerometer", path)
    keep = monotonic(ts, path, IMU_TOPIC)
    ts, gyro, accel = ts[keep], gyro[keep], accel[keep]
    if not (np.isfinite(gyro).all() and np.isfinite(accel).all()):
        bad = int(np.argmax(~(np.isfinite(gyro).all(1) & np.isfinite(accel).all(1))))
        raise LogFormatError(f"non-finite {IMU_TOPIC} sample at message {bad}", path=path)
    rel = sc.get("accelerometer_timestamp_relative")
    if rel is not None and ts.size > 1:
        rel = rel.astype(np.int64)[keep]
        ok = rel != _REL_INVALID
        if ok.all() and (rel != 0).any():
            ta = ts + rel
            if (np.diff(ta) > 0).all():
                accel = np.column_stack([np.interp(ts, ta, accel[:, i]) for i in range(3)])
    check_imu_units(gyro, accel, str(path))
    t0, t, clock = to_clock(ts, topics, path)
    return ImuStream(t0_s=t0, t=t, gyro=gyro, accel=accel, clock=clock, source=str(path),
                     axes="frd")


def _read_ulog_gnss(path: Path) -> GnssStream:
    topics = topics_of(path)
    g = _gps_topic(topics)
    if g is None:
        raise LogFormatError(f"no GPS topic ({' or '.join(GPS_TOPICS)}) in the log", path=path)
    name, d = g
    if "latitude_deg" in d and "longitude_deg" in d:
        lat, lon = d["latitude_deg"].astype(float), d["longitude_deg"].astype(float)
    elif "lat" in d and "lon" in d:
        lat, lon = d["lat"].astype(float) * 1e-7, d["lon"].astype(float) * 1e-7
    else:
        raise LogFormatError(f"{name} has no latitude/longitude fields", path=path)
    h = first_field(d, "altitude_ellipsoid_m", "alt_ellipsoid")
    scale = 1.0 if "altitude_ellipsoid_m" in d else 1e-3
    if h is None or not np.any(h):
        h = first_field(d, "altitude_msl_m", "alt")
        scale = 1.0 if "altitude_msl_m" in d else 1e-3
        if h is None:
            raise LogFormatError(f"{name} has no altitude field", path=path)
        log.warning("%s: no ellipsoidal height logged: using the MSL altitude (vertical offset "
                    "by the geoid undulation)", path)
    h = h.astype(float) * scale
    ts = first_field(d, "timestamp_sample")
    if ts is None or not (ts > 0).all():
        ts = d["timestamp"]
    ts = ts.astype(np.int64)
    fix = first_field(d, "fix_type")
    fix = np.full(ts.size, 3) if fix is None else fix.astype(np.int64)
    q = np.array([_FIX_TO_Q.get(int(f), 0) for f in fix], dtype=np.int64)
    good = (q > 0) & np.isfinite(lat) & np.isfinite(lon) & np.isfinite(h) \
        & (np.abs(lat) <= 90) & (np.abs(lon) <= 180)
    if not good.any():
        raise LogFormatError(f"{name} has no 3-D fix", path=path)
    n = ts.size
    eph = first_field(d, "eph")
    epv = first_field(d, "epv")
    sig = np.column_stack([np.full(n, np.nan) if eph is None else eph.astype(float)] * 2
                          + [np.full(n, np.nan) if epv is None else epv.astype(float)])
    sig[~(np.isfinite(sig) & (sig > 0))] = np.nan
    vel = np.full((n, 3), np.nan)
    vsig = np.full((n, 3), np.nan)
    if all(k in d for k in ("vel_n_m_s", "vel_e_m_s", "vel_d_m_s")):
        v = np.column_stack([d[k].astype(float) for k in ("vel_n_m_s", "vel_e_m_s", "vel_d_m_s")])
        valid = d.get("vel_ned_valid", np.ones(n)).astype(bool) & np.isfinite(v).all(1)
        vel[valid] = v[valid]
        s = d.get("s_variance_m_s")
        if s is not None:
            s = s.astype(float)
            okv = valid & np.isfinite(s) & (s > 0)
            vsig[okv] = s[okv, None]
    sel = np.flatnonzero(good)
    sel = sel[monotonic(ts[sel], path, name)]
    lla_deg = np.column_stack([lat, lon, h])[sel]
    check_gnss_units(lla_deg, vel[sel], str(path), None, (sig[sel], vsig[sel]))
    t0, t, clock = to_clock(ts[sel], topics, path)
    lla = np.column_stack([np.radians(lla_deg[:, :2]), lla_deg[:, 2]])
    return GnssStream(t0_s=t0, t=t, lla=lla, pos_sigma_n=sig[sel], vel_n=vel[sel],
                      vel_sigma_n=vsig[sel], quality=q[sel], clock=clock, source=str(path))
