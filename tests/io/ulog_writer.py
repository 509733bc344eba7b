"""A minimal ULog (PX4 logger format, version 1) writer for the tests; pyulog only reads.

Follows the ULog file format spec (docs.px4.io "ULog File Format"): a 16-byte header (magic
``ULog\\x01\\x12\\x35``, version byte, uint64 start timestamp), then messages ``uint16 size,
uint8 type, payload``: a Flag Bits message ('B') first, Format ('F') definitions
``name:type field;...``, Info ('I'), Add-Logged ('A') subscriptions and Data ('D') messages.
All little-endian.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

MAGIC = b"ULog\x01\x12\x35"
_PACK = {"uint64_t": "Q", "int64_t": "q", "uint32_t": "I", "int32_t": "i", "uint16_t": "H",
         "int16_t": "h", "uint8_t": "B", "int8_t": "b", "float": "f", "double": "d", "bool": "?"}


def _msg(kind: str, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def write_ulog(path: str | Path, topics: dict[str, tuple[list[tuple[str, str]], dict]],
               start_us: int = 0, params: dict[str, float] | None = None) -> Path:
    """``topics``: name -> (fields [(type, name)] with ``type`` like ``float[3]``, data
    {field: array (N,) or (N, k)}). The first field must be ``uint64_t timestamp``. Data messages
    of all topics are interleaved in timestamp order. ``params``: float parameters ('P'
    messages). A key ``"name#1"`` in ``topics`` is instance 1 of ``name`` (defined under
    ``name``, which must come first)."""
    out = bytearray(MAGIC + bytes([1]) + struct.pack("<Q", start_us))
    out += _msg("B", bytes(16) + struct.pack("<QQQ", 0, 0, 0))
    key = b"char[7] sys_name"
    out += _msg("I", bytes([len(key)]) + key + b"slamnav")
    for name, value in (params or {}).items():
        k = f"float {name}".encode()
        out += _msg("P", bytes([len(k)]) + k + struct.pack("<f", value))
    packers = {}
    for name, (fields, _) in topics.items():
        spec = "".join(f"{t} {n};" for t, n in fields)
        if "#" not in name:
            out += _msg("F", f"{name}:{spec}".encode())
        fmt = "<"
        for t, _n in fields:
            base, _, cnt = t.partition("[")
            fmt += (cnt.rstrip("]") if cnt else "") + _PACK[base]
        packers[name] = struct.Struct(fmt)
    items = []
    for msg_id, (name, (fields, data)) in enumerate(topics.items()):
        base, _, inst = name.partition("#")
        out += _msg("A", struct.pack("<BH", int(inst or 0), msg_id) + base.encode())
        n = len(data["timestamp"])
        for i in range(n):
            vals = []
            for _t, f in fields:
                v = np.asarray(data[f])[i]
                vals.extend(np.atleast_1d(v).tolist())
            payload = struct.pack("<H", msg_id) + packers[name].pack(*vals)
            items.append((int(data["timestamp"][i]), msg_id, _msg("D", payload)))
    for _ts, _mid, m in sorted(items, key=lambda x: (x[0], x[1])):
        out += m
    p = Path(path)
    p.write_bytes(bytes(out))
    return p


SENSOR_COMBINED = [("uint64_t", "timestamp"), ("float[3]", "gyro_rad"),
                   ("uint32_t", "gyro_integral_dt"), ("int32_t", "accelerometer_timestamp_relative"),
                   ("float[3]", "accelerometer_m_s2"), ("uint32_t", "accelerometer_integral_dt")]
#: PX4 <= v1.13 vehicle_gps_position (a subset of its fields, in its order)
VEHICLE_GPS_POSITION = [("uint64_t", "timestamp"), ("uint64_t", "time_utc_usec"),
                        ("int32_t", "lat"), ("int32_t", "lon"), ("int32_t", "alt"),
                        ("int32_t", "alt_ellipsoid"), ("float", "s_variance_m_s"),
                        ("float", "eph"), ("float", "epv"), ("float", "vel_n_m_s"),
                        ("float", "vel_e_m_s"), ("float", "vel_d_m_s"), ("uint8_t", "fix_type"),
                        ("bool", "vel_ned_valid")]
#: PX4 >= v1.15 sensor_gps (a subset)
SENSOR_GPS = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
              ("uint32_t", "device_id"), ("double", "latitude_deg"), ("double", "longitude_deg"),
              ("double", "altitude_msl_m"), ("double", "altitude_ellipsoid_m"),
              ("float", "s_variance_m_s"), ("uint8_t", "fix_type"), ("float", "eph"),
              ("float", "epv"), ("float", "vel_n_m_s"), ("float", "vel_e_m_s"),
              ("float", "vel_d_m_s"), ("bool", "vel_ned_valid"), ("uint64_t", "time_utc_usec")]
