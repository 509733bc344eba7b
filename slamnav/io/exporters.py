"""Exporters of results to other tools' formats: TUM (evo, SLAM benchmarks), RTKLIB ``.pos``
(RTKLIB's ``rtkplot``), GeoJSON and KML (maps, Google Earth). Every file is written atomically.

- TUM: ``timestamp tx ty tz qx qy qz qw``, one pose per line; position in local ENU metres about
  ``origin_lla`` (lat_rad, lon_rad, h_m), orientation of the body in FLU axes relative to ENU
  (the ROS / evo habit: ``R_enu_flu = R_ENU_NED R_nb R_FRD_FLU``), scalar-last quaternion.
  ``timestamp = t + time_ref_s`` (seconds on the log's clock).
- RTKLIB: the solution layout RTKLIB writes with ``outsolformat=llh`` and velocity output: GPST
  calendar time (``t + time_ref_s`` taken as GPS seconds), latitude/longitude in degrees,
  ellipsoidal height, Q (default 7, RTKLIB's "DR" dead-reckoning quality, since an INS solution
  is not a GNSS fix; RTKLIB 2.4.3's rtkplot colours it), ns = 0, the 1-sigmas ``sdn sde sdu``
  (0 where the trajectory has none, as RTKLIB does), zero correlations, age 0, ratio 0, and
  ``vn ve vu`` with ``sdvn sdve sdvu``.
- GeoJSON (RFC 7946): a FeatureCollection with the trajectory as a LineString of
  ``[lon_deg, lat_deg, h_m]`` and each landmark as a Point with its id and NED sigmas.
- KML: the same as a ``LineString`` placemark and point placemarks.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from ..errors import SlamnavError
from ..frames import R_nb_to_enu_flu, dcm_to_quat
from ..geo import lla_to_enu
from ..types import LandmarkMap, Trajectory
from .atomic import write_text_atomic
from .readers.gpstime import gps_seconds_to_calendar

RTKLIB_Q_DR = 7

_POS_HEADER = ("%  GPST                  latitude(deg) longitude(deg)  height(m)   Q  ns   sdn(m)   "
               "sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio    vn(m/s)    ve(m/s)    "
               "vu(m/s)      sdvn     sdve     sdvu    sdvne    sdveu    sdvun")


def write_tum(tr: Trajectory, path, origin_lla, time_ref_s: float = 0.0) -> Path:
    """Write ``tr`` in the TUM trajectory format (see module doc). ``origin_lla`` is
    (lat_rad, lon_rad, h_m)."""
    origin = np.asarray(origin_lla, float).reshape(3)
    if not np.isfinite(origin).all():
        raise SlamnavError("origin_lla must be finite (lat_rad, lon_rad, h_m)")
    enu = lla_to_enu(tr.lla, origin)
    q = dcm_to_quat(R_nb_to_enu_flu(tr.R_nb))  # [w, x, y, z]
    t = tr.t + time_ref_s
    lines = ["# timestamp tx ty tz qx qy qz qw (ENU m about lat,lon,h = "
             f"{math.degrees(origin[0]):.9f},{math.degrees(origin[1]):.9f},{origin[2]:.4f}; "
             "body FLU)"]
    for k in range(len(tr)):
        lines.append(f"{t[k]:.9f} {enu[k, 0]:.6f} {enu[k, 1]:.6f} {enu[k, 2]:.6f} "
                     f"{q[k, 1]:.9f} {q[k, 2]:.9f} {q[k, 3]:.9f} {q[k, 0]:.9f}")
    path = Path(path)
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


def write_rtklib_pos(tr: Trajectory, path, time_ref_s: float, *, quality: int = RTKLIB_Q_DR,
                     program: str = "slamnav") -> Path:
    """Write ``tr`` as an RTKLIB solution file (see module doc); ``t + time_ref_s`` must be GPS
    seconds. Times are written to the millisecond, as RTKLIB does."""
    if not 0 <= quality <= 7:
        raise SlamnavError(f"RTKLIB quality must be 0..7, got {quality}")
    n = len(tr)
    sig = tr.pos_sigma_n if tr.pos_sigma_n is not None else np.zeros((n, 3))
    vsig = tr.vel_sigma_n if tr.vel_sigma_n is not None else np.zeros((n, 3))
    return write_rtklib_rows(path, tr.t + time_ref_s, tr.lla, sig, tr.vel_n, vsig,
                             np.full(n, quality), program=program)


def write_rtklib_rows(path, t_gps_s, lla, sig_n, vel_n, vel_sig_n, quality, *,
                      program: str = "slamnav") -> Path:
    """The RTKLIB solution layout of the module doc from arrays: GPS seconds, lla (rad, rad, m),
    NED sigmas (m), NED velocity (m/s) and its sigmas, quality Q per row."""
    n = len(t_gps_s)
    lat, lon, h = np.degrees(lla[:, 0]), np.degrees(lla[:, 1]), lla[:, 2]
    out = [f"% program   : {program}",
           f"% start time: {gps_seconds_to_calendar(t_gps_s[0])} GPST" if n else "% (empty)",
           "% (lat/lon/height=WGS84/ellipsoidal,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,"
           "7:dr,ns=# of satellites)",
           _POS_HEADER]
    for k in range(n):
        out.append(
            f"{gps_seconds_to_calendar(t_gps_s[k])} {lat[k]:14.9f} {lon[k]:14.9f} {h[k]:10.4f} "
            f"{int(quality[k]):3d} {0:3d} {sig_n[k, 0]:8.4f} {sig_n[k, 1]:8.4f} {sig_n[k, 2]:8.4f} "
            f"{0.0:8.4f} {0.0:8.4f} {0.0:8.4f} {0.0:6.2f} {0.0:6.1f} "
            f"{vel_n[k, 0]:10.5f} {vel_n[k, 1]:10.5f} {-vel_n[k, 2]:10.5f} "
            f"{vel_sig_n[k, 0]:9.5f} {vel_sig_n[k, 1]:9.5f} {vel_sig_n[k, 2]:9.5f} "
            f"{0.0:8.5f} {0.0:8.5f} {0.0:8.5f}")
    path = Path(path)
    write_text_atomic(path, "\n".join(out) + "\n")
    return path


def _track_coords(tr: Trajectory, max_points: int) -> np.ndarray:
    idx = np.arange(len(tr))
    if len(tr) > max_points:
        idx = np.unique(np.linspace(0, len(tr) - 1, max_points).round().astype(int))
    return np.column_stack([np.degrees(tr.lla[idx, 1]), np.degrees(tr.lla[idx, 0]),
                            tr.lla[idx, 2]])


def write_geojson(tr: Trajectory | None, m: LandmarkMap | None, path, *,
                  max_points: int = 20000, time_ref_s: float = 0.0) -> Path:
    """Trajectory (LineString, at most ``max_points`` evenly spaced vertices) and/or landmarks
    (Points) as a GeoJSON FeatureCollection."""
    if tr is None and m is None:
        raise SlamnavError("nothing to export: give a trajectory, a map or both")
    feats = []
    if tr is not None and len(tr):
        c = _track_coords(tr, max_points)
        feats.append({"type": "Feature",
                      "geometry": {"type": "LineString",
                                   "coordinates": [[round(x, 9), round(y, 9), round(z, 4)]
                                                   for x, y, z in c]},
                      "properties": {"name": tr.label or "trajectory",
                                     "t_start": float(tr.t[0] + time_ref_s),
                                     "t_end": float(tr.t[-1] + time_ref_s),
                                     "epochs": len(tr)}})
    if m is not None:
        for k in range(len(m)):
            props = {"id": int(m.landmark_id[k])}
            if m.sigma_n is not None:
                props.update(sd_n=float(m.sigma_n[k, 0]), sd_e=float(m.sigma_n[k, 1]),
                             sd_d=float(m.sigma_n[k, 2]))
            feats.append({"type": "Feature",
                          "geometry": {"type": "Point",
                                       "coordinates": [round(math.degrees(m.lla[k, 1]), 9),
                                                       round(math.degrees(m.lla[k, 0]), 9),
                                                       round(float(m.lla[k, 2]), 4)]},
                          "properties": props})
    path = Path(path)
    write_text_atomic(path, json.dumps({"type": "FeatureCollection", "features": feats}) + "\n")
    return path


def write_kml(tr: Trajectory | None, m: LandmarkMap | None, path, *, max_points: int = 20000,
              name: str = "slamnav") -> Path:
    """Trajectory and/or landmarks as KML 2.2 (absolute altitudes = ellipsoidal heights)."""
    if tr is None and m is None:
        raise SlamnavError("nothing to export: give a trajectory, a map or both")
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>',
             f"<name>{escape(name)}</name>"]
    if tr is not None and len(tr):
        c = _track_coords(tr, max_points)
        coords = " ".join(f"{x:.9f},{y:.9f},{z:.4f}" for x, y, z in c)
        parts.append(f"<Placemark><name>{escape(tr.label or 'trajectory')}</name><LineString>"
                     f"<altitudeMode>absolute</altitudeMode><coordinates>{coords}</coordinates>"
                     "</LineString></Placemark>")
    if m is not None:
        for k in range(len(m)):
            parts.append(f"<Placemark><name>{int(m.landmark_id[k])}</name><Point>"
                         f"<altitudeMode>absolute</altitudeMode><coordinates>"
                         f"{math.degrees(m.lla[k, 1]):.9f},{math.degrees(m.lla[k, 0]):.9f},"
                         f"{float(m.lla[k, 2]):.4f}</coordinates></Point></Placemark>")
    parts.append("</Document></kml>")
    path = Path(path)
    write_text_atomic(path, "\n".join(parts) + "\n")
    return path
