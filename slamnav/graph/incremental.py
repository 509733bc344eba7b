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
from .gnss_gate import OnlineGnssGate
from .imu import bias_to_gtsam
from .keys import B, V, X, key_in_message
from .landmark_factors import LandmarkBuilder, landmark_epochs
from .output import CAUSAL_NOTE, OUTPUT_NOTE, KeyframeStates, to_trajectory
from .problem import build_problem

log_ = logging.getLogger(__name__)


def _isam_params(cfg, factorization: str, noise=None) -> gtsam.ISAM2Params:
    """iSAM2 parameters; with per-type thresholds, positions (GNSS-reset every epoch, linear in
    the factors) do not trigger relinearisation of the whole recent trajectory."""
    p = gtsam.ISAM2Params()
    if cfg.isam2_per_type_thresholds and noise is not None:
        th = gtsam.ISAM2ThresholdMap()
        a = cfg.isam2_relinearize_threshold
        th.insert(("x", np.r_[np.full(3, a), np.full(3, cfg.isam2_position_threshold_m)]))
        th.insert(("v", np.full(3, cfg.isam2_velocity_threshold_mps)))
        fb = cfg.isam2_bias_threshold_sigmas
        # in sigmas of the whole bias (turn-on and in-run), the graph's bias model
        th.insert(("b", np.r_[np.full(3, fb * max(noise.accel_bias_total_sigma, 1e-6)),
                              np.full(3, fb * max(noise.gyro_bias_total_sigma, 1e-9))]))
        th.insert(("l", np.full(3, cfg.isam2_landmark_threshold_m)))
        from .aircraft_factors import ISAM2_THRESHOLDS
        for sym, (dim, value) in ISAM2_THRESHOLDS.items():  # baro offset, wind
            th.insert((sym, np.full(dim, value)))
        if cfg.estimate_imu_scale_misalignment:
            # the slow bias c and the scale/misalignment vector k (imu_calibration) only enter
            # linear factors: relinearising them never changes anything (and k is in every
            # keyframe's factors)
            th.insert(("c", np.full(6, 1e12)))
            th.insert(("k", np.full(18, 1e12)))
        p.setRelinearizeThreshold(th)
    else:
        p.setRelinearizeThreshold(cfg.isam2_relinearize_threshold)
    p.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(cfg.isam2_wildfire_threshold))
    p.enablePartialRelinearizationCheck = True
    p.relinearizeSkip = cfg.isam2_relinearize_skip
    p.setFactorization(factorization)
    return p


class _Solver:
    """iSAM2 or IncrementalFixedLagSmoother/BatchFixedLagSmoother behind one small interface."""

    def __init__(self, kind: str, cfg, factorization: str, noise=None):
        self.kind, self.cfg, self.factorization = kind, cfg, factorization
        if kind == "isam2":
            self.s = gtsam.ISAM2(_isam_params(cfg, factorization, noise))
        elif cfg.fixed_lag_kind == "incremental":
            self.s = gtsam.IncrementalFixedLagSmoother(cfg.fixed_lag_s,
                                                       _isam_params(cfg, factorization, noise))
        else:
            lm = gtsam.LevenbergMarquardtParams()
            lm.setLinearSolverType("MULTIFRONTAL_QR" if factorization == "QR" else "MULTIFRONTAL_CHOLESKY")
            self.s = gtsam.BatchFixedLagSmoother(cfg.fixed_lag_s, lm)

    def update(self, graph, values, stamps):
        if self.kind == "isam2":
            self.s.update(graph, values)
        else:
            self.s.update(graph, values, stamps)

    def estimate(self) -> gtsam.Values:
        return self.s.calculateEstimate()

    def state(self, k: int):
        s = self.s
        if self.kind == "isam2":
            return (s.calculateEstimatePose3(X(k)), s.calculateEstimateVector(V(k)),
                    s.calculateEstimateConstantBias(B(k)))
        return (s.calculateEstimatePose3(X(k)), s.calculateEstimateVector(V(k)),
                s.calculateEstimateConstantBias(B(k)))

    def marginal(self, kind: str, k: int) -> np.ndarray:
        return self.s.marginalCovariance(X(k) if kind == "x" else V(k))

    def cov(self, k: int):
        s = self.s
        cx = s.marginalCovariance(X(k))
        cv = s.marginalCovariance(V(k))
        cb = s.marginalCovariance(B(k))
        c = np.zeros((9, 9))
        c[:6, :6], c[6:, 6:] = cx, cv
        return c, cb


#: symbols of the IMU calibration's variables (imu_calibration: slow bias c, chained kappa k)
_CALIBRATION_CHRS = (ord("c"), ord("k"))


def _calibration_stamps(g: gtsam.NonlinearFactorGraph, t: float) -> dict[int, float]:
    """Fixed-lag time stamps of the calibration variables the keyframe's factors ``g`` reach:
    a variable is stamped again whenever a new factor uses it (the scale/misalignment vector of
    a 10 s segment by each keyframe of it), so the smoother marginalises it only once the lag
    has passed its last use, as it does a keyframe's state."""
    return {int(key): t for key in g.keyVector() if gtsam.Symbol(key).chr() in _CALIBRATION_CHRS}


class IncrementalEstimator:
    def __init__(self, name: str):
        self.name = name

    def run(self, log: FlightLog, config: SlamnavConfig, progress: Progress | None = None) -> RunResult:
        progress = progress or Progress()
        log = log.without_truth()
        cfg = config.graph
        kind = "isam2" if self.name == "isam2" else "fixed-lag"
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
        K = prob.n
        kf_t = prob.kf_t
        t_build = time.perf_counter() - wall0
        fac = cfg.incremental_factorization
        noise = log.meta.imu_noise
        solver = _Solver(kind, cfg, fac, noise)
        next_cov_t = -np.inf
        all_graph = gtsam.NonlinearFactorGraph()
        lat = np.empty(K)
        cR, cp, cv = np.empty((K, 3, 3)), np.empty((K, 3)), np.empty((K, 3))
        cbg, cba = np.empty((K, 3)), np.empty((K, 3))
        ccov, ccb = np.empty((K, 9, 9)), np.empty((K, 6, 6))
        lR, lp, lv, lbg, lba = cR.copy(), cp.copy(), cv.copy(), cbg.copy(), cba.copy()
        fallbacks, unobs, events = 0, [], list(prob.events)
        zero = bias_to_gtsam(np.zeros(3), np.zeros(3))
        prev = None
        lm_stamp: dict[int, float] = {}
        lm_dropped = lm_unfixed = 0
        arm = prob.lever_arm_b
        gate = OnlineGnssGate(prob.gnss_records, kf_t, arm, cfg.gnss_gate_prob,
                              cfg.gnss_gate_max_reject_s, cfg.gnss_gate_floor_m)
        with progress.task(f"graph: {self.name}", total=K, unit="kf") as task:
            for k in range(K):
                fix_used = gate.screen(k, prev, prob.pims[k - 1] if k else None,
                                       lambda kind, i: solver.marginal(kind, i))
                g = gtsam.NonlinearFactorGraph()
                for f in prob.factors[k]:
                    if gate.admits(f):
                        g.add(f)
                vals = gtsam.Values()
                if k == 0:
                    R, p, v, b = prob.init_R[0], prob.init_p[0], prob.init_v[0], zero
                else:
                    pose_, v_, b = prev
                    ns = prob.pims[k - 1].predict(gtsam.NavState(pose_.rotation(), pose_.translation(), v_), b)
                    R, p, v = ns.attitude().matrix(), ns.position(), ns.velocity()
                    j = prob.fix_at_kf[k]
                    if j >= 0 and fix_used:
                        p = prob.gnss.p_ant_n0[j] - R @ arm
                        if prob.gnss.has_vel[j] and cfg.use_gnss_velocity:
                            v = prob.gnss.v_ant_n0[j]
                vals.insert(X(k), gtsam.Pose3(gtsam.Rot3(R), p))
                vals.insert(V(k), np.asarray(v, float))
                vals.insert(B(k), b)
                stamps = {X(k): float(kf_t[k]), V(k): float(kf_t[k]), B(k): float(kf_t[k])}
                if prob.extra_values:  # variables of the estimated IMU scale/misalignment
                    vals.insert(prob.extra_values[k])
                    if kind == "fixed-lag":  # the keyframe's own (baro offset, wind) at its
                        # time; the calibration's shared ones at their last use
                        stamps.update({int(key): float(kf_t[k]) for key in prob.extra_values[k].keys()
                                       if gtsam.Symbol(key).chr() not in _CALIBRATION_CHRS})
                        stamps.update(_calibration_stamps(g, float(kf_t[k])))
                    else:
                        stamps.update({key: float(kf_t[k]) for key in prob.extra_values[k].keys()})
                if lmb is not None:
                    new_l, lf = lmb.process(k, R, p)
                    if kind == "fixed-lag":
                        n0 = len(lf)
                        lf = [f for f in lf if self._inside_window(f, lm_stamp, kf_t, k, cfg)]
                        lm_dropped += n0 - len(lf)  # a variable of it has left the window
                        new_l, lf, n_bad = self._fixable_landmarks(new_l, lf, lm_stamp)
                        lm_unfixed += n_bad
                    for key, pt in new_l.items():
                        vals.insert(key, pt)
                    for f in lf:
                        g.add(f)
                        for key in f.keys():
                            if gtsam.Symbol(key).chr() == ord("l"):
                                lm_stamp[key] = float(kf_t[k])
                                stamps[key] = float(kf_t[k])
                t0 = time.perf_counter()
                pose_ = None
                updated = False
                for attempt in range(2):
                    try:
                        if attempt == 0:
                            solver.update(g, vals, stamps)
                            updated = True
                        pose_, v_, b_ = solver.state(k)
                        if kf_t[k] >= next_cov_t - 1e-9 or k == K - 1:
                            c, cb = solver.cov(k)
                            next_cov_t = kf_t[k] + cfg.online_covariance_interval_s
                        else:
                            c, cb = np.full((9, 9), np.nan), np.full((6, 6), np.nan)
                        break
                    except RuntimeError as e:
                        if not bt.is_indeterminant(e) or attempt == 1:
                            if not bt.is_indeterminant(e):
                                raise
                            if pose_ is None:
                                raise
                            c, cb = np.full((9, 9), np.nan), np.full((6, 6), np.nan)
                            events.append((float(kf_t[k]), f"{self.name}: no covariance at keyframe {k}"))
                            next_cov_t = kf_t[k] + cfg.online_covariance_interval_s
                            break
                        var = key_in_message(str(e))
                        unobs.append(var or "?")
                        fallbacks += 1
                        fac = "QR" if fac == "CHOLESKY" else "CHOLESKY"
                        events.append((float(kf_t[k]), f"{self.name}: indeterminant near {var}; "
                                                       f"rebuilt with {fac}"))
                        log_.warning("%s indeterminant near %s; rebuilding with %s", self.name, var, fac)
                        solver = self._rebuild(kind, cfg, fac, solver, all_graph, k, kf_t, g, vals,
                                               stamps, noise, g_in_old=updated and kind != "isam2")
                if kind == "isam2":  # fixed-lag keeps no history: bounded memory
                    all_graph.push_back(g)
                prev = (pose_, v_, b_)
                lat[k] = time.perf_counter() - t0
                cR[k], cp[k], cv[k] = pose_.rotation().matrix(), pose_.translation(), v_
                cbg[k], cba[k] = b_.gyroscope(), b_.accelerometer()
                ccov[k], ccb[k] = c, cb
                if kind == "fixed-lag":
                    est = solver.estimate()
                    lo = int(np.searchsorted(kf_t, kf_t[k] - cfg.fixed_lag_s))
                    for kk in range(lo, k + 1):
                        if est.exists(X(kk)):
                            ps = est.atPose3(X(kk))
                            lR[kk], lp[kk] = ps.rotation().matrix(), ps.translation()
                            lv[kk] = est.atVector(V(kk))
                            bb = est.atConstantBias(B(kk))
                            lbg[kk], lba[kk] = bb.gyroscope(), bb.accelerometer()
                task.advance(1)
        t_loop = time.perf_counter() - wall0 - t_build
        idx = np.flatnonzero(np.isfinite(ccov).all(axis=(1, 2)) & np.isfinite(ccb).all(axis=(1, 2)))
        ccov, ccb = ccov[idx], ccb[idx]
        causal = KeyframeStates(t=kf_t, R=cR, p=cp, v=cv, bg=cbg, ba=cba, cov_idx=idx, cov_xv=ccov, cov_b=ccb)
        extra = {}
        values = {"factorization": fac, "unobservable": ", ".join(sorted(set(unobs)))}
        counters = dict(prob.counters, solver_fallbacks=fallbacks, gnss_outliers=gate.outliers,
                        gnss_outliers_readmitted=gate.forced)
        if lmb is not None:
            counters.update(lmb.counters, landmark_factors_dropped_outside_window=lm_dropped)
            if kind == "fixed-lag":
                counters["landmarks_dropped_unconstrained_in_window"] = lm_unfixed
        lmap = None
        if kind == "isam2":
            # forced relinearisation steps with a full back-substitution first: the in-loop
            # wildfire threshold leaves the deltas of old, untouched states stale
            up = gtsam.ISAM2UpdateParams()
            up.force_relinearize = True
            up.forceFullSolve = True
            for _ in range(cfg.isam2_final_relinearizations):
                solver.s.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), up)
            res = solver.s.calculateBestEstimate()
            t_final = time.perf_counter() - wall0 - t_build - t_loop
            values["time_final_relinearizations_s"] = t_final
            rep = bt.SolveReport()
            # the marginals the outputs read, in one pass over one elimination of the graph at
            # ``res`` (module covariance; iSAM2's own tree answers one query at a time, and a
            # joint query passes the landmark clique at the root: 0.8 s each on survey_grid)
            with_lm = lmb is not None and lmb.counters["landmarks"] > 0
            cov_idx = bt.covariance_indices(kf_t, cfg.landmark_covariance_interval_s if with_lm
                                            else cfg.covariance_interval_s)
            marg = bt.marginals(all_graph, res, cfg.factorization, rep, bt.covariance_groups(
                cov_idx, lmb.landmark_keys(res) if lmb is not None else []))
            sm = bt.extract_states(res, kf_t, marg, cov_idx if marg is not None else None, rep,
                                   all_graph, joint=True)
            values["time_smoothed_marginals_s"] = time.perf_counter() - wall0 - t_build - t_loop - t_final
            extra["smoothed"] = to_trajectory(prob.frame, sm, prob.seg, log.imu, label="isam2-smoothed")
            if lmb is not None:
                lmap = lmb.landmark_map(res, marg, prob.frame)
            series = gnss_series(prob.gnss_records, sm, kf_t, arm, cfg, gate.admits)
            main = to_trajectory(prob.frame, causal, prob.seg, log.imu, label="isam2", causal=True)
            values["smoothed_covariances"] = "marginals" if marg is not None else "none"
            unobs += rep.unobservable
            values["unobservable"] = ", ".join(sorted(set(unobs)))
            counters["solver_fallbacks"] += rep.fallbacks
            events += [(float(kf_t[-1]), e) for e in rep.events]
        else:
            lagged = KeyframeStates(t=kf_t, R=lR, p=lp, v=lv, bg=lbg, ba=lba)
            main = to_trajectory(prob.frame, lagged, prob.seg, log.imu, label="fixed-lag")
            extra["causal"] = to_trajectory(prob.frame, causal, prob.seg, log.imu, label="fixed-lag-causal",
                                            causal=True)
            series = gnss_series(prob.gnss_records, lagged, kf_t, arm, cfg, gate.admits)
            values["fixed_lag_s"] = cfg.fixed_lag_s
            values["fixed_lag_kind"] = cfg.fixed_lag_kind
        values["time_build_s"] = t_build
        values["time_online_loop_s"] = t_loop
        values["time_total_s"] = time.perf_counter() - wall0
        values["latency_median_s"] = float(np.median(lat))
        values["latency_p95_s"] = float(np.percentile(lat, 95))
        values["latency_max_s"] = float(lat.max())
        series.update(gate_series(gate))
        counters["gnss_downweighted"] = downweighted(series)
        from ..estimator import TimeSeries
        # first: the recording's diagnostics view shows the first few series of a run
        series = {"update_latency": TimeSeries(t=kf_t, values=lat, columns=("s",), unit="s"), **series}
        if kind == "isam2":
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
    def _fixable_landmarks(new_l, lf, lm_stamp):
        """fixed-lag: a new landmark whose sightings inside the window cannot fix its 3-D
        position (no range-bearing factor and fewer than two pixel factors: the older sightings
        of a triangulated landmark may already have left the window) is not added; its later
        factors are dropped too (stamped as left). Returns (new values, factors, count)."""
        score: dict[int, int] = {}
        for f in lf:
            w = 2 if isinstance(f, gtsam.BearingRangeFactor3D) else 1
            for key in f.keys():
                if key in new_l:
                    score[key] = score.get(key, 0) + w
        bad = {key for key in new_l if score.get(key, 0) < 2}
        if not bad:
            return new_l, lf, 0
        for key in bad:
            lm_stamp[key] = -np.inf
        lf = [f for f in lf if not any(key in bad for key in f.keys())]
        return {key: v for key, v in new_l.items() if key not in bad}, lf, len(bad)

    @staticmethod
    def _inside_window(f, lm_stamp, kf_t, k, cfg) -> bool:
        horizon = kf_t[k] - 0.9 * cfg.fixed_lag_s
        for key in f.keys():
            sym = gtsam.Symbol(key)
            if sym.chr() == ord("l"):
                if key in lm_stamp and lm_stamp[key] < horizon:
                    return False
            elif kf_t[sym.index()] < horizon:
                return False
        return True

    @staticmethod
    def _rebuild(kind, cfg, fac, old, all_graph, k, kf_t, g, vals, stamps, noise, g_in_old=False):
        """A fresh solver with the other factorization, fed the factors so far at the current
        estimate plus the new keyframe."""
        try:
            est = old.estimate()
        except RuntimeError:
            est = gtsam.Values()
        new = _Solver(kind, cfg, fac, noise)
        full = gtsam.NonlinearFactorGraph()
        # isam2: every factor so far; fixed-lag: the factors of the current window
        full.push_back(all_graph if kind == "isam2" else old.s.getFactors())
        if not g_in_old:
            full.push_back(g)
        v = gtsam.Values()
        for key in est.keys():
            if not vals.exists(key):
                v.insert(key, est.atPose3(key) if gtsam.Symbol(key).chr() == ord("x") else
                         est.atPoint3(key) if gtsam.Symbol(key).chr() in (ord("v"), ord("l")) else
                         est.atConstantBias(key))
        v.insert(vals)
        if kind == "isam2":
            new.update(full, v, {})
        else:
            st = {key: float(kf_t[gtsam.Symbol(key).index()]) for key in v.keys()
                  if gtsam.Symbol(key).chr() != ord("l")}
            st.update(stamps)
            # fixed-lag: only the factors whose variables are still in the estimate
            sub = gtsam.NonlinearFactorGraph()
            for i in range(full.size()):
                f = full.at(i)
                if f is not None and all(v.exists(kk) for kk in f.keys()):
                    sub.add(f)
            new.update(sub, v, st)
        return new
