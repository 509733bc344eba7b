"""The native flight-log file (``.h5``): one self-describing HDF5 file per flight.

Layout (format ``slamnav-flightlog``, version 1): root attributes ``format`` and
``format_version``; groups ``meta``, ``imu``, ``gnss``, ``landmarks/<i>``, ``truth``,
``landmarks_truth``; the optional aircraft-sensor groups ``baro``, ``mag``, ``airspeed`` and the
autopilot's estimate ``onboard`` (a trajectory, stored as ``truth`` is; files without them load
unchanged); the drawn IMU errors as a JSON attribute. Arrays are stored as float64/int64
without compression filters that could alter them, so a round trip is bit-exact. Writes are atomic.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from ..errors import FormatVersionError, LogFormatError
from ..types import (AirspeedSamples, BaroSamples, FlightLog, FlightMeta, GnssFixes, ImuNoiseSpec,
                     ImuSamples, LandmarkMap, LandmarkObs, LandmarkSensorSpec, MagSamples,
                     Trajectory)
from .atomic import atomic_path

FORMAT_NAME = "slamnav-flightlog"
FORMAT_VERSION = 1
SUFFIX = ".h5"

_TRAJ_ARRAYS = ("t", "lla", "vel_n", "q_nb", "pos_sigma_n", "vel_sigma_n", "att_sigma",
                "gyro_bias", "accel_bias", "gyro_bias_sigma", "accel_bias_sigma", "cov_t", "nav_cov")


def _put(group, name, arr):
    group.create_dataset(name, data=np.asarray(arr))


def _write_traj(group, tr: Trajectory):
    group.attrs["label"] = tr.label
    group.attrs["partial"] = tr.partial
    for f in _TRAJ_ARRAYS:
        v = getattr(tr, f)
        if v is not None:
            _put(group, f, v)


def _read_traj(group) -> Trajectory:
    kw = {f: group[f][()] for f in _TRAJ_ARRAYS if f in group}
    return Trajectory(label=str(group.attrs.get("label", "")),
                      partial=bool(group.attrs.get("partial", False)), **kw)


#: optional scalar/vector sensor streams: group name -> (type, its array fields in order)
_SENSOR_STREAMS = {
    "baro": (BaroSamples, ("t", "height_m", "sigma_m")),
    "mag": (MagSamples, ("t", "field_b", "sigma")),
    "airspeed": (AirspeedSamples, ("t", "tas_mps", "sigma_mps")),
}


def _write_sensors(f, log: FlightLog) -> None:
    for name, (_, fields) in _SENSOR_STREAMS.items():
        s = getattr(log, name)
        if s is not None:
            g = f.create_group(name)
            for k in fields:
                _put(g, k, getattr(s, k))
    if log.onboard is not None:
        _write_traj(f.create_group("onboard"), log.onboard)


def _read_sensors(f) -> dict:
    out = {}
    for name, (cls, fields) in _SENSOR_STREAMS.items():
        if name in f:
            out[name] = cls(*(f[name][k][()] for k in fields))
    if "onboard" in f:
        out["onboard"] = _read_traj(f["onboard"])
    return out


def write_flightlog(log: FlightLog, path: str | Path) -> Path:
    """Write ``log`` to ``path`` (``.h5``) atomically. Returns the path."""
    import h5py
    path = Path(path)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["format_version"] = FORMAT_VERSION
            m = f.create_group("meta")
            meta = log.meta
            m.attrs["name"] = meta.name
            m.attrs["time_system"] = meta.time_system
            m.attrs["time_ref_s"] = meta.time_ref_s
            m.attrs["provenance"] = meta.provenance
            m.attrs["scenario"] = meta.scenario
            m.attrs["seed"] = -1 if meta.seed is None else int(meta.seed)
            m.attrs["extra"] = json.dumps(dict(meta.extra))
            m.attrs["imu_noise"] = json.dumps(dataclasses.asdict(meta.imu_noise))
            _put(m, "lever_arm_b", meta.lever_arm_b)
            _put(m, "R_body_imu", meta.R_body_imu)
            g = f.create_group("imu")
            for k in ("t", "gyro", "accel"):
                _put(g, k, getattr(log.imu, k))
            if log.gnss is not None:
                g = f.create_group("gnss")
                for k in ("t", "lla", "pos_sigma_n", "vel_n", "vel_sigma_n", "quality"):
                    _put(g, k, getattr(log.gnss, k))
            lg = f.create_group("landmarks")
            for i, obs in enumerate(log.landmarks):
                g = lg.create_group(str(i))
                s = obs.sensor
                for k in ("kind", "fx", "fy", "cx", "cy", "width", "height", "max_range_m"):
                    g.attrs[k] = getattr(s, k)
                _put(g, "R_body_sensor", s.R_body_sensor)
                _put(g, "lever_arm_b", s.lever_arm_b)
                for k in ("t", "landmark_id", "values", "sigma"):
                    _put(g, k, getattr(obs, k))
            if log.truth is not None:
                _write_traj(f.create_group("truth"), log.truth)
            if log.landmarks_truth is not None:
                g = f.create_group("landmarks_truth")
                lm = log.landmarks_truth
                for k in ("landmark_id", "lla", "sigma_n", "cov_n"):
                    if getattr(lm, k) is not None:
                        _put(g, k, getattr(lm, k))
            _write_sensors(f, log)
            if log.imu_errors_truth is not None:
                f.attrs["imu_errors_truth"] = json.dumps(log.imu_errors_truth)
    return path


def read_flightlog(path: str | Path) -> FlightLog:
    """Read a native log; refuses other files and unknown format versions clearly."""
    import h5py
    path = Path(path)
    if not path.exists():
        raise LogFormatError("file not found", path=path)
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise LogFormatError("not a slamnav native log (not an HDF5 file)", path=path) from None
    with f:
        if f.attrs.get("format") != FORMAT_NAME:
            raise LogFormatError(f"not a slamnav native log (format attribute is "
                                 f"{f.attrs.get('format')!r})", path=path)
        ver = int(f.attrs.get("format_version", -1))
        if ver != FORMAT_VERSION:
            raise FormatVersionError(f"{path}: format version {ver} is not supported by this "
                                     f"slamnav (it reads version {FORMAT_VERSION})")
        try:
            m = f["meta"]
            noise = ImuNoiseSpec(**json.loads(m.attrs["imu_noise"]))
            seed = int(m.attrs["seed"])
            meta = FlightMeta(
                name=str(m.attrs["name"]), imu_noise=noise,
                lever_arm_b=m["lever_arm_b"][()], R_body_imu=m["R_body_imu"][()],
                time_system=str(m.attrs["time_system"]), time_ref_s=float(m.attrs["time_ref_s"]),
                provenance=str(m.attrs["provenance"]), scenario=str(m.attrs["scenario"]),
                seed=None if seed < 0 else seed, extra=json.loads(m.attrs["extra"]))
            imu = ImuSamples(f["imu/t"][()], f["imu/gyro"][()], f["imu/accel"][()])
            gnss = None
            if "gnss" in f:
                g = f["gnss"]
                gnss = GnssFixes(g["t"][()], g["lla"][()], g["pos_sigma_n"][()], g["vel_n"][()],
                                 g["vel_sigma_n"][()], g["quality"][()])
            lms = []
            for key in sorted(f["landmarks"], key=int):
                g = f["landmarks"][key]
                a = g.attrs
                spec = LandmarkSensorSpec(
                    kind=str(a["kind"]), R_body_sensor=g["R_body_sensor"][()],
                    lever_arm_b=g["lever_arm_b"][()], fx=float(a["fx"]), fy=float(a["fy"]),
                    cx=float(a["cx"]), cy=float(a["cy"]), width=int(a["width"]),
                    height=int(a["height"]), max_range_m=float(a["max_range_m"]))
                lms.append(LandmarkObs(spec, g["t"][()], g["landmark_id"][()], g["values"][()],
                                       g["sigma"][()]))
            truth = _read_traj(f["truth"]) if "truth" in f else None
            lmt = None
            if "landmarks_truth" in f:
                g = f["landmarks_truth"]
                lmt = LandmarkMap(**{k: g[k][()] for k in ("landmark_id", "lla", "sigma_n", "cov_n") if k in g})
            iet = json.loads(f.attrs["imu_errors_truth"]) if "imu_errors_truth" in f.attrs else None
            sensors = _read_sensors(f)
        except KeyError as e:
            raise LogFormatError(f"native log is missing {e}", path=path) from None
    return FlightLog(meta=meta, imu=imu, gnss=gnss, landmarks=tuple(lms), truth=truth,
                     landmarks_truth=lmt, imu_errors_truth=iet, **sensors)


def is_native_log(path: str | Path) -> bool:
    p = Path(path)
    if not p.is_file():
        return False
    with open(p, "rb") as fh:
        return fh.read(8) == b"\x89HDF\r\n\x1a\n"
