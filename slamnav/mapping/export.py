"""Map export: ``map.csv`` (geodetic, the layout of docs/evaluation.md "Map export") and ``.ply`` point clouds
(open3d) in a local ENU frame.

``map.csv``: header ``id,lat_deg,lon_deg,h_m,sd_n,sd_e,sd_d``; one row per landmark; the sigmas are
the map's NED 1-sigmas (from ``sigma_n`` or the diagonal of ``cov_n``), ``nan`` where the map has
none. ``.ply``: landmark positions in ENU metres about ``origin_lla`` (x east, y north, z up),
coloured by their horizontal 1-sigma when known; optional voxel down-sampling and statistical
outlier removal (useful for dense point maps, :func:`write_points_ply`). All writes are atomic.
open3d is imported lazily (it is slow to import and needs the system ``libusb-1.0``).
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np

from ..errors import LogFormatError, SlamnavError
from ..geo import lla_to_enu
from ..io.atomic import atomic_path
from ..types import LandmarkMap

MAP_COLUMNS = ("id", "lat_deg", "lon_deg", "h_m", "sd_n", "sd_e", "sd_d")


def map_sigmas(m: LandmarkMap) -> np.ndarray:
    """(L, 3) NED 1-sigmas of the map, NaN where unknown."""
    if m.sigma_n is not None:
        return np.asarray(m.sigma_n, float)
    if m.cov_n is not None:
        return np.sqrt(np.clip(np.diagonal(m.cov_n, axis1=1, axis2=2), 0.0, None))
    return np.full((len(m), 3), np.nan)


def write_map_csv(m: LandmarkMap, path: str | Path) -> Path:
    """Write ``m`` as ``map.csv`` atomically; returns the path."""
    path = Path(path)
    sd = map_sigmas(m)
    buf = io.StringIO()
    buf.write(",".join(MAP_COLUMNS) + "\n")
    for k in range(len(m)):
        lat, lon, h = m.lla[k]
        buf.write(f"{int(m.landmark_id[k])},{math.degrees(lat):.12f},{math.degrees(lon):.12f},"
                  f"{h:.6f},{sd[k, 0]:.6g},{sd[k, 1]:.6g},{sd[k, 2]:.6g}\n")
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue(), encoding="ascii")
    return path


def read_map_csv(path: str | Path) -> LandmarkMap:
    """Read a ``map.csv`` back (sigmas become ``sigma_n`` when all are finite)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise LogFormatError("file not found", path=path) from None
    if not lines or tuple(c.strip() for c in lines[0].split(",")) != MAP_COLUMNS:
        raise LogFormatError(f"header must be {','.join(MAP_COLUMNS)}", path=path, line=1)
    ids, rows = [], []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split(",")
        if len(parts) != len(MAP_COLUMNS):
            raise LogFormatError(f"expected {len(MAP_COLUMNS)} fields, got {len(parts)}",
                                 path=path, line=i)
        try:
            ids.append(int(parts[0]))
            rows.append([float(p) for p in parts[1:]])
        except ValueError:
            raise LogFormatError(f"not a number in {line[:60]!r}", path=path, line=i) from None
        if not all(math.isfinite(x) for x in rows[-1][:3]):
            raise LogFormatError("non-finite position", path=path, line=i)
    a = np.asarray(rows, float).reshape(-1, 6)
    lla = np.column_stack([np.radians(a[:, 0]), np.radians(a[:, 1]), a[:, 2]])
    sd = a[:, 3:6]
    sigma = sd if np.isfinite(sd).all() and (sd > 0).all() and len(ids) else None
    return LandmarkMap(landmark_id=np.asarray(ids, int), lla=lla, sigma_n=sigma)


def _filter_cloud(pcd, voxel_size_m: float | None, outlier_nb: int | None, outlier_std: float):
    if voxel_size_m is not None:
        if not voxel_size_m > 0:
            raise SlamnavError(f"voxel_size_m must be > 0, got {voxel_size_m}")
        pcd = pcd.voxel_down_sample(float(voxel_size_m))
    if outlier_nb is not None:
        if outlier_nb < 1 or not outlier_std > 0:
            raise SlamnavError("outlier removal needs outlier_nb >= 1 and outlier_std > 0")
        if len(pcd.points) > outlier_nb:
            pcd, _ = pcd.remove_statistical_outlier(nb_neighbors=int(outlier_nb),
                                                    std_ratio=float(outlier_std))
    return pcd


def write_points_ply(points_enu: np.ndarray, path: str | Path, *, colors: np.ndarray | None = None,
                     voxel_size_m: float | None = None, outlier_nb: int | None = None,
                     outlier_std: float = 2.0) -> Path:
    """Write a point cloud (ENU metres, optional RGB in [0, 1]) as binary PLY via open3d, after
    optional voxel down-sampling (``voxel_size_m``) and statistical outlier removal
    (``outlier_nb`` neighbours, ``outlier_std`` standard deviations). Atomic."""
    import open3d as o3d
    pts = np.asarray(points_enu, float).reshape(-1, 3)
    if not np.isfinite(pts).all():
        raise SlamnavError("point cloud has non-finite coordinates")
    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(pts)
    if colors is not None:
        pcd.colors = o3d.utility.Vector3dVector(np.clip(np.asarray(colors, float), 0, 1))
    pcd = _filter_cloud(pcd, voxel_size_m, outlier_nb, outlier_std)
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp_ply = tmp.with_name(tmp.name + ".ply")  # open3d picks the format by extension
        try:
            if not o3d.io.write_point_cloud(str(tmp_ply), pcd, write_ascii=False):
                raise SlamnavError(f"open3d could not write {path}")
            os.replace(tmp_ply, tmp)
        finally:
            if tmp_ply.exists():
                tmp_ply.unlink()
    return path


def write_map_ply(m: LandmarkMap, path: str | Path, origin_lla, *, voxel_size_m: float | None = None,
                  outlier_nb: int | None = None, outlier_std: float = 2.0) -> Path:
    """Landmarks as a PLY point cloud in ENU metres about ``origin_lla`` (lat_rad, lon_rad, h_m),
    coloured from green (well known) to red (horizontal 1-sigma >= 5 m) where sigmas exist."""
    pts = lla_to_enu(np.asarray(m.lla, float).reshape(-1, 3), np.asarray(origin_lla, float))
    sd = map_sigmas(m)
    colors = None
    if len(m) and np.isfinite(sd).all():
        s = np.clip(np.hypot(sd[:, 0], sd[:, 1]) / 5.0, 0.0, 1.0)
        colors = np.column_stack([s, 1.0 - s, np.zeros_like(s)])
    return write_points_ply(pts, path, colors=colors, voxel_size_m=voxel_size_m,
                            outlier_nb=outlier_nb, outlier_std=outlier_std)


def read_ply_points(path: str | Path) -> np.ndarray:
    """Points of a PLY file (for tests and tools)."""
    import open3d as o3d
    return np.asarray(o3d.io.read_point_cloud(str(path)).points)
