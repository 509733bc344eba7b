"""Batch start-up with landmarks: the navigation graph solved first, the landmarks placed from it.

The dead-reckoning initial values (:mod:`.problem`) are reset to every GNSS fix, so their IMU
factors start far from the optimum (on ``long_flight`` 300 s: error 1.4e11, nearly all of it
in the IMU factors). LM on the whole graph then spends its first iterations on the trajectory,
each one an elimination of the dense landmark graph (~2 s there). The navigation graph alone
(IMU, GNSS, priors: a chain) is solved in a fraction of that; the landmarks are then placed from
that trajectory using every sighting that gave a factor -- range/bearing: the mean of the
sighted points, pixel: the least-squares intersection of all rays (:func:`triangulate_rays`),
the first-sighting value where that is degenerate -- and LM on the whole graph starts close to
its optimum. The optimum is the same; only the path to it is shorter.
"""

from __future__ import annotations

import gtsam
import numpy as np

from ..mapping import geometry as geom
from ..mapping.triangulate import triangulate_ray_groups
from ..types import LM_RANGE_BEARING
from .keys import X


def _poses(values: gtsam.Values, n: int) -> tuple[np.ndarray, np.ndarray]:
    R, p = np.empty((n, 3, 3)), np.empty((n, 3))
    for k in range(n):
        pose = values.atPose3(X(k))
        R[k], p[k] = pose.rotation().matrix(), pose.translation()
    return R, p


def _set_geometry(lmb, si: int, k: np.ndarray, i: np.ndarray, R: np.ndarray, p: np.ndarray):
    """Sighted points (range/bearing) or (ray origins, directions) (pixel) in n0 of the
    sightings ``i`` of set ``si`` from keyframes ``k``."""
    o, m = lmb.obs_sets[si], lmb.measurements(si)
    s = o.sensor
    Rk = R[k]
    if s.kind == LM_RANGE_BEARING:
        return p[k] + np.einsum("nij,nj->ni", Rk, m.p_b[m.row[i]]), None
    ray_s = geom.pixel_ray_s(np.asarray(o.values, float)[i], s.fx, s.fy, s.cx, s.cy)
    return p[k] + Rk @ np.asarray(s.lever_arm_b, float), np.einsum("nij,nj->ni", Rk @ s.R_body_sensor, ray_s)


def landmark_values(lmb, nav: gtsam.Values, first: gtsam.Values) -> gtsam.Values:
    """``nav`` (a solution of the navigation graph) with every landmark of ``lmb`` (a
    :class:`~.landmark_factors.LandmarkBuilder` whose factors are built) placed from it; a
    landmark whose rays do not intersect keeps its value in ``first`` (the first sightings)."""
    ids = np.array(sorted(lmb.initialized), int)
    out = gtsam.Values(nav)
    if not lmb.sightings or ids.size == 0:
        return out
    sig = np.array(lmb.sightings, int)  # (id, k, set, index)
    R, p = _poses(nav, int(sig[:, 1].max()) + 1)
    row = np.searchsorted(ids, sig[:, 0])
    pt_sum, pt_n = np.zeros((ids.size, 3)), np.zeros(ids.size)
    rays = []  # (row, origin, direction) of the pixel sightings
    for si in np.unique(sig[:, 2]):
        sel = sig[:, 2] == si
        a, d = _set_geometry(lmb, int(si), sig[sel, 1], sig[sel, 3], R, p)
        if d is None:
            np.add.at(pt_sum, row[sel], a)
            np.add.at(pt_n, row[sel], 1.0)
        else:
            rays.append((row[sel], a, d))
    x = np.array([first.atPoint3(int(lmb.initialized[j])) for j in ids], float)
    if rays:
        g, c, d = (np.concatenate(z) for z in zip(*rays))
        used, g = np.unique(g, return_inverse=True)
        xt, ok = triangulate_ray_groups(c, d, g, used.size)
        ok &= np.bincount(g, minlength=used.size) >= 2
        x[used[ok]] = xt[ok]
    has_pt = pt_n > 0  # range/bearing sightings: their mean (preferred over the rays)
    x[has_pt] = pt_sum[has_pt] / pt_n[has_pt, None]
    for j, xj in zip(ids, x):
        out.insert(int(lmb.initialized[int(j)]), xj)
    return out
