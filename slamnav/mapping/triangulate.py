"""Landmark initialisation from first sightings by rays (pure numpy).

A ray is an origin ``c`` and a unit direction ``d`` in the navigation frame. The least-squares
point minimises the sum of squared perpendicular distances to the rays."""

from __future__ import annotations

import numpy as np


def max_parallax(d: np.ndarray) -> float:
    """Largest angle (rad) between any of the unit directions ``d`` (N, 3)."""
    d = np.asarray(d, float)
    c = np.clip(d @ d.T, -1.0, 1.0)
    return float(np.arccos(c.min()))


def triangulate_rays(c: np.ndarray, d: np.ndarray) -> np.ndarray | None:
    """Least-squares intersection of rays (N >= 2); None if degenerate or behind the origins."""
    x, ok = triangulate_ray_groups(c, d, np.zeros(len(c), int), 1)
    return x[0] if ok[0] else None


def triangulate_ray_groups(c: np.ndarray, d: np.ndarray, group: np.ndarray, n_groups: int
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`triangulate_rays` of many points at once: ray ``n`` (origin ``c[n]``, direction
    ``d[n]``) belongs to point ``group[n]`` (0 .. ``n_groups`` - 1). Returns the points
    (n_groups, 3) and whether each is valid (not degenerate -- condition <= 1e8 -- and in front
    of every origin of its rays)."""
    c = np.asarray(c, float).reshape(-1, 3)
    d = np.asarray(d, float).reshape(-1, 3)
    group = np.asarray(group, int)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    P = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
    A = np.zeros((n_groups, 3, 3))
    b = np.zeros((n_groups, 3))
    np.add.at(A, group, P)
    np.add.at(b, group, np.einsum("nij,nj->ni", P, c))
    ok = np.linalg.cond(A) <= 1e8
    x = np.zeros((n_groups, 3))
    x[ok] = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
    behind = np.einsum("ni,ni->n", x[group] - c, d) <= 0
    ok &= np.bincount(group[behind], minlength=n_groups) == 0
    return x, ok
