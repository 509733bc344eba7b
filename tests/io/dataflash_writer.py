"""A minimal ArduPilot DataFlash (``.bin``) writer for the tests: pymavlink reads DataFlash logs
(``DFReader``) but has no writer (its tools only copy messages of existing logs).

The format (ArduPilot ``AP_Logger``, the layout ``pymavlink/DFReader.py`` parses): every message
is ``0xA3 0x95 <type byte>`` then its fields, little-endian, packed as its ``FMT`` message
declares; ``FMT`` itself is type 128: ``Type`` (B), ``Length`` (B, whole message with its three
header bytes), ``Name`` (char[4]), ``Format`` (char[16]), ``Columns`` (char[64]). Format letters
(pymavlink's FORMAT_TO_STRUCT): ``Q`` uint64, ``B`` uint8, ``I`` uint32, ``H`` uint16, ``h``
int16, ``f`` float, ``N`` char[16], ``c``/``C`` int16/uint16 x 0.01, ``L`` int32 x 1e-7 (deg),
``e`` int32 x 0.01. Values are given in physical units and scaled here.
"""

from __future__ import annotations

import struct
from pathlib import Path

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
_STRUCT = {"Q": ("Q", None), "B": ("B", None), "I": ("I", None), "H": ("H", None),
           "h": ("h", None), "f": ("f", None), "N": ("16s", None), "c": ("h", 0.01),
           "C": ("H", 0.01), "L": ("i", 1e-7), "e": ("i", 0.01)}

#: name -> (format letters, comma-separated columns): subsets of ArduPilot 4.x messages
MESSAGES = {
    "IMU": ("QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
    "GPS": ("QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"),
    "GPA": ("QBCffffBIHf", "TimeUS,I,VDop,HAcc,VAcc,SAcc,YAcc,VV,SMS,Delta,Und"),
    "BARO": ("QBfff", "TimeUS,I,Alt,Press,Temp"),
    "MAG": ("QBhhh", "TimeUS,I,MagX,MagY,MagZ"),
    "ARSP": ("QBfff", "TimeUS,I,Airspeed,DiffPress,Temp"),
    "XKF1": ("QBccCffffff", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,PN,PE,PD"),
    "POS": ("QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt"),
    "ORGN": ("QBLLe", "TimeUS,Type,Lat,Lng,Alt"),
    "PARM": ("QNf", "TimeUS,Name,Value"),
}


def _pack(fmt: str, values) -> bytes:
    out = []
    for letter, v in zip(fmt, values):
        code, scale = _STRUCT[letter]
        if letter == "N":
            v = str(v).encode()
        elif scale is not None:
            v = int(round(v / scale))
        elif code in "QBIHh":
            v = int(v)
        out.append(struct.pack("<" + code, v))
    return b"".join(out)


def _length(fmt: str) -> int:
    return 3 + struct.calcsize("<" + "".join(_STRUCT[c][0] for c in fmt))


def write_dataflash(path: str | Path, rows: list[tuple[str, tuple]]) -> Path:
    """``rows``: (message name, values in the column order of :data:`MESSAGES`), in log order;
    the FMT messages of the names used are written first."""
    used = list(dict.fromkeys(name for name, _ in rows))
    ids = {name: 130 + k for k, name in enumerate(used)}
    out = bytearray()
    for name in used:
        fmt, cols = MESSAGES[name]
        out += HEAD + bytes([FMT_TYPE]) + struct.pack(
            "<BB4s16s64s", ids[name], _length(fmt), name.encode(), fmt.encode(), cols.encode())
    for name, values in rows:
        out += HEAD + bytes([ids[name]]) + _pack(MESSAGES[name][0], values)
    p = Path(path)
    p.write_bytes(bytes(out))
    return p
