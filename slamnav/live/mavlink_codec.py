"""slamnav's live samples <-> MAVLink messages (pymavlink's ``common`` dialect; no own parser).

IMU: ``HIGHRES_IMU`` (``xgyro``.. rad/s, ``xacc``.. m/s^2, float32, in the message's FRD body
frame), ``SCALED_IMU`` (mrad/s, mG) and ``RAW_IMU`` (raw counts times the manifest's
:class:`ImuScale`). GNSS: ``GPS_INPUT`` (lat/lon degE7, alt m, NED velocity; ``horiz_accuracy``,
``vert_accuracy``, ``speed_accuracy`` are the 1-sigmas), ``GPS_RAW_INT`` / ``GPS2_RAW`` (alt and
``alt_ellipsoid`` mm, ground speed cm/s and course cdeg; ``h_acc``, ``v_acc`` mm, ``vel_acc``
mm/s). Heights are ellipsoidal: ``alt_ellipsoid`` where the message has it; ``GPS_INPUT``'s
``alt`` is read and written as the ellipsoidal height (slamnav has no geoid model; docs/live.md).
``GPS_RAW_INT`` has no vertical velocity: it is taken as 0 with :data:`UNKNOWN_VD_SIGMA_MPS`.
Every message's ``time_usec`` is the clock (``SCALED_IMU``: ``time_boot_ms``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from ..units import G0_STD
from .samples import GnssSample, ImuSample, Sample

IMU_TYPES = ("HIGHRES_IMU", "SCALED_IMU", "RAW_IMU")
GNSS_TYPES = ("GPS_INPUT", "GPS_RAW_INT", "GPS2_RAW")
#: 1-sigma of the vertical velocity a GPS_RAW_INT fix does not carry (m/s)
UNKNOWN_VD_SIGMA_MPS = 10.0
#: the range error that turns an HDOP/VDOP into a sigma when h_acc / v_acc are 0 (unknown), m
UERE_M = 3.0
#: MAVLink GPS_FIX_TYPE -> RTKLIB Q (fix types below 3D carry no usable position: None)
FIX_TYPE_TO_Q = {3: 5, 4: 4, 5: 2, 6: 1, 7: 5, 8: 6}
Q_TO_FIX_TYPE = {1: 6, 2: 5, 3: 4, 4: 4, 5: 3, 6: 8}
#: GPS_INPUT ignore_flags: none (every field is given)
_GPS_INPUT_IGNORE_NONE = 0
_HIGHRES_FIELDS_ACC_GYRO = 0b111111  # fields_updated: xacc..zgyro


@dataclass(frozen=True)
class ImuScale:
    """Units of SCALED_IMU / RAW_IMU samples: rad/s and m/s^2 per count (the manifest's
    ``[source] gyro_scale`` / ``accel_scale``; the defaults are SCALED_IMU's mrad/s and mG)."""

    gyro: float = 1e-3
    accel: float = 1e-3 * G0_STD


def _us(t: float) -> int:
    return int(round(t * 1e6))


def encode_imu(s: ImuSample) -> mav.MAVLink_highres_imu_message:
    g, a = s.gyro_b, s.accel_b
    nan = float("nan")
    return mav.MAVLink_highres_imu_message(_us(s.t), a[0], a[1], a[2], g[0], g[1], g[2], nan, nan,
                                           nan, nan, nan, nan, nan, _HIGHRES_FIELDS_ACC_GYRO, 0)


def encode_gps_input(s: GnssSample) -> mav.MAVLink_gps_input_message:
    has_v = bool(np.isfinite(s.vel_n).all())
    v = s.vel_n if has_v else np.zeros(3)
    ignore = _GPS_INPUT_IGNORE_NONE if has_v else (8 | 16 | 32)  # vel_horiz, vel_vert, speed_acc
    return mav.MAVLink_gps_input_message(
        _us(s.t), 0, ignore, 0, 0, Q_TO_FIX_TYPE.get(int(s.quality), 3),
        int(round(math.degrees(s.lla[0]) * 1e7)), int(round(math.degrees(s.lla[1]) * 1e7)),
        float(s.lla[2]), 0.0, 0.0, v[0], v[1], v[2],
        float(np.max(s.vel_sigma_n)) if has_v else 0.0,
        float(max(s.pos_sigma_n[0], s.pos_sigma_n[1])), float(s.pos_sigma_n[2]), 10, 0)


def encode_gps_raw_int(s: GnssSample) -> mav.MAVLink_gps_raw_int_message:
    has_v = bool(np.isfinite(s.vel_n).all())
    spd = math.hypot(s.vel_n[0], s.vel_n[1]) if has_v else 0.0
    cog = math.degrees(math.atan2(s.vel_n[1], s.vel_n[0])) % 360.0 if has_v else 0.0
    h_mm = int(round(s.lla[2] * 1e3))
    return mav.MAVLink_gps_raw_int_message(
        _us(s.t), Q_TO_FIX_TYPE.get(int(s.quality), 3),
        int(round(math.degrees(s.lla[0]) * 1e7)), int(round(math.degrees(s.lla[1]) * 1e7)),
        h_mm, 65535, 65535, int(round(spd * 100)) if has_v else 65535,
        int(round(cog * 100)) % 36000 if has_v else 65535, 10, h_mm,
        int(round(max(s.pos_sigma_n[0], s.pos_sigma_n[1]) * 1e3)),
        int(round(s.pos_sigma_n[2] * 1e3)),
        int(round(float(np.max(s.vel_sigma_n[:2])) * 1e3)) if has_v else 0, 0, 0)


ENCODERS = {"GPS_INPUT": encode_gps_input, "GPS_RAW_INT": encode_gps_raw_int}


def decode(msg, scale: ImuScale = ImuScale()) -> Sample | None:
    """The sample a message carries, or None (another message type, or a GNSS message without a
    3D fix)."""
    kind = msg.get_type()
    if kind == "HIGHRES_IMU":
        return ImuSample(msg.time_usec / 1e6, np.array([msg.xgyro, msg.ygyro, msg.zgyro], float),
                         np.array([msg.xacc, msg.yacc, msg.zacc], float))
    if kind in ("SCALED_IMU", "RAW_IMU"):
        t = msg.time_boot_ms / 1e3 if kind == "SCALED_IMU" else msg.time_usec / 1e6
        return ImuSample(t, np.array([msg.xgyro, msg.ygyro, msg.zgyro], float) * scale.gyro,
                         np.array([msg.xacc, msg.yacc, msg.zacc], float) * scale.accel)
    if kind == "GPS_INPUT":
        return _decode_gps_input(msg)
    if kind in ("GPS_RAW_INT", "GPS2_RAW"):
        return _decode_gps_raw(msg)
    return None


def _lat_lon(msg) -> tuple[float, float]:
    return math.radians(msg.lat * 1e-7), math.radians(msg.lon * 1e-7)


def _decode_gps_input(msg) -> GnssSample | None:
    q = FIX_TYPE_TO_Q.get(int(msg.fix_type))
    if q is None:
        return None
    lat, lon = _lat_lon(msg)
    h_sig = msg.horiz_accuracy if msg.horiz_accuracy > 0 else UERE_M * max(msg.hdop, 1.0)
    v_sig = msg.vert_accuracy if msg.vert_accuracy > 0 else UERE_M * max(msg.vdop, 1.5)
    has_v = not (msg.ignore_flags & (8 | 16)) and msg.speed_accuracy > 0
    vel = np.array([msg.vn, msg.ve, msg.vd], float) if has_v else np.full(3, np.nan)
    vsig = np.full(3, float(msg.speed_accuracy)) if has_v else np.full(3, np.nan)
    return GnssSample(msg.time_usec / 1e6, np.array([lat, lon, float(msg.alt)]), vel,
                      np.array([h_sig, h_sig, v_sig], float), vsig, q)


def _decode_gps_raw(msg) -> GnssSample | None:
    q = FIX_TYPE_TO_Q.get(int(msg.fix_type))
    if q is None:
        return None
    lat, lon = _lat_lon(msg)
    h = (msg.alt_ellipsoid if msg.alt_ellipsoid != 0 else msg.alt) * 1e-3
    h_sig = msg.h_acc * 1e-3 if msg.h_acc > 0 else UERE_M * _dop(msg.eph, 1.0)
    v_sig = msg.v_acc * 1e-3 if msg.v_acc > 0 else UERE_M * _dop(msg.epv, 1.5)
    has_v = msg.vel != 65535 and msg.cog != 65535 and msg.vel_acc > 0
    if has_v:
        spd, cog = msg.vel * 1e-2, math.radians(msg.cog * 1e-2)
        vel = np.array([spd * math.cos(cog), spd * math.sin(cog), 0.0])
        vs = msg.vel_acc * 1e-3
        vsig = np.array([vs, vs, UNKNOWN_VD_SIGMA_MPS])
    else:
        vel, vsig = np.full(3, np.nan), np.full(3, np.nan)
    return GnssSample(msg.time_usec / 1e6, np.array([lat, lon, h]), vel,
                      np.array([h_sig, h_sig, v_sig], float), vsig, q)


def _dop(v: int, default: float) -> float:
    """An eph/epv field (DOP x 100; 65535 unknown) as a DOP."""
    return default if v in (0, 65535) else v * 1e-2
