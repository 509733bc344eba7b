"""An ArduPilot DataFlash (``.bin``) writer for the tests, on pymavlink's own encoder.

pymavlink (2.4.50, checked in the installed package) has no DataFlash writer API: ``DFReader``
reads logs, and its tools (``mavlogdump.py``, ``mavfixtimedrift.py``) write ``.bin`` files only
by re-serialising messages of a log they read, with ``DFMessage.get_msgbuf()``. That encoder is
used here: each message type is a ``DFFormat`` (pymavlink's format letters, scales and struct
layout, ``FORMAT_TO_STRUCT``), each row a ``DFMessage`` in physical units, serialised by
``get_msgbuf`` (header ``0xA3 0x95 <type>``, then the fields as the ``FMT`` declares; ``FMT``
itself is type 128). This file only chooses the messages and their columns.
"""

from __future__ import annotations

import struct
from pathlib import Path

from pymavlink.DFReader import DFFormat, DFMessage

FMT_TYPE = 0x80
_FMT = DFFormat(FMT_TYPE, "FMT", 89, "BBnNZ", "Type,Length,Name,Format,Columns")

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


def _encode(fmt: DFFormat, values) -> bytes:
    """One message in physical units (pymavlink scales the ``c``/``C``/``L``/``e`` fields)."""
    buf = DFMessage(fmt, [v.encode() if isinstance(v, str) else v for v in values], False,
                    None).get_msgbuf()
    if buf is None:
        raise ValueError(f"pymavlink could not encode {fmt.name} {values!r}")
    return buf


def write_dataflash(path: str | Path, rows: list[tuple[str, tuple]]) -> Path:
    """``rows``: (message name, values in the column order of :data:`MESSAGES`), in log order;
    the FMT messages of the names used are written first."""
    used = list(dict.fromkeys(name for name, _ in rows))
    fmts, out = {}, bytearray()
    for k, name in enumerate(used):
        letters, cols = MESSAGES[name]
        probe = DFFormat(130 + k, name, 0, letters, cols)
        fmts[name] = DFFormat(130 + k, name, 3 + struct.calcsize(probe.msg_struct), letters, cols)
        out += _encode(_FMT, (fmts[name].type, fmts[name].len, name, letters, cols))
    for name, values in rows:
        out += _encode(fmts[name], values)
    p = Path(path)
    p.write_bytes(bytes(out))
    return p
