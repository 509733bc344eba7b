"""Levenberg-Marquardt over the whole graph and marginal covariances, with the factorization
fallback (CHOLESKY <-> QR) on gtsam's IndeterminantLinearSystem, and a report of what was
unobservable."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import gtsam
import numpy as np

from ..errors import EstimatorError
from .covariance import SelectedMarginals, gtsam_marginals
from .keys import B, V, X, key_in_message
from .output import KeyframeStates

log_ = logging.getLogger(__name__)


def is_indeterminant(e: Exception) -> bool:
    """gtsam's IndeterminantLinearSystemException (its message says "Indeterminate")."""
    return "ndetermina" in str(e)


@dataclass
class SolveReport:
    factorization: str = ""
    fallbacks: int = 0
    unobservable: list[str] = field(default_factory=list)
    iterations: int = 0
    final_error: float = float("nan")
    events: list[str] = field(default_factory=list)


#: LM stops when an iteration lowers the error by less than this (relative, absolute); 1e-9
#: (1e-6 before): on the real walk log's outage scenario the solutions of damping factor 10 and
#: 2 differed by 1 mm at 1e-6 and agree at 1e-9, closer to the optimum (docs/graph.md)
REL_TOL = 1e-9
#: ... or by less than ABS_TOL in absolute terms: "the step is below the noise". Near the optimum
#: an iteration lowers the error E = 1/2 sum r' S^-1 r by 1/2 |dx|^2_H (the step's Mahalanobis
#: length in the posterior's sigmas), so a decrease <= 1e-4 means the last step moved the joint
#: state by <= sqrt(2e-4) = 0.014 sigma, every variable by less, and the next step is smaller
#: still. 1e-4 (1e-6 before) saves the confirming iteration of each solve on the 510 s benchmark
#: log (10 -> 8 iterations; positions change by <= 0.03 mm) and 2 of 16 on the real walk log's
#: outage scenario (<= 0.08 mm; per-outage maxima 0.2498 / 0.2517 m before and after;
#: docs/performance.md)
ABS_TOL = 1e-4
#: LM's damping factor per rejected (/ accepted) step: gtsam's default 10 jumps the damping so
#: far after a rejected step that the next ones crawl; 2 needs 17 instead of 45 iterations on
#: the real walk log (36 instead of 74 with the estimated IMU scale factors / misalignments),
#: and the simulated flights 5 (no step rejected there; docs/graph.md)
LAMBDA_FACTOR = 2.0


def _lm(graph, init, factorization: str, max_it: int, task=None):
    p = gtsam.LevenbergMarquardtParams()
    p.setMaxIterations(max_it)
    p.setLinearSolverType("MULTIFRONTAL_QR" if factorization == "QR" else "MULTIFRONTAL_CHOLESKY")
    p.setRelativeErrorTol(REL_TOL)
    p.setAbsoluteErrorTol(ABS_TOL)
    p.setlambdaFactor(LAMBDA_FACTOR)
    if task is not None:
        def hook(iteration: int, error_before: float, error_after: float) -> None:
            task.set_postfix(f"error {error_after:.6g}")
            task.advance(1)
        p.iterationHook = hook
    opt = gtsam.LevenbergMarquardtOptimizer(graph, init, p)
    res = opt.optimize()
    return res, opt.iterations(), opt.error()


def optimize(graph: gtsam.NonlinearFactorGraph, init: gtsam.Values, first: str, max_it: int,
             report: SolveReport, task=None, check: bool = True) -> gtsam.Values:
    """LM with the first factorization, falling back to the other on an indeterminant system.
    ``task`` (a progress task) advances once per iteration, out of at most ``max_it`` per try
    (LM usually converges sooner). ``check``: :func:`check_converged` on the result (off for a
    re-solve that starts from a solution already checked, e.g. after removing outliers: there
    0 iterations means "already at the optimum", not "stuck at the initial guess")."""
    order = [first, "QR" if first == "CHOLESKY" else "CHOLESKY"]
    last = None
    for i, fac in enumerate(order):
        if task is not None:
            task.set_total((i + 1) * max_it)
        try:
            res, it, err = _lm(graph, init, fac, max_it, task)
        except RuntimeError as e:
            if not is_indeterminant(e):
                raise
            last = e
            var = key_in_message(str(e))
            if var:
                report.unobservable.append(var)
            report.fallbacks += 1
            report.events.append(f"LM {fac}: indeterminant system near {var}; trying the fallback")
            log_.warning("LM %s failed near %s; falling back", fac, var)
            continue
        report.factorization, report.iterations, report.final_error = fac, it, err
        if check:
            improving = it >= max_it and _still_improving(graph, res, fac, err)
            check_converged(it, graph.error(init), err, residual_dims(graph), improving, report)
        return res
    raise EstimatorError(f"Levenberg-Marquardt failed with both factorizations: the graph is "
                         f"under-constrained near {', '.join(report.unobservable) or '?'} ({last})")


#: normalised error (2 x error / residual dimensions, ~1 for a model that fits) above which an
#: LM run that never moved from its initial guess is refused as not a solution
MAX_CHI2_PER_DIM_UNMOVED = 100.0


def residual_dims(graph: gtsam.NonlinearFactorGraph) -> int:
    return sum(graph.at(i).dim() for i in range(graph.size()) if graph.at(i) is not None)


def _still_improving(graph, values, factorization: str, error: float) -> bool:
    """One more LM iteration from ``values`` still lowers the error beyond LM's tolerance."""
    _, _, err2 = _lm(graph, values, factorization, 1)
    return error - err2 > REL_TOL * error + ABS_TOL


def check_converged(iterations: int, error_start: float, error_end: float, dims: int,
                    stopped_improving: bool, report: SolveReport) -> None:
    """Refuse an LM "solution" that is its initial guess although the graph does not fit it (every
    step was rejected: the noise model or the data are inconsistent); warn loudly, with the
    reason, when LM stopped at its iteration limit while it was still improving
    (``stopped_improving``)."""
    chi2 = 2.0 * error_end / max(dims, 1)
    if iterations == 0 and chi2 > MAX_CHI2_PER_DIM_UNMOVED:
        raise EstimatorError(
            f"Levenberg-Marquardt could not improve its initial guess (error {error_end:.4g}, "
            f"{chi2:.3g} per residual where ~1 fits): every step was rejected, so the noise "
            "model or the data are inconsistent (check the IMU noise spec and the GNSS sigmas); "
            "the initial guess is not returned as a solution")
    if stopped_improving:
        msg = (f"Levenberg-Marquardt stopped at its iteration limit ({iterations}) before converging "
               f"(error {error_start:.4g} -> {error_end:.4g}, {chi2:.3g} per residual where ~1 "
               "fits): the solution may be far from the optimum; raise graph.lm_max_iterations "
               "or check the noise model")
        report.events.append(msg)
        log_.warning("%s", msg)


def _qr_marginals(graph, values):
    return gtsam_marginals(graph, values, "QR")


def _note_failure(report: SolveReport, e: Exception, what: str) -> None:
    var = key_in_message(str(e))
    if var:
        report.unobservable.append(var)
    report.fallbacks += 1
    report.events.append(f"{what}: indeterminant near {var}")


def marginals(graph, values, first: str, report: SolveReport, groups=None):
    """Marginal covariances of the solution for the ``groups`` of keys the outputs need (default:
    every variable on its own), computed in one pass over the Bayes tree
    (:class:`~slamnav.graph.covariance.SelectedMarginals`, the queries of ``gtsam.Marginals``):
    Cholesky, falling back to QR; None, with the reason in the report, when neither works. LM
    may have "converged" on a graph that is not fully observable: this is where it shows."""
    if groups is None:
        groups = [(int(k),) for k in values.keys()]
    for fac in ([first] if first == "QR" else [first, "QR"]):
        try:
            return SelectedMarginals(graph, values, groups, fac)
        except RuntimeError as e:
            if not is_indeterminant(e):
                raise
            _note_failure(report, e, f"Marginals {fac}")
    return None


def covariance_groups(cov_idx: np.ndarray, extra_keys=()) -> list[tuple[int, ...]]:
    """The key groups the outputs read: [x, v] and b at each covariance keyframe, then each of
    ``extra_keys`` (landmarks, the latency variable) on its own. The outputs read no pose-bias
    cross-covariance, and with the estimated IMU calibration the last keyframe's bias shares no
    factor (hence maybe no clique) with its pose: a joint [x, v, b] group there would need
    another elimination of the whole graph (docs/graph.md)."""
    out: list[tuple[int, ...]] = []
    for k in cov_idx:
        out += [(X(int(k)), V(int(k))), (B(int(k)),)]
    return out + [(int(k),) for k in extra_keys]


def covariance_indices(kf_t: np.ndarray, interval_s: float) -> np.ndarray:
    """Keyframes at which covariances are taken: every one, or thinned to ``interval_s``."""
    if interval_s <= 0:
        return np.arange(kf_t.size)
    out, last = [], -np.inf
    for k, t in enumerate(kf_t):
        if t - last >= interval_s - 1e-9 or k == kf_t.size - 1:
            out.append(k)
            last = t
    return np.asarray(out, int)


def extract_states(values: gtsam.Values, kf_t: np.ndarray, marg=None, cov_idx=None,
                   report: SolveReport | None = None, graph=None, joint: bool = True,
                   task=None) -> KeyframeStates:
    """States at keyframes and (where ``marg`` is given) their marginal covariances at the
    ``cov_idx`` keyframes; ``marg`` is a ``gtsam.Marginals`` or a solved ``gtsam.ISAM2`` (same
    queries; isam2 passes its own Bayes tree instead of eliminating the graph again); a failing
    query switches once to the QR fallback, then skips the keyframe (reported). ``joint``: the
    9x9 pose-velocity joint marginal; otherwise pose and velocity blocks separately (no
    cross-covariance) -- gtsam's joint query is ~70x slower on landmark graphs, whose big root
    clique every query has to pass. ``task`` (progress) advances once per covariance keyframe."""
    K = kf_t.size
    R, p, v = np.empty((K, 3, 3)), np.empty((K, 3)), np.empty((K, 3))
    bg, ba = np.empty((K, 3)), np.empty((K, 3))
    for k in range(K):
        pose = values.atPose3(X(k))
        R[k] = pose.rotation().matrix()
        p[k] = pose.translation()
        v[k] = values.atVector(V(k))
        b = values.atConstantBias(B(k))
        bg[k], ba[k] = b.gyroscope(), b.accelerometer()
    cxv = cb = None
    if marg is not None and cov_idx is not None and cov_idx.size:
        cxv = np.empty((cov_idx.size, 9, 9))
        cb = np.empty((cov_idx.size, 6, 6))
        ok = np.ones(cov_idx.size, bool)
        switched = False
        for i, k in enumerate(cov_idx):
            kv = gtsam.KeyVector([X(int(k)), V(int(k))])
            for _ in range(2):
                try:
                    if joint:  # [x, v] jointly and b (the groups of covariance_groups)
                        cxv[i] = marg.jointMarginalCovariance(kv).fullMatrix()
                        cb[i] = marg.marginalCovariance(B(int(k)))
                    else:
                        cxv[i] = 0.0
                        cxv[i, :6, :6] = marg.marginalCovariance(X(int(k)))
                        cxv[i, 6:, 6:] = marg.marginalCovariance(V(int(k)))
                        cb[i] = marg.marginalCovariance(B(int(k)))
                    break
                except RuntimeError as e:
                    if not is_indeterminant(e) or report is None:
                        raise
                    _note_failure(report, e, f"marginal at keyframe {k}")
                    if switched or graph is None:
                        ok[i] = False
                        break
                    marg, switched = _qr_marginals(graph, values), True
            if task is not None:
                task.advance(1)
        cov_idx, cxv, cb = np.asarray(cov_idx)[ok], cxv[ok], cb[ok]
    return KeyframeStates(t=kf_t, R=R, p=p, v=v, bg=bg, ba=ba,
                          cov_idx=None if cxv is None else np.asarray(cov_idx),
                          cov_xv=cxv, cov_b=cb)
