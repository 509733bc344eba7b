"""ArduPilot DataFlash ``.bin`` logs through pymavlink's ``DFReader_binary`` (no parser of our own).

Messages read (instance 0 of each: ``I == 0`` where the message has an instance column; EKF core
``C == 0`` for ``XKF1``), with pymavlink's unit multipliers applied:

- ``IMU``: ``GyrX, GyrY, GyrZ`` rad/s, ``AccX, AccY, AccZ`` m/s^2, body FRD (ArduPilot's body
  frame), at ``TimeUS``;
- ``GPS``: ``Status`` (ArduPilot's fix type: 3 3-D -> Q 5, 4 DGPS -> 4, 5 RTK float -> 2, 6 RTK
  fixed -> 1; below 3 dropped), ``Lat, Lng`` deg, ``Alt`` m above mean sea level (the ellipsoidal
  height is ``Alt - Und`` where ``GPA`` logs the geoid undulation ``Und``; else the MSL altitude
  is used, with a warning), ``Spd`` m/s over ``GCrs`` deg and ``VZ`` m/s (down) as the NED
  velocity; ``GPA`` (matched by ``TimeUS``): ``HAcc``, ``VAcc`` m as position sigmas, ``SAcc`` m/s
  as the velocity sigma;
- barometer, magnetometer, airspeed, onboard estimate: :mod:`.dataflash_sensors`.

Time: ``TimeUS`` is microseconds since boot. GPS rows with a 3-D fix give GPS time
(``GWk * 604800 + GMS / 1000``); the boot clock is tied to it by the median of the differences and
every stream is put on GPS seconds. Without a fix the streams stay on the log's boot clock.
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
from .streams import GnssStream, ImuStream, ReadOptions, check_gnss_units, \
    check_imu_units
from .streams import boot_to_gps_clock, monotonic

log = logging.getLogger(__name__)

#: the message types slamnav reads
TYPES = ("IMU", "GPS", "GPA", "BARO", "MAG", "ARSP", "XKF1", "NKF1", "POS", "ATT", "ORGN", "PARM")
_STATUS_TO_Q = {6: 1, 5: 2, 4: 4, 3: 5}
_GPS_WEEK_S = 604800


@functools.lru_cache(maxsize=4)
def _parse(path: str, mtime_ns: int, size: int) -> dict:
    """{type: {column: array}} of instance 0 of :data:`TYPES`; ``PARM`` as {name: value}.
    Cached per file version."""
    from pymavlink import DFReader

    rows: dict[str, list[dict]] = {t: [] for t in TYPES}
    params: dict = {}
    sink = io.StringIO()
    reader = None
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            # held before __init__ runs, so that a parse failure still closes pymavlink's handle
            reader = DFReader.DFReader_binary.__new__(DFReader.DFReader_binary)
            reader.__init__(path, zero_time_base=True)
            while True:
                m = reader.recv_match(type=list(TYPES))
                if m is None:
                    break
                d = m.to_dict()
                if d["mavpackettype"] == "PARM":
                    params[str(d.get("Name"))] = d.get("Value")
                elif d.get("I", 0) == 0 and d.get("C", 0) == 0:
                    rows[d.pop("mavpackettype")].append(d)
    except Exception as e:  # pymavlink raises assorted errors on corrupt files
        where = getattr(reader, "offset", None)
        raise LogFormatError(f"not a readable DataFlash log ({type(e).__name__}: {e})"[:300]
                             + ("" if where is None else f" near byte {where}"),
                             path=path) from None
    finally:
        _close(reader)
    if sink.getvalue():
        log.warning("%s: pymavlink: %s", path, sink.getvalue().strip().splitlines()[0][:200])
    out = {t: _columns(r) for t, r in rows.items() if r}
    out["PARM"] = params
    return out


def _close(reader) -> None:
    """Close what a (possibly half-initialised) DFReader opened."""
    for name in ("data_map", "filehandle"):
        h = getattr(reader, name, None) if reader is not None else None
        if h is not None:
            with contextlib.suppress(Exception):
                h.close()


def _columns(rows: list[dict]) -> dict:
    keys = [k for k in rows[0] if all(k in r for r in rows)]
    out = {}
    for k in keys:
        with contextlib.suppress(ValueError, TypeError):
            out[k] = np.array([r[k] for r in rows], dtype=float)
    return out


def messages_of(path: Path) -> dict:
    check_regular_file(path, MAX_BINARY_LOG_BYTES, log_format_error)
    st = os.stat(path)
    if st.st_size == 0:
        raise LogFormatError("empty file: not a DataFlash log", path=path)
    return _parse(str(path), st.st_mtime_ns, st.st_size)


def need(msgs: dict, name: str, cols: tuple[str, ...], path) -> dict:
    """Message ``name`` with columns ``cols`` (and ``TimeUS``), or a LogFormatError."""
    d = msgs.get(name)
    if d is None or d.get("TimeUS", np.zeros(0)).size == 0:
        raise LogFormatError(f"no {name} messages (found: {', '.join(sorted(k for k in msgs if k != 'PARM')) or 'none'})",
                             path=path)
    miss = [c for c in ("TimeUS", *cols) if c not in d]
    if miss:
        raise LogFormatError(f"{name} lacks the columns {', '.join(miss)}", path=path)
    return d


def _gps_offset_us(msgs: dict) -> int | None:
    g = msgs.get("GPS")
    if g is None or not all(k in g for k in ("GWk", "GMS", "Status", "TimeUS")):
        return None
    ok = (g["Status"] >= 3) & (g["GWk"] > 0)
    if not ok.any():
        return None
    gps_us = g["GWk"][ok].astype(np.int64) * _GPS_WEEK_S * 1_000_000 \
        + g["GMS"][ok].astype(np.int64) * 1000
    return int(np.median(gps_us - g["TimeUS"][ok].astype(np.int64)))


def df_clock(time_us: np.ndarray, msgs: dict, path: Path) -> tuple[int, np.ndarray, str]:
    """Boot microseconds -> ``(t0_s, t, clock)`` on GPS time when the log has a fix."""
    return boot_to_gps_clock(time_us, _gps_offset_us(msgs), path, "dataflash", "GPS time")


def read_dataflash_imu(path: str | Path, opts: ReadOptions = ReadOptions()) -> ImuStream:
    path = Path(path)
    msgs = messages_of(path)
    cols = ("GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ")
    d = need(msgs, "IMU", cols, path)
    ts = d["TimeUS"].astype(np.int64)
    if ts.size < 2:
        raise LogFormatError("fewer than 2 IMU messages", path=path)
    keep = monotonic(ts, path, "IMU")
    gyro = np.column_stack([d[c] for c in cols[:3]])[keep]
    accel = np.column_stack([d[c] for c in cols[3:]])[keep]
    bad = ~(np.isfinite(gyro).all(1) & np.isfinite(accel).all(1))
    if bad.any():
        raise LogFormatError(f"non-finite IMU sample at message {int(np.argmax(bad))}", path=path)
    check_imu_units(gyro, accel, str(path))
    t0, t, clock = df_clock(ts[keep], msgs, path)
    return ImuStream(t0_s=t0, t=t, gyro=gyro, accel=accel, clock=clock, source=str(path),
                     axes="frd")


def _gpa_at(msgs: dict, ts: np.ndarray, col: str) -> np.ndarray:
    """GPA column ``col`` at the GPS stamps ``ts`` (same TimeUS), NaN where none."""
    out = np.full(ts.size, np.nan)
    a = msgs.get("GPA")
    if a is None or col not in a or "TimeUS" not in a:
        return out
    ta = a["TimeUS"].astype(np.int64)
    k = np.clip(np.searchsorted(ta, ts), 0, ta.size - 1)
    hit = ta[k] == ts
    out[hit] = a[col][k[hit]]
    return out


def read_dataflash_gnss(path: str | Path, opts: ReadOptions = ReadOptions()) -> GnssStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        msgs = messages_of(path)
        d = need(msgs, "GPS", ("Status", "Lat", "Lng", "Alt"), path)
        ts = d["TimeUS"].astype(np.int64)
        q = np.array([_STATUS_TO_Q.get(int(s), 0) for s in d["Status"]], dtype=np.int64)
        und = _gpa_at(msgs, ts, "Und")
        h = d["Alt"].copy()
        if np.isfinite(und).any() and np.any(und[np.isfinite(und)]):
            h = h - np.nan_to_num(und)
        else:
            log.warning("%s: no geoid undulation (GPA.Und) logged: using the MSL altitude "
                        "(vertical offset by the geoid undulation)", path)
        lla_deg = np.column_stack([d["Lat"], d["Lng"], h])
        good = (q > 0) & np.isfinite(lla_deg).all(1) & (np.abs(lla_deg[:, 0]) <= 90) \
            & (np.abs(lla_deg[:, 1]) <= 180)
        if not good.any():
            raise LogFormatError("GPS has no 3-D fix", path=path)
        vel = np.full((ts.size, 3), np.nan)
        if all(k in d for k in ("Spd", "GCrs", "VZ")):
            crs = np.radians(d["GCrs"])
            vel = np.column_stack([d["Spd"] * np.cos(crs), d["Spd"] * np.sin(crs), d["VZ"]])
        hacc, vacc, sacc = (_gpa_at(msgs, ts, c) for c in ("HAcc", "VAcc", "SAcc"))
        sig = np.column_stack([hacc, hacc, vacc])
        sig[~(np.isfinite(sig) & (sig > 0))] = np.nan
        vsig = np.repeat(np.where(np.isfinite(sacc) & (sacc > 0), sacc, np.nan)[:, None], 3, 1)
        sel = np.flatnonzero(good)
        sel = sel[monotonic(ts[sel], path, "GPS")]
        check_gnss_units(lla_deg[sel], vel[sel], str(path), None, (sig[sel], vsig[sel]))
        t0, t, clock = df_clock(ts[sel], msgs, path)
        lla = np.column_stack([np.radians(lla_deg[sel, :2]), lla_deg[sel, 2]])
        return GnssStream(t0_s=t0, t=t, lla=lla, pos_sigma_n=sig[sel], vel_n=vel[sel],
                          vel_sigma_n=vsig[sel], quality=q[sel], clock=clock, source=str(path))


#: stream -> the messages any one of which provides it
STREAM_MESSAGES = {"imu": ("IMU",), "gnss": ("GPS",), "baro": ("BARO",), "mag": ("MAG",),
                   "airspeed": ("ARSP",), "onboard": ("POS", "XKF1", "NKF1")}


def available_dataflash(path: str | Path) -> frozenset:
    msgs = messages_of(Path(path))
    return frozenset(s for s, names in STREAM_MESSAGES.items() if any(n in msgs for n in names))
