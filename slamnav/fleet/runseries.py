"""Per-run consistency and error series of one estimator on one simulated flight.

Computed on the worker right after the estimator ran (it has the truth and the covariances in
memory) and written beside the run's outputs as ``consistency.npz``; the client only reads
these small files to average over runs. Arrays, all at the run's evaluation epochs ``t``
(the estimate's covariance epochs ``cov_t``, thinned to at most ``max_rate_hz``):

- ``err`` (K, 9): ``[dp_n (m), dv_n (m/s), dtheta_n (rad)]``, estimate − truth
  (:func:`slamnav.eval.errors.nav_errors`, the layout of ``Trajectory.nav_cov``);
- ``sigma`` (K, 9): the estimate's own 1-sigma of the same components (sqrt of the covariance
  diagonal; NaN where the estimate has none);
- ``nees`` (K,): ``e^T P^-1 e`` (9 dof), and ``nees_pos``, ``nees_vel``, ``nees_att`` (3 dof,
  the diagonal blocks); NaN without covariance;
- ``nis_t``, ``nis``, ``nis_dof``: the GNSS normalised innovation squared the estimator reports
  (``RunResult.diagnostics.series["gnss_nis"]``) and its degrees of freedom per update
  (see :func:`nis_arrays`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..errors import SlamnavError
from ..eval.consistency import nees_quadratic
from ..io.atomic import atomic_path
from ..types import Trajectory

log_ = logging.getLogger(__name__)

SERIES_FILE = "consistency.npz"
NIS_SERIES = "gnss_nis"
INNOVATION_SERIES = ("gnss_innovation_pos", "gnss_innovation_vel")
#: default thinning of the evaluation epochs (Hz): NEES at 200 Hz is strongly correlated
MAX_RATE_HZ = 10.0
NAV_BLOCKS = {"pos": slice(0, 3), "vel": slice(3, 6), "att": slice(6, 9)}


@dataclass(frozen=True, eq=False)
class RunSeries:
    t: np.ndarray
    err: np.ndarray
    sigma: np.ndarray
    nees: np.ndarray
    nees_pos: np.ndarray
    nees_vel: np.ndarray
    nees_att: np.ndarray
    nis_t: np.ndarray
    nis: np.ndarray
    nis_dof: np.ndarray

    @property
    def has_cov(self) -> bool:
        return bool(np.isfinite(self.nees).any())


def thin_epochs(t: np.ndarray, max_rate_hz: float) -> np.ndarray:
    """Indices of ``t`` keeping the first epoch of every ``1/max_rate_hz`` bin."""
    t = np.asarray(t, float)
    if t.size == 0 or max_rate_hz <= 0:
        return np.arange(t.size)
    b = np.floor((t - t[0]) * max_rate_hz + 1e-9).astype(np.int64)
    return np.flatnonzero(np.r_[True, b[1:] != b[:-1]])


def nis_arrays(result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, nis, dof) of the estimator's GNSS NIS series (empty if it reports none).

    The dimension of each update comes from a ``dof`` column of the series when it has one,
    else from the innovation series the estimator reports at the same epochs
    (``gnss_innovation_pos`` / ``gnss_innovation_vel``: the finite components were used).
    Without either the NIS cannot be placed against χ² bounds and is left out (logged)."""
    empty = np.zeros(0), np.zeros(0), np.zeros(0, np.int64)
    series = result.diagnostics.series
    ts = series.get(NIS_SERIES)
    if ts is None or len(ts.t) == 0:
        return empty
    t = np.asarray(ts.t, float)
    v = np.asarray(ts.values, float)
    cols = tuple(ts.columns)
    if v.ndim == 2 and "dof" in cols:
        nis = v[:, cols.index("nis") if "nis" in cols else 0]
        dof = v[:, cols.index("dof")]
    else:
        nis = v if v.ndim == 1 else v[:, 0]
        dof = np.zeros(t.size)
        found = False
        for name in INNOVATION_SERIES:
            inn = series.get(name)
            if inn is None:
                continue
            vals = np.asarray(inn.values, float).reshape(len(inn.t), -1)
            if len(inn.t) != t.size or not np.allclose(inn.t, t, rtol=0, atol=1e-9):
                log_.warning("%s: %s is not at the NIS epochs; NIS left out", result.estimator,
                             name)
                return empty
            dof = dof + np.isfinite(vals).sum(axis=1)
            found = True
        if not found:
            log_.warning("%s: series %r has no 'dof' column and no innovation series; NIS "
                         "left out", result.estimator, NIS_SERIES)
            return empty
    ok = np.isfinite(nis) & np.isfinite(dof) & (dof > 0)
    return t[ok], nis[ok], dof[ok].astype(np.int64)


def _evaluated_rows(est: Trajectory, truth: Trajectory) -> np.ndarray:
    """The estimate rows :func:`slamnav.eval.align.match_truth` evaluates (inside the truth's
    span and outside its gaps), without interpolating the truth at all of them."""
    from ..eval.align import TIME_TOLERANCE_S, in_truth_gap
    keep = np.flatnonzero((est.t >= truth.t[0] - TIME_TOLERANCE_S)
                          & (est.t <= truth.t[-1] + TIME_TOLERANCE_S))
    keep = keep[~in_truth_gap(truth.t, est.t[keep])]
    if keep.size == 0:
        raise SlamnavError(f"estimate [{est.t[0]:.3f}, {est.t[-1]:.3f}] s does not overlap the "
                           f"truth [{truth.t[0]:.3f}, {truth.t[-1]:.3f}] s")
    return keep


def run_series(truth: Trajectory, result, *, max_rate_hz: float = MAX_RATE_HZ) -> RunSeries:
    """The series of ``result`` (a RunResult) against ``truth``; see the module docstring.

    The errors are linear interpolations, at the (thinned) evaluation epochs, of the errors at
    the estimate's own epochs; only the two estimate epochs around each evaluation epoch are
    compared with the truth (the same numbers as evaluating every epoch, ~20x less work at a
    200 Hz output)."""
    from ..eval.align import interpolate_trajectory
    from ..eval.errors import nav_errors_matched
    est = result.trajectory
    keep = _evaluated_rows(est, truth)
    t_err = est.t[keep]
    if est.cov_t is not None:
        k = (est.cov_t >= t_err[0]) & (est.cov_t <= t_err[-1])
        t_all, P_all = est.cov_t[k], est.nav_cov[k]
        sel = thin_epochs(t_all, max_rate_hz)
        t, P = t_all[sel], P_all[sel]
    else:
        sel = thin_epochs(t_err, max_rate_hz)
        t, P = t_err[sel], None
    j = np.clip(np.searchsorted(t_err, t), 0, t_err.size - 1)
    rows = keep[np.unique(np.concatenate([j, np.maximum(j - 1, 0)]))]
    err = nav_errors_matched(est, rows, interpolate_trajectory(truth, est.t[rows]))
    E = np.hstack([err.dp_n, err.dv_n, err.dtheta_n])
    e = np.column_stack([np.interp(t, err.t, E[:, j]) for j in range(9)])
    nan = np.full(t.size, np.nan)
    if P is not None:
        sigma = np.sqrt(np.clip(np.diagonal(P, axis1=1, axis2=2), 0.0, None))
        nees = nees_quadratic(e, P)
        blocks = {b: nees_quadratic(e[:, s], P[:, s, s]) for b, s in NAV_BLOCKS.items()}
    else:
        sigma = np.full((t.size, 9), np.nan)
        for cols, a in ((slice(0, 3), err.pos_sigma_n), (slice(3, 6), err.vel_sigma_n)):
            if a is not None:
                sigma[:, cols] = np.column_stack([np.interp(t, err.t, a[:, j]) for j in range(3)])
        nees, blocks = nan, {b: nan for b in NAV_BLOCKS}
    nis_t, nis, nis_dof = nis_arrays(result)
    return RunSeries(t=t, err=e, sigma=sigma, nees=nees, nees_pos=blocks["pos"],
                     nees_vel=blocks["vel"], nees_att=blocks["att"], nis_t=nis_t, nis=nis,
                     nis_dof=nis_dof)


def write_run_series(rs: RunSeries, path: str | Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{f.name: getattr(rs, f.name) for f in fields(RunSeries)})
    return path


def read_run_series(path: str | Path) -> RunSeries:
    try:
        with np.load(path) as z:
            return RunSeries(**{f.name: z[f.name] for f in fields(RunSeries)})
    except (OSError, KeyError, ValueError) as e:
        raise SlamnavError(f"{path}: unreadable consistency series ({e})") from None
