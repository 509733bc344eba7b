"""The GTSAM estimators behind the one interface: ``batch``, ``isam2``, ``fixed-lag``.

``make_estimator(name).run(log, config, progress) -> RunResult``. The log is used without its
truth. See ``docs/graph.md`` for the model (frames, Earth, factors, solvers, outputs).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import gtsam
import numpy as np

from ..config import SlamnavConfig
from ..config.graph import GraphConfig
from ..errors import UnknownEstimatorError
from ..estimator import RunDiagnostics, RunResult, TimeSeries
from ..memory import release_freed_memory
from ..progress import Progress
from ..types import FlightLog
from . import aircraft_gate as air_gate, batch as bt
from .batch_outliers import outlier_fixes, too_many_outliers, velocity_outliers, without_fixes
from .diagnostics import downweighted, gnss_series, outlier_series
from .latency import (MAX_PASSES, RETAG_S, fix_latency, latency_keys, latency_profile,
                      latency_report, needs_retag, retag, step_times)
from .landmark_factors import LandmarkBuilder
from .landmark_initial import landmark_values
from .output import OUTPUT_NOTE, to_trajectory
from .problem import build_problem

log_ = logging.getLogger(__name__)

NAMES = ("batch", "isam2", "fixed-lag")
#: at most this many re-solves of the batch outlier removal; every fix is re-tested at each
#: solution, so good fixes next to a spike (pulled at first) come back
_OUTLIER_PASSES = 4


def _landmarks(log: FlightLog, cfg: GraphConfig):
    if not (cfg.use_landmarks and log.landmarks):
        return None
    return LandmarkBuilder(log.landmarks, cfg)


def batch_landmarks(prob, lmb: LandmarkBuilder | None) -> tuple[gtsam.Values, list]:
    """The initial values of the whole problem and the landmark factors of all keyframes (the
    landmarks initialised as their sightings come, as online)."""
    init = prob.initial_values()
    lm_facs: list = []
    if lmb is not None:
        lmb.attach(prob)
        for k in range(prob.n):
            new_vals, facs = lmb.process(k, prob.init_R[k], prob.init_p[k])
            for key, pt in new_vals.items():
                init.insert(key, pt)
            lm_facs += facs
    return init, lm_facs


@dataclass(frozen=True)
class _Rejected:
    """What the batch's gates took out: the keyframes whose fix went out (position and velocity
    factors), those whose velocity factor alone went out, the rejected aircraft samples."""

    fixes: frozenset = frozenset()
    velocities: frozenset = frozenset()
    air: tuple = ()  #: the items of the aircraft gate's dict

    def graph(self, prob, lm_facs) -> gtsam.NonlinearFactorGraph:
        return without_fixes(prob.factors + [lm_facs], prob.gnss_records, set(self.fixes),
                             air_gate.replacements(prob.aircraft_records, dict(self.air)),
                             self.velocities)


def _tested(prob, res, cfg, test_gnss: bool) -> _Rejected:
    """Every fix, velocity and aircraft-sensor sample tested at the solution ``res``."""
    if not test_gnss:
        return _Rejected(air=tuple(air_gate.rejected(prob.aircraft_records, res,
                                                     prob.aircraft_gate_probability).items()))
    return _Rejected(frozenset(outlier_fixes(prob.gnss_records, res, prob.lever_arm_b, cfg)),
                     frozenset(velocity_outliers(prob.gnss_records, res, cfg)),
                     tuple(air_gate.rejected(prob.aircraft_records, res,
                                             prob.aircraft_gate_probability).items()))


def _same(a: _Rejected, b: _Rejected) -> bool:
    return (a.fixes == b.fixes and a.velocities == b.velocities
            and air_gate.same(dict(a.air), dict(b.air)))


def _remove_outliers(prob, lm_facs, graph, res, cfg, rep, rej0: _Rejected = _Rejected(),
                     test_gnss: bool = True):
    """``(solution, graph, rejected, skipped)`` after the passes of modules batch_outliers and
    aircraft_gate: test every fix, GNSS velocity and aircraft-sensor sample at the solution,
    re-solve without the failing ones, until the sets are stable (``graph`` / ``res``: without
    ``rej0`` already; ``test_gnss`` False: the GNSS factors are not tested, ``rej0``'s stay). A
    final set of fixes above the plausible share of outliers is a log whose sigmas are wrong,
    not a fault: then the fixes stay (robust kernel only) with a warning, and ``skipped`` is
    True."""
    res0, graph0, rej = res, graph, rej0
    for _ in range(_OUTLIER_PASSES):
        found = _tested(prob, res, cfg, test_gnss)
        if not test_gnss:
            found = dataclasses.replace(found, fixes=rej0.fixes, velocities=rej0.velocities)
        if _same(found, rej):
            break
        rej = found
        graph = rej.graph(prob, lm_facs)
        res = bt.optimize(graph, res, cfg.factorization, cfg.lm_max_iterations, rep, check=False)
    too_many = too_many_outliers(set(rej.fixes), prob.gnss_records)
    if too_many:
        log_.warning("%s", too_many)
        prob.warnings.append(too_many)
        rej = dataclasses.replace(rej, fixes=frozenset())
        if not rej.air and not rej.velocities:
            return res0, graph0, rej, True
        graph = rej.graph(prob, lm_facs)
        res = bt.optimize(graph, res, cfg.factorization, cfg.lm_max_iterations, rep, check=False)
    return res, graph, rej, bool(too_many)


def _solve(prob, lmb, init, lm_facs, cfg, rep, task):
    """LM and the outlier passes: ``(solution, graph, rejected)``. With landmarks, the
    navigation graph and its outlier passes first, then the whole graph without those outliers
    from that solution, the landmarks placed from it (:mod:`.landmark_initial`), and the passes
    again at the whole solution (usually nothing changes there: no re-solve)."""
    if not lm_facs:
        graph = without_fixes(prob.factors, prob.gnss_records, set())
        res = bt.optimize(graph, init, cfg.factorization, cfg.lm_max_iterations, rep, task)
        return _remove_outliers(prob, [], graph, res, cfg, rep)[:3]
    nav = without_fixes(prob.factors, prob.gnss_records, set())
    nav_init = gtsam.Values(init)  # the navigation variables of ``init``
    for key in lmb.initialized.values():
        nav_init.erase(key)
    res = bt.optimize(nav, nav_init, cfg.factorization, cfg.lm_max_iterations, rep)
    res, _, rej, skipped = _remove_outliers(prob, [], nav, res, cfg, rep)
    graph = rej.graph(prob, lm_facs)
    res = bt.optimize(graph, landmark_values(lmb, res, init), cfg.factorization,
                      cfg.lm_max_iterations, rep, task)
    return _remove_outliers(prob, lm_facs, graph, res, cfg, rep, rej, test_gnss=not skipped)[:3]


@dataclass
class BatchEstimator:
    name: str = "batch"
    #: the GNSS latency passes (graph.estimate_gnss_latency, slamnav/graph/latency.py): the
    #: fixes (indices into the log's) that start a latency segment, where an earlier pass found
    #: the tags to jump; each fix's re-tagging shift (s); the pass
    latency_breaks: tuple[int, ...] = ()
    gnss_shift_s: tuple[float, ...] = ()
    latency_pass: int = 0

    def run(self, log: FlightLog, config: SlamnavConfig, progress: Progress | None = None) -> RunResult:
        progress = progress or Progress()
        log = log.without_truth()
        cfg = config.graph
        wall0 = time.perf_counter()
        as_given = log
        if self.gnss_shift_s:
            log = log.replace(gnss=retag(log.gnss, np.asarray(self.gnss_shift_s)))
        lmb = _landmarks(log, cfg)
        with progress.task("graph: preintegrate", total=None, unit="kf") as task:
            breaks = tuple(log.gnss.t[list(self.latency_breaks)]) if self.latency_breaks else ()
            prob = build_problem(log, cfg, lmb.epochs() if lmb else None, task,
                                 breaks, aircraft=config.aircraft)
        init, lm_facs = batch_landmarks(prob, lmb)
        t_build = time.perf_counter() - wall0
        rep = bt.SolveReport()
        with progress.task("graph: Levenberg-Marquardt", total=cfg.lm_max_iterations) as task:
            res, graph, rej = _solve(prob, lmb, init, lm_facs, cfg, rep, task)
        outliers, air = set(rej.fixes), dict(rej.air)
        release_freed_memory()  # LM's linear systems and trees: before the marginals' own
        t_solve = time.perf_counter() - wall0 - t_build
        with progress.task("graph: marginals", total=None, unit="kf") as task:  # spinner
            with_lm = lmb is not None and lmb.counters["landmarks"] > 0
            cov_idx = bt.covariance_indices(prob.kf_t, cfg.landmark_covariance_interval_s if with_lm
                                            else cfg.covariance_interval_s)
            extra = lmb.landmark_keys(res) if lmb is not None else []
            groups = bt.covariance_groups(cov_idx, extra)
            if cfg.estimate_gnss_latency:  # the segment latencies jointly (their GLS means)
                groups.append(latency_keys(prob.latency_segments))
            marg = bt.marginals(graph, res, rep.factorization or cfg.factorization, rep, groups)
            task.set_total(cov_idx.size if marg is not None else 0)
            states = bt.extract_states(res, prob.kf_t, marg, cov_idx if marg is not None else None,
                                       rep, graph, joint=True, task=task)
            lmap = lmb.landmark_map(res, marg, prob.frame) if lmb is not None else None
        release_freed_memory()  # the marginals' Bayes tree: before the IMU-rate output
        t_marg = time.perf_counter() - wall0 - t_build - t_solve
        latency = {}
        lat_series = {}
        if cfg.estimate_gnss_latency:
            idx = np.searchsorted(log.gnss.t, prob.gnss.t)  # the problem's fixes in the log's
            shift = np.asarray(self.gnss_shift_s) if self.gnss_shift_s else np.zeros(len(log.gnss))
            prof = latency_profile(res, marg, prob.gnss.t, prob.latency_segments, shift[idx])
            again = self._next_latency_pass(prof, prob, res, log, as_given, idx, shift)
            if again is not None:
                return again.run(as_given, config, progress)
            latency, lat_warnings = latency_report(prof)
            for w in lat_warnings:
                log_.warning("%s", w)
                prob.warnings.append(w)
            lat_series["gnss_latency"] = TimeSeries(0.5 * (prof.t0 + prof.t1),
                                                    np.column_stack([prof.tau, prof.sigma]),
                                                    ("latency", "sigma"), "s")
        traj = to_trajectory(prob.frame, states, prob.seg, log.imu, label="batch")
        used = {id(r.factor) for r in prob.gnss_records
                if r.k not in outliers and not (r.kind == "vel" and r.k in rej.velocities)}
        series = gnss_series(prob.gnss_records, states, prob.kf_t, prob.lever_arm_b, cfg,
                             lambda f: id(f) in used)
        series.update(outlier_series(prob, outliers))
        series.update(lat_series)
        if lmb is not None:
            series.update(lmb.residual_series(res))
        counters = dict(prob.counters, solver_fallbacks=rep.fallbacks, lm_iterations=rep.iterations,
                        gnss_outliers=len(outliers), gnss_velocity_outliers=len(rej.velocities),
                        **air_gate.counts(prob.aircraft_records, air),
                        gnss_downweighted=downweighted(series),
                        **(lmb.counters if lmb is not None else {}))
        values = {"factorization": rep.factorization, "final_error": rep.final_error,
                  "unobservable": ", ".join(sorted(set(rep.unobservable))),
                  "covariances": "none (marginals failed)" if marg is None else
                  "marginals, joint pose-velocity",
                  "time_build_s": t_build, "time_solve_s": t_solve, "time_marginals_s": t_marg,
                  "nav_frame": "local NED tangent frame at the first GNSS fix (n0)", **latency}
        events = [(float(t), s) for t, s in prob.events] + [(float(prob.kf_t[-1]), e) for e in rep.events]
        return RunResult(estimator=self.name, trajectory=traj, landmark_map=lmap,
                         diagnostics=RunDiagnostics(counters=counters, values=values, series=series,
                                                    warnings=prob.warnings,
                                                    events=events, standstills=prob.standstills),
                         output_note=OUTPUT_NOTE)


    def _next_latency_pass(self, prof, prob, res, log, as_given, idx, shift):
        """The estimator of the next latency pass, or None: re-tag the fixes by their regime's
        latency (the first-order model is exact only for a small one) and start a segment at
        each newly located step."""
        if self.latency_pass + 1 >= MAX_PASSES:
            return None
        brk = set(self.latency_breaks)
        if len(prof.regimes) > 1:
            at = step_times(prof, prob.gnss_records, res, prob.lever_arm_b, prob.gnss.t,
                            prob.latency_segments)
            brk |= set(np.searchsorted(log.gnss.t, at).tolist())
        if not (needs_retag(prof) and (brk != set(self.latency_breaks)
                                       or any(abs(float(np.mean(prof.residual[list(g)]))) > RETAG_S
                                              for g in prof.groups))):
            return None
        new = shift.copy()
        new[idx] = fix_latency(prof, prob.latency_segments)
        if retag(as_given.gnss, new) is None:
            return None
        log_.info("GNSS latency pass %d: re-tagging the fixes (regimes %s), segments from fixes %s",
                  self.latency_pass + 1, [round(r[2], 3) for r in prof.regimes], sorted(brk))
        return dataclasses.replace(self, latency_breaks=tuple(sorted(brk)),
                                   gnss_shift_s=tuple(float(x) for x in new),
                                   latency_pass=self.latency_pass + 1)


def make_estimator(name: str):
    """``batch`` | ``isam2`` | ``fixed-lag``."""
    if name == "batch":
        return BatchEstimator()
    if name in ("isam2", "fixed-lag"):
        from .incremental import IncrementalEstimator
        return IncrementalEstimator(name)
    raise UnknownEstimatorError(f"unknown graph estimator {name!r}; choose one of {', '.join(NAMES)}")
