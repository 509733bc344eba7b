"""Incremental solvers: ``isam2`` (causal + final smoothed) and ``fixed-lag`` (bounded memory).

Each keyframe's factors are added at its time; the new state is initialised by preintegrated
prediction from the previous estimate (position/velocity reset to the GNSS fix where one exists).
``isam2``: ``trajectory`` holds each keyframe's estimate right after its own update (causal, with
block-diagonal marginals of that moment: pose and velocity without their cross-covariance);
``extra_trajectories["smoothed"]`` is the final iSAM2 solution with full marginals.
``fixed-lag``: ``trajectory`` holds each keyframe's estimate at the last update it was inside the
window (lag-smoothed); ``extra_trajectories["causal"]`` the estimates right after its update.
On gtsam's IndeterminantLinearSystem the solver is rebuilt with the other factorization from the
factors so far (counted in ``solver_fallbacks``).

The run is a loop of :class:`~slamnav.graph.stepper.IncrementalStepper` over the problem's
keyframes (:func:`keyframe_inputs`); the live run drives the same stepper.
"""

from __future__ import annotations

import logging
import time

import gtsam
import numpy as np

from ..config import SlamnavConfig
from ..errors import EstimatorError
from ..estimator import RunDiagnostics, RunResult
from ..progress import Progress
from ..types import FlightLog
from . import batch as bt
from .diagnostics import downweighted, gate_series, gnss_series
from .landmark_factors import LandmarkBuilder, landmark_epochs
from .output import CAUSAL_NOTE, OUTPUT_NOTE, KeyframeStates, to_trajectory
from .problem import GraphProblem, build_problem
from .stepper import IncrementalStepper, KeyframeEstimate, KeyframeInput

log_ = logging.getLogger(__name__)


def keyframe_inputs(prob: GraphProblem, use_gnss_velocity: bool):
    """The problem's keyframes as the stepper's inputs, in time order."""
    by_k: dict[int, list] = {}
    for r in prob.gnss_records:
        by_k.setdefault(r.k, []).append(r)
    g = prob.gnss
    for k in range(prob.n):
        j = int(prob.fix_at_kf[k])
        yield KeyframeInput(
            k=k, t=float(prob.kf_t[k]), factors=prob.factors[k],
            pim=prob.pims[k - 1] if k else None,
            start=(prob.init_R[0], prob.init_p[0], prob.init_v[0]) if k == 0 else None,
            fix_p_ant_n0=g.p_ant_n0[j] if j >= 0 else None,
            fix_v_ant_n0=g.v_ant_n0[j] if j >= 0 and g.has_vel[j] and use_gnss_velocity else None,
            records=tuple(by_k.get(k, ())),
            extra_values=prob.extra_values[k] if prob.extra_values else None)


class _Collected:
    """The stepper's estimates over the run: causal per keyframe, and (fixed-lag) each
    keyframe's last estimate inside the window."""

    def __init__(self, K: int):
        self.est: list[KeyframeEstimate] = []
        self.lR, self.lp, self.lv = np.empty((K, 3, 3)), np.empty((K, 3)), np.empty((K, 3))
        self.lbg, self.lba = np.empty((K, 3)), np.empty((K, 3))

    def lagged(self, states) -> None:
        for kk, R, p, v, bg, ba in states:
            self.lR[kk], self.lp[kk], self.lv[kk], self.lbg[kk], self.lba[kk] = R, p, v, bg, ba

    def causal(self, kf_t: np.ndarray) -> KeyframeStates:
        e = self.est
        ccov = np.array([x.cov_xv for x in e])
        ccb = np.array([x.cov_b for x in e])
        idx = np.flatnonzero(np.isfinite(ccov).all(axis=(1, 2)) & np.isfinite(ccb).all(axis=(1, 2)))
        return KeyframeStates(t=kf_t, R=np.array([x.R for x in e]), p=np.array([x.p for x in e]),
                              v=np.array([x.v for x in e]), bg=np.array([x.bg for x in e]),
                              ba=np.array([x.ba for x in e]), cov_idx=idx, cov_xv=ccov[idx],
                              cov_b=ccb[idx])

    def lagged_states(self, kf_t: np.ndarray) -> KeyframeStates:
        return KeyframeStates(t=kf_t, R=self.lR, p=self.lp, v=self.lv, bg=self.lbg, ba=self.lba)

    @property
    def latencies(self) -> np.ndarray:
        return np.array([x.latency_s for x in self.est])


class IncrementalEstimator:
    def __init__(self, name: str):
        self.name = name

    def run(self, log: FlightLog, config: SlamnavConfig, progress: Progress | None = None) -> RunResult:
        progress = progress or Progress()
        log = log.without_truth()
        cfg = config.graph
        if cfg.estimate_gnss_latency:
            raise EstimatorError("the GNSS latency is estimated by batch only (a variable shared "
                                 "by every GNSS factor)")
        wall0 = time.perf_counter()
        lmb = (LandmarkBuilder(log.landmarks, cfg, online=True)
               if (cfg.use_landmarks and log.landmarks) else None)
        with progress.task("graph: preintegrate", total=None, unit="kf") as task:
            prob = build_problem(log, cfg, landmark_epochs(log, cfg, online=True) if lmb else None,
                                 task, aircraft=config.aircraft)
        if lmb is not None:
            lmb.attach(prob)
        t_build = time.perf_counter() - wall0
        st = IncrementalStepper(self.name, cfg, log.meta.imu_noise, prob.lever_arm_b,
                                float(prob.kf_t[0]), lmb)
        col = _Collected(prob.n)
        with progress.task(f"graph: {self.name}", total=prob.n, unit="kf") as task:
            for kf in keyframe_inputs(prob, cfg.use_gnss_velocity):
                col.est.append(st.step(kf, last=kf.k == prob.n - 1))
                if st.kind == "fixed-lag":
                    col.lagged(st.window_states(kf.k))
                task.advance(1)
        times = {"time_build_s": t_build, "time_online_loop_s": time.perf_counter() - wall0 - t_build}
        return self._result(log, cfg, prob, st, col, lmb, wall0, times)

    def _result(self, log, cfg, prob, st: IncrementalStepper, col: _Collected, lmb, wall0,
                times) -> RunResult:
        kf_t, arm, gate, book = prob.kf_t, prob.lever_arm_b, st.gate, st.book
        causal = col.causal(kf_t)
        extra = {}
        values = {"factorization": st.fac, "unobservable": ", ".join(sorted(set(book.unobservable)))}
        counters = dict(prob.counters, solver_fallbacks=book.fallbacks, gnss_outliers=gate.outliers,
                        gnss_outliers_readmitted=gate.forced)
        events = list(prob.events) + book.events
        if lmb is not None:
            counters.update(lmb.counters, landmark_factors_dropped_outside_window=book.lm_dropped)
            if st.kind == "fixed-lag":
                counters["landmarks_dropped_unconstrained_in_window"] = book.lm_unfixed
        lmap = None
        if st.kind == "isam2":
            main, series, lmap = self._smoothed(log, cfg, prob, st, lmb, causal, extra, values,
                                                counters, events, wall0, times)
        else:
            lagged = col.lagged_states(kf_t)
            main = to_trajectory(prob.frame, lagged, prob.seg, log.imu, label="fixed-lag")
            extra["causal"] = to_trajectory(prob.frame, causal, prob.seg, log.imu, label="fixed-lag-causal",
                                            causal=True)
            series = gnss_series(prob.gnss_records, lagged, kf_t, arm, cfg, gate.admits)
            values["fixed_lag_s"] = cfg.fixed_lag_s
            values["fixed_lag_kind"] = cfg.fixed_lag_kind
        values.update(times)
        values["time_total_s"] = time.perf_counter() - wall0
        lat = col.latencies
        values["latency_median_s"] = float(np.median(lat))
        values["latency_p95_s"] = float(np.percentile(lat, 95))
        values["latency_max_s"] = float(lat.max())
        series.update(gate_series(gate))
        counters["gnss_downweighted"] = downweighted(series)
        from ..estimator import TimeSeries
        # first: the recording's diagnostics view shows the first few series of a run
        series = {"update_latency": TimeSeries(t=kf_t, values=lat, columns=("s",), unit="s"), **series}
        if st.kind == "isam2":
            note = (f"trajectory: {CAUSAL_NOTE}; extra 'smoothed': {OUTPUT_NOTE}; "
                    "causal covariances block-diagonal (pose, velocity)")
        else:
            note = (f"trajectory (lag-smoothed): {OUTPUT_NOTE}; extra 'causal': {CAUSAL_NOTE}; "
                    "causal covariances block-diagonal (pose, velocity)")
        return RunResult(estimator=self.name, trajectory=main, landmark_map=lmap,
                         extra_trajectories=extra,
                         diagnostics=RunDiagnostics(counters=counters, values=values, latencies_s=lat,
                                                    warnings=prob.warnings,
                                                    series=series, events=events,
                                                    standstills=prob.standstills),
                         output_note=note)

    @staticmethod
    def _smoothed(log, cfg, prob, st: IncrementalStepper, lmb, causal, extra, values, counters,
                  events, wall0, times):
        """isam2's end: the final smoothed solution with its marginals (``extra['smoothed']``);
        returns (causal trajectory, GNSS series, landmark map)."""
        kf_t, solver, unobs = prob.kf_t, st.solver, list(st.book.unobservable)
        t_loop0 = wall0 + times["time_build_s"] + times["time_online_loop_s"]
        # forced relinearisation steps with a full back-substitution first: the in-loop
        # wildfire threshold leaves the deltas of old, untouched states stale
        up = gtsam.ISAM2UpdateParams()
        up.force_relinearize = True
        up.forceFullSolve = True
        for _ in range(cfg.isam2_final_relinearizations):
            solver.s.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), up)
        res = solver.s.calculateBestEstimate()
        t_final = time.perf_counter() - t_loop0
        values["time_final_relinearizations_s"] = t_final
        rep = bt.SolveReport()
        # the marginals the outputs read, in one pass over one elimination of the graph at
        # ``res`` (module covariance; iSAM2's own tree answers one query at a time, and a
        # joint query passes the landmark clique at the root: 0.8 s each on survey_grid)
        with_lm = lmb is not None and lmb.counters["landmarks"] > 0
        cov_idx = bt.covariance_indices(kf_t, cfg.landmark_covariance_interval_s if with_lm
                                        else cfg.covariance_interval_s)
        marg = bt.marginals(st.all_graph, res, cfg.factorization, rep, bt.covariance_groups(
            cov_idx, lmb.landmark_keys(res) if lmb is not None else []))
        sm = bt.extract_states(res, kf_t, marg, cov_idx if marg is not None else None, rep,
                               st.all_graph, joint=True)
        values["time_smoothed_marginals_s"] = time.perf_counter() - t_loop0 - t_final
        extra["smoothed"] = to_trajectory(prob.frame, sm, prob.seg, log.imu, label="isam2-smoothed")
        lmap = lmb.landmark_map(res, marg, prob.frame) if lmb is not None else None
        series = gnss_series(prob.gnss_records, sm, kf_t, prob.lever_arm_b, cfg, st.gate.admits)
        main = to_trajectory(prob.frame, causal, prob.seg, log.imu, label="isam2", causal=True)
        values["smoothed_covariances"] = "marginals" if marg is not None else "none"
        unobs += rep.unobservable
        values["unobservable"] = ", ".join(sorted(set(unobs)))
        counters["solver_fallbacks"] += rep.fallbacks
        events += [(float(kf_t[-1]), e) for e in rep.events]
        return main, series, lmap
