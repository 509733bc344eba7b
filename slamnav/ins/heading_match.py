"""Heading by velocity matching (pure numpy): the yaw that turns the inertial velocity changes
into the GNSS ones.

While the heading is unknown (a consumer IMU cannot gyrocompass), the filter runs with an
arbitrary yaw. Its horizontal velocity *changes* from the specific force, ``sum R_nb dv_b``,
are then the true ones turned by the yaw error; the GNSS velocity changes over the same
intervals are the true ones. The 2-D rotation between the two sets (Procrustes: least squares
over the pairs) is the yaw error, and its spread over the pairs is its sigma.

Unlike the GNSS course, this does not assume that the body points where it moves: a hand-held
receiver walked sideways, a rotorcraft flying backwards, a fixed-wing crabbing in wind. It needs
the velocity to change (a start, a turn, a walker's steps): on a straight steady track every
change is zero and the sigma stays large, and the course is the only heading source left.

The accelerometer bias is not removed: levelling at rest turns its horizontal part into tilt, so
that at rest the horizontal specific force is zero; the residual over a few seconds of motion is
part of the fitted spread.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..frames import quat_to_dcm

#: pairs kept (a bounded window: the live runner must not grow)
MAX_PAIRS = 60
MIN_PAIRS = 4


@dataclass(frozen=True)
class HeadingFit:
    d_yaw: float  #: rad, yaw to add to the filter's heading
    sigma: float  #: rad, 1-sigma
    n: int  #: pairs used
    path_m: float  #: horizontal GNSS path over the pairs (m)


def horizontal_force_increments(q_nb: np.ndarray, dvel_b: np.ndarray) -> np.ndarray:
    """(K, 2) ``R_nb(q_k) dv_b,k`` north/east, per sample of a block (m/s)."""
    R = quat_to_dcm(np.asarray(q_nb, float))
    return np.einsum("kij,kj->ki", R[:, :2, :], np.asarray(dvel_b, float))


def horizontal_force_increment(q_nb: np.ndarray, dvel_b: np.ndarray) -> np.ndarray:
    """(2,) ``sum_k (R_nb(q_k) dv_b,k)`` north/east over a block of samples (m/s)."""
    if len(dvel_b) == 0:
        return np.zeros(2)
    return horizontal_force_increments(q_nb, dvel_b).sum(axis=0)


def fit_heading(du: np.ndarray, dw: np.ndarray, noise_var: float = 0.0) -> tuple[float, float]:
    """``(d_yaw, sigma)`` of ``dw ~ Rz(d_yaw) du`` over the rows (2-D vectors, m/s): the
    Procrustes angle and its 1-sigma from the residual spread, at least ``noise_var`` (the
    variance per axis the GNSS velocities' sigmas give the changes), ``inf`` when undetermined."""
    du, dw = np.asarray(du, float), np.asarray(dw, float)
    s_cross = float(np.sum(du[:, 0] * dw[:, 1] - du[:, 1] * dw[:, 0]))
    s_dot = float(np.sum(du[:, 0] * dw[:, 0] + du[:, 1] * dw[:, 1]))
    d = math.atan2(s_cross, s_dot)
    c, s = math.cos(d), math.sin(d)
    e = dw - np.column_stack([c * du[:, 0] - s * du[:, 1], s * du[:, 0] + c * du[:, 1]])
    dof = 2 * du.shape[0] - 1
    energy = float(np.sum(du * du))
    if dof < 1 or energy <= 0.0:
        return d, math.inf
    return d, math.sqrt(max(float(np.sum(e * e)) / dof, noise_var) / energy)


class HeadingMatcher:
    """Collects, while the heading is pending, the inertial horizontal velocity (the running sum
    of :func:`horizontal_force_increment`) and the GNSS velocity at each fix, in a bounded
    window; :meth:`fit` matches the changes since the window's first fix."""

    def __init__(self):
        self.u = np.zeros(2)  # running inertial horizontal velocity change (m/s)
        self._pairs: deque = deque(maxlen=MAX_PAIRS)

    def add_block(self, q_nb: np.ndarray, dvel_b: np.ndarray) -> None:
        """Add a block's samples one by one, in order (a cumulative sum from the running value:
        the same result however a stream is cut into blocks)."""
        if len(dvel_b) == 0:
            return
        inc = horizontal_force_increments(q_nb, dvel_b)
        self.u = np.cumsum(np.vstack([self.u, inc]), axis=0)[-1]

    def add_fix(self, t: float, vel_n: np.ndarray, vel_sigma_n: np.ndarray) -> None:
        if np.all(np.isfinite(vel_n[:2])) and np.all(np.isfinite(vel_sigma_n[:2])):
            self._pairs.append((float(t), self.u.copy(), np.asarray(vel_n[:2], float).copy(),
                                float(np.mean(np.asarray(vel_sigma_n[:2], float) ** 2))))

    @property
    def full(self) -> bool:
        """The window holds ``MAX_PAIRS`` fixes (a straight steady track never converges)."""
        return len(self._pairs) == MAX_PAIRS

    def fit(self) -> HeadingFit | None:
        if len(self._pairs) < MIN_PAIRS:
            return None
        t = np.array([p[0] for p in self._pairs])
        u = np.array([p[1] for p in self._pairs])
        w = np.array([p[2] for p in self._pairs])
        var = np.array([p[3] for p in self._pairs])
        d, sigma = fit_heading(u[1:] - u[0], w[1:] - w[0], float(np.mean(var[1:]) + var[0]))
        speed = np.hypot(w[:, 0], w[:, 1])
        path = float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t)))
        return HeadingFit(d, sigma, len(self._pairs) - 1, path)
