"""Filter consistency: NEES against the estimate's covariance, NIS summaries, χ² bounds.

NEES (normalised estimation error squared) at an epoch is ``e^T P^-1 e`` with the 9-element error
``e = [dp_n (m), dv_n (m/s), dtheta_n (rad)]`` (the layout of ``Trajectory.nav_cov``). For a
consistent estimator it is χ²-distributed with 9 degrees of freedom (mean 9). The errors are
computed at the estimate epochs (:mod:`.errors`) and interpolated linearly to the covariance
epochs ``cov_t`` (exact where ``cov_t`` is a subset of the estimate epochs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..chi2 import chi2_ppf
from .errors import NavErrors

NAV_DOF = 9


@dataclass(frozen=True, eq=False)
class NeesSeries:
    t: np.ndarray  #: (K,) epochs
    nees: np.ndarray  #: (K,) full 9-dof NEES
    nees_pos: np.ndarray  #: (K,) 3-dof NEES of the position block
    dof: int = NAV_DOF
    source: str = "full covariance"  #: or "per-axis sigmas" (what trajectory.csv carries)


def chi2_interval(dof: int, probability: float = 0.95, n: int = 1) -> tuple[float, float]:
    """Two-sided ``probability`` interval of the mean of ``n`` independent χ²(dof) values."""
    a = (1.0 - probability) / 2.0
    return chi2_ppf(a, dof * n) / n, chi2_ppf(1.0 - a, dof * n) / n


def _error_matrix(err: NavErrors) -> np.ndarray:
    return np.hstack([err.dp_n, err.dv_n, err.dtheta_n])


def nees_series(err: NavErrors, cov_t: np.ndarray, nav_cov: np.ndarray) -> NeesSeries | None:
    """NEES at the covariance epochs inside the error span, or None if none is."""
    cov_t = np.asarray(cov_t, float)
    k = (cov_t >= err.t[0]) & (cov_t <= err.t[-1])
    if not k.any() or len(err) == 0:
        return None
    t = cov_t[k]
    P = np.asarray(nav_cov, float)[k]
    E = _error_matrix(err)
    e = np.column_stack([np.interp(t, err.t, E[:, j]) for j in range(9)])
    nees = nees_quadratic(e, P)
    nees_pos = nees_quadratic(e[:, :3], P[:, :3, :3])
    return NeesSeries(t=t, nees=nees, nees_pos=nees_pos)


def nees_quadratic(e: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``e_k^T P_k^-1 e_k`` per row of the stacks ``e`` (K, d) and ``P`` (K, d, d), via a
    symmetric solve (pseudo-inverse where singular): the one NEES quadratic form of slamnav."""
    if e.shape[0] == 0:
        return np.zeros(0)
    Ps = 0.5 * (P + np.swapaxes(P, 1, 2))
    try:
        x = np.linalg.solve(Ps, e[..., None])[..., 0]
    except np.linalg.LinAlgError:  # some epoch is singular: pseudo-inverse per epoch
        x = np.einsum("kij,kj->ki", np.linalg.pinv(Ps, hermitian=True), e)
    return np.einsum("ki,ki->k", e, x)


def nees_diag_series(err: NavErrors) -> np.ndarray | None:
    """Per-epoch NEES from the per-axis 1-sigmas alone (position, velocity, Euler angles),
    ignoring correlations; None unless all three sigma groups exist. 9 degrees of freedom."""
    if err.pos_sigma_n is None or err.vel_sigma_n is None or err.att_sigma is None:
        return None
    e = np.hstack([err.dp_n, err.dv_n, err.deuler])
    s = np.hstack([err.pos_sigma_n, err.vel_sigma_n, err.att_sigma])
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(s > 0, e / s, np.nan)
    return np.sum(z * z, axis=1)


def fraction_inside(values: np.ndarray, dof: int, probability: float = 0.95) -> float:
    """Fraction of per-epoch χ² values inside the two-sided per-epoch interval."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan")
    lo, hi = chi2_interval(dof, probability)
    return float(np.mean((v >= lo) & (v <= hi)))
