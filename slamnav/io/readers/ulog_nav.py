"""PX4 ULog navigation solutions: EKF2's own estimate (``onboard``) and PX4 SITL's ground truth.

Each is assembled from three topics (instance 0), on the clock of the IMU of the same log:

- position: ``vehicle_global_position`` (``lat``, ``lon`` deg; ``alt_ellipsoid`` where non-zero,
  else the MSL ``alt``), else ``vehicle_local_position`` ``x, y, z`` (NED m) about its
  ``ref_lat, ref_lon, ref_alt`` (MSL) where the local frame is tied to the globe (finite
  reference, ``xy_global``), as logged even where EKF2 flags it not valid for control
  (``xy_valid``/``z_valid``: the count is logged); the epochs are the position's stamps;
- attitude: ``vehicle_attitude.q[4]`` (scalar first, body FRD -> NED, as slamnav's ``q_nb``),
  interpolated (scipy's Slerp) onto the position epochs inside its span;
- velocity: ``vehicle_local_position`` ``vx, vy, vz`` (NED m/s) as logged (also where EKF2
  flags it, ``v_xy_valid``, not valid for control), interpolated linearly onto the position
  epochs.

Only epochs with all three make an onboard trajectory (:mod:`slamnav.io.manifest_aircraft`).

Ground truth: the same three topics with the suffix ``_groundtruth``. PX4 SITL leaves their
altitude at 0 in some versions: a ground truth whose every altitude (global and the local
reference) is exactly 0 has ``height_known = False`` (logged), and its vertical is not scored.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...geo import ned_offset_to_lla
from .assembly import interp_rows, slerp_rows
from .streams import NavStream, monotonic
from .ulog import first_field, to_clock, topics_of
from .ulog_sensors import present_topic, sample_stamps

log = logging.getLogger(__name__)

ONBOARD = ("vehicle_global_position", "vehicle_local_position", "vehicle_attitude")
GROUNDTRUTH = tuple(f"{n}_groundtruth" for n in ONBOARD)


def _flag(d: dict, name: str) -> np.ndarray:
    v = first_field(d, name)
    return np.ones(d["timestamp"].size, bool) if v is None else v.astype(bool)


def _global_position(d: dict) -> tuple[np.ndarray, bool]:
    """(lat_deg, lon_deg, h_m) rows and whether a height is logged at all."""
    lat, lon = d["lat"].astype(float), d["lon"].astype(float)
    h = first_field(d, "alt_ellipsoid")
    if h is None or not np.any(h):
        h = first_field(d, "alt")
        if h is None:
            h = np.zeros(lat.size)
    return np.column_stack([lat, lon, h.astype(float)]), bool(np.any(h))


def _local_position(d: dict) -> tuple[np.ndarray, np.ndarray, bool]:
    """Valid rows' (lat_deg, lon_deg, h_m) from the local NED position about its reference."""
    need = ("x", "y", "z", "ref_lat", "ref_lon", "ref_alt")
    if not all(k in d for k in need):
        raise KeyError(", ".join(k for k in need if k not in d))
    x, y, z, la, lo, ha = (d[k].astype(float) for k in need)
    ok = np.isfinite(np.column_stack([x, y, z, la, lo, ha])).all(axis=1)
    if "xy_global" in d:
        ok &= d["xy_global"].astype(bool)
    flagged = ok & ~(_flag(d, "xy_valid") & _flag(d, "z_valid"))
    if flagged.any():
        log.info("%d of the %d positions tied to the globe are flagged not valid for control "
                 "(xy_valid/z_valid): compared as logged", int(flagged.sum()), int(ok.sum()))
    ref = np.column_stack([np.radians(la), np.radians(lo), ha])[ok]
    lla = ned_offset_to_lla(ref, np.column_stack([x, y, z])[ok])
    lla_deg = np.column_stack([np.degrees(lla[:, :2]), lla[:, 2]])
    return lla_deg, ok, bool(np.any(ha[ok])) if ok.any() else False


def _position(topics: dict, names: tuple[str, str], path) -> tuple[np.ndarray, np.ndarray, bool, str]:
    glob, local = names
    g = present_topic(topics, (glob,))
    try:
        if g is not None and "lat" in g[1]:
            lla_deg, known = _global_position(g[1])
            return sample_stamps(g[1]), lla_deg, known, glob
        lp = present_topic(topics, (local,))
        if lp is not None:
            lla_deg, ok, known = _local_position(lp[1])
            return sample_stamps(lp[1])[ok], lla_deg, known, local
    except KeyError as e:
        raise LogFormatError(f"{glob}/{local} lack the fields {e}", path=path) from None
    raise LogFormatError(f"no {glob} or {local} in the log", path=path)


def _velocity(topics: dict, local: str, t_us: np.ndarray) -> np.ndarray:
    lp = present_topic(topics, (local,))
    if lp is None or not all(k in lp[1] for k in ("vx", "vy", "vz")):
        return np.full((t_us.size, 3), np.nan)
    d = lp[1]
    v = np.column_stack([d[k].astype(float) for k in ("vx", "vy", "vz")])
    return interp_rows(sample_stamps(d), v, t_us)


def _attitude(topics: dict, name: str, t_us: np.ndarray) -> np.ndarray:
    a = present_topic(topics, (name,))
    if a is None or not all(f"q[{i}]" in a[1] for i in range(4)):
        return np.full((t_us.size, 4), np.nan)
    q = np.column_stack([a[1][f"q[{i}]"].astype(float) for i in range(4)])
    return slerp_rows(sample_stamps(a[1]), q, t_us)


def _nav(path: Path, names: tuple[str, str, str], label: str) -> NavStream:
    with np.errstate(all="ignore"):
        topics = topics_of(path)
        ts, lla_deg, known, pos_topic = _position(topics, names[:2], path)
        ok = np.isfinite(lla_deg).all(axis=1) & (np.abs(lla_deg[:, 0]) <= 90) \
            & (np.abs(lla_deg[:, 1]) <= 360) & (np.abs(lla_deg[:, 2]) < 1e6)
        ts, lla_deg = ts[ok], lla_deg[ok]
        if ts.size < 2:
            raise LogFormatError(f"{pos_topic}: fewer than 2 valid positions", path=path)
        keep = monotonic(ts, path, pos_topic)
        ts, lla_deg = ts[keep], lla_deg[keep]
        if not known:
            log.warning("%s: %s logs no altitude (0 everywhere): its vertical is unknown", path,
                        pos_topic)
        t0, t, clock = to_clock(ts, topics, path)
        lla = np.column_stack([np.radians(lla_deg[:, :2]), lla_deg[:, 2]])
        return NavStream(t0_s=t0, t=t, lla=lla, vel_n=_velocity(topics, names[1], ts),
                         q_nb=_attitude(topics, names[2], ts), clock=clock, source=str(path),
                         label=label, height_known=known)


def read_ulog_onboard(path: str | Path, opts=None) -> NavStream:
    """EKF2's estimate (see the module doc)."""
    return _nav(Path(path), ONBOARD, "onboard")


def read_ulog_ground_truth(path: str | Path, opts=None) -> NavStream:
    """PX4 SITL's ground truth (see the module doc)."""
    return _nav(Path(path), GROUNDTRUTH, "truth")
