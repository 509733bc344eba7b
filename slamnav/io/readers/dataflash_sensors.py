"""ArduPilot DataFlash aircraft sensors and the onboard EKF's estimate (instance 0, core 0).

- ``BARO``: ``Alt`` m, up, relative to the barometer's ground calibration at boot (a constant
  offset from any geodetic height: a bias for the estimator).
- ``MAG``: ``MagX, MagY, MagZ`` milligauss, body FRD, ArduPilot's offsets applied -> gauss.
- ``ARSP``: ``Airspeed`` is ArduPilot's equivalent airspeed; the true airspeed is
  ``EAS * sqrt(rho0 / rho)`` with the air density ``rho = p / (R T)`` from the barometer's static
  pressure (``BARO.Press``, interpolated, held at the ends) and the pitot's air temperature (``ARSP.Temp`` degC);
  without ``BARO.Press`` the equivalent airspeed is used as it is (logged).
- onboard: position from ``POS`` (``Lat, Lng`` deg, ``Alt`` m MSL), else the EKF origin ``ORGN``
  plus ``XKF1`` ``PN, PE, PD``; attitude ``Roll, Pitch, Yaw`` (deg, ZYX) of ``XKF1`` (EKF3), else
  ``NKF1`` (EKF2), else ``ATT``; velocity ``VN, VE, VD`` of ``XKF1``/``NKF1``. Heights are put
  on the ellipsoid as the GPS's are (``- GPA.Und``) where the log has the undulation.

Sigmas: the EKF's tuning parameters in the log (``EK3_ALT_M_NSE`` m, ``EK3_MAG_M_NSE`` gauss,
``EK3_EAS_M_NSE`` m/s; ``EK2_*`` for EKF2), else NaN for the manifest to fill.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...frames import euler_to_quat
from ...geo import ned_offset_to_lla
from .assembly import interp_rows, sensor_stream, slerp_rows
from .dataflash import df_clock, messages_of, need
from .streams import MAX_HEIGHT_M, MAX_SPEED_MPS, NavStream, SensorStream, monotonic
from .atmosphere import eas_to_tas
from .ulog_sensors import MAX_MAG_GAUSS

log = logging.getLogger(__name__)

_MG_TO_GAUSS = 1e-3


def _param(msgs: dict, stem: str) -> float | None:
    p = msgs.get("PARM", {})
    for name in (f"EK3_{stem}", f"EK2_{stem}"):
        if name in p:
            return float(p[name])
    return None


def _sensor(kind: str, path: Path, msgs: dict, name: str, d: dict, values: np.ndarray,
            stem: str, axes: str | None = None) -> SensorStream:
    return sensor_stream(kind, path, name, d["TimeUS"].astype(np.int64), values,
                         _param(msgs, stem), lambda us: df_clock(us, msgs, path), axes)


def _refuse(bad: np.ndarray, message: str, path) -> None:
    if bad.any():
        raise LogFormatError(f"{message} at message {int(np.argmax(bad))}: not a plausible value",
                             path=path)


def read_dataflash_baro(path: str | Path, opts=None) -> SensorStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        msgs = messages_of(path)
        d = need(msgs, "BARO", ("Alt",), path)
        _refuse(np.abs(np.nan_to_num(d["Alt"])) > MAX_HEIGHT_M,
                f"BARO height beyond {MAX_HEIGHT_M:g} m", path)
        return _sensor("baro", path, msgs, "BARO", d, d["Alt"], "ALT_M_NSE")


def read_dataflash_mag(path: str | Path, opts=None) -> SensorStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        msgs = messages_of(path)
        d = need(msgs, "MAG", ("MagX", "MagY", "MagZ"), path)
        b = np.column_stack([d[c] for c in ("MagX", "MagY", "MagZ")]) * _MG_TO_GAUSS
        _refuse(np.linalg.norm(np.nan_to_num(b), axis=1) > MAX_MAG_GAUSS,
                f"MAG field beyond {MAX_MAG_GAUSS:g} gauss", path)
        return _sensor("mag", path, msgs, "MAG", d, b, "MAG_M_NSE", axes="frd")


def read_dataflash_airspeed(path: str | Path, opts=None) -> SensorStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        msgs = messages_of(path)
        d = need(msgs, "ARSP", ("Airspeed",), path)
        eas = d["Airspeed"]
        _refuse(np.abs(np.nan_to_num(eas)) > MAX_SPEED_MPS,
                f"ARSP airspeed beyond {MAX_SPEED_MPS:g} m/s", path)
        baro = msgs.get("BARO", {})
        ok = np.isfinite(baro["Press"]) if "Press" in baro and "TimeUS" in baro else None
        if ok is not None and ok.any() and "Temp" in d:
            # static pressure changes slowly: held at the ends of the barometer's span
            p = np.interp(d["TimeUS"], baro["TimeUS"][ok], baro["Press"][ok])
            tas = eas_to_tas(eas, p, d["Temp"])
        else:
            log.warning("%s: no BARO.Press (or ARSP.Temp): ARSP's equivalent airspeed is used as "
                        "the true airspeed", path)
            tas = eas
        return _sensor("airspeed", path, msgs, "ARSP", d, tas, "EAS_M_NSE")


def _undulation(msgs: dict) -> float:
    u = msgs.get("GPA", {}).get("Und")
    u = None if u is None else u[np.isfinite(u)]
    return float(np.median(u)) if u is not None and u.size and np.any(u) else 0.0


def _onboard_position(msgs: dict, ekf: dict | None, path) -> tuple[np.ndarray, np.ndarray]:
    """(TimeUS, lla_deg) of the onboard position (see the module doc)."""
    pos = msgs.get("POS")
    if pos is not None and all(k in pos for k in ("TimeUS", "Lat", "Lng", "Alt")):
        return pos["TimeUS"], np.column_stack([pos["Lat"], pos["Lng"], pos["Alt"]])
    org = msgs.get("ORGN")
    if ekf is None or org is None or not all(k in ekf for k in ("PN", "PE", "PD")):
        raise LogFormatError("no onboard position (POS, or ORGN with XKF1/NKF1)", path=path)
    o = np.radians([org["Lat"][-1], org["Lng"][-1]])
    ref = np.array([o[0], o[1], org["Alt"][-1]])
    lla = ned_offset_to_lla(ref, np.column_stack([ekf["PN"], ekf["PE"], ekf["PD"]]))
    return ekf["TimeUS"], np.column_stack([np.degrees(lla[:, :2]), lla[:, 2]])


def _ekf(msgs: dict) -> dict | None:
    for name in ("XKF1", "NKF1"):
        d = msgs.get(name)
        if d is not None and "TimeUS" in d and d["TimeUS"].size:
            return d
    return None


def _quats(d: dict | None) -> tuple[np.ndarray, np.ndarray] | None:
    if d is None or not all(k in d for k in ("TimeUS", "Roll", "Pitch", "Yaw")):
        return None
    rpy = np.radians(np.column_stack([d["Roll"], d["Pitch"], d["Yaw"]]))
    return d["TimeUS"], euler_to_quat(rpy)


def read_dataflash_onboard(path: str | Path, opts=None) -> NavStream:
    path = Path(path)
    with np.errstate(all="ignore"):
        msgs = messages_of(path)
        ekf = _ekf(msgs)
        ts, lla_deg = _onboard_position(msgs, ekf, path)
        ts = ts.astype(np.int64)
        ok = np.isfinite(lla_deg).all(1) & (np.abs(lla_deg[:, 0]) <= 90) \
            & (np.abs(lla_deg[:, 1]) <= 360) & (np.abs(lla_deg[:, 2]) < MAX_HEIGHT_M) \
            & ~((lla_deg[:, 0] == 0) & (lla_deg[:, 1] == 0))
        ts, lla_deg = ts[ok], lla_deg[ok]
        if ts.size < 2:
            raise LogFormatError("fewer than 2 valid onboard positions", path=path)
        keep = monotonic(ts, path, "POS")
        ts, lla_deg = ts[keep], lla_deg[keep]
        vel = np.full((ts.size, 3), np.nan)
        if ekf is not None and all(k in ekf for k in ("VN", "VE", "VD")):
            vel = interp_rows(ekf["TimeUS"], np.column_stack([ekf[k] for k in ("VN", "VE", "VD")]),
                              ts)
        att = _quats(ekf) or _quats(msgs.get("ATT"))
        q = np.full((ts.size, 4), np.nan) if att is None else slerp_rows(att[0], att[1], ts)
        t0, t, clock = df_clock(ts, msgs, path)
        lla = np.column_stack([np.radians(lla_deg[:, :2]), lla_deg[:, 2] - _undulation(msgs)])
        return NavStream(t0_s=t0, t=t, lla=lla, vel_n=vel, q_nb=q, clock=clock,
                         source=str(path), label="onboard")
