"""The incremental solvers as a stepper: fed one keyframe at a time, in time order.

:class:`IncrementalStepper` holds what ``isam2`` / ``fixed-lag`` carry from one keyframe to the
next (the solver, the online GNSS gate, the last estimate, the fixed-lag landmark stamps, the
factors so far for a rebuild, the counters) and :meth:`IncrementalStepper.step` adds one
keyframe (:class:`KeyframeInput`: its factors, the preintegration from the previous keyframe,
its GNSS fix) in named steps:

1. :meth:`~IncrementalStepper._screen`: the online GNSS gate (:mod:`.gnss_gate`);
2. :meth:`~IncrementalStepper._initial`: the new state's initial value, predicted from the
   previous estimate (position/velocity reset to an admitted fix);
3. :meth:`~IncrementalStepper._landmarks`: the landmark factors and new landmarks of the
   keyframe (fixed-lag: only those its window can still fix);
4. :meth:`~IncrementalStepper._solve`: the solver update and the causal estimate, with the
   rebuild on gtsam's IndeterminantLinearSystem (other factorization, ``solver_fallbacks``);
5. with landmarks and ``landmark_online_cholesky_after_s``: once, the QR start-up's solver
   rebuilt with CHOLESKY (:meth:`~IncrementalStepper._switch_to_cholesky`).

It returns the causal estimate (:class:`KeyframeEstimate`). The offline run
(:class:`slamnav.graph.incremental.IncrementalEstimator`) drives it over a whole
:class:`~slamnav.graph.problem.GraphProblem`; the live run (:mod:`slamnav.live.graph_live`)
over keyframes built from the stream (:mod:`.live_problem`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field

import gtsam
import numpy as np

from . import batch as bt
from .gnss_gate import OnlineGnssGate
from .imu import bias_to_gtsam
from .keys import B, V, X, key_in_message
from .solver import Solver

log_ = logging.getLogger(__name__)

#: symbols of the IMU calibration's variables shared across keyframes (imu_calibration: the
#: chained scale/misalignment vector kappa; the slow bias is differenced out, not a variable)
CALIBRATION_CHRS = (ord("k"),)
#: keyframes still relinearised when a live run skips relinearisation (the older ones are
#: held at their linearisation point: their cliques reach the root, the expensive part)
RECENT_KEYFRAMES = 10
_NAN9, _NAN6 = np.full((9, 9), np.nan), np.full((6, 6), np.nan)


@dataclass(frozen=True, eq=False)
class KeyframeInput:
    """What keyframe ``k`` brings: its time, factors (the IMU factor from k-1, its GNSS
    factors, priors), the preintegration from k-1 (None at k = 0), the start state (k = 0),
    the fix's antenna position / velocity in n0 (None: no fix / no velocity) and its GNSS
    factor records (for the gate) and extra initial values (calibration, air data)."""

    k: int
    t: float
    factors: list
    pim: object = None
    start: tuple | None = None  #: (R_n0b, p_n0, v_n0) at k = 0
    fix_p_ant_n0: np.ndarray | None = None
    fix_v_ant_n0: np.ndarray | None = None
    records: tuple = ()
    extra_values: gtsam.Values | None = None


@dataclass(frozen=True, eq=False)
class KeyframeEstimate:
    """The causal estimate of keyframe ``k`` right after its own update; ``cov_xv`` (9x9,
    gtsam [dtheta_b, dp_b, dv_n0], block-diagonal) and ``cov_b`` (6x6) are NaN between
    covariance epochs; ``latency_s``: the wall time of the update."""

    k: int
    t: float
    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    bg: np.ndarray
    ba: np.ndarray
    cov_xv: np.ndarray
    cov_b: np.ndarray
    latency_s: float


@dataclass
class StepBook:
    """The stepper's counts and notes over the run."""

    fallbacks: int = 0
    unobservable: list = field(default_factory=list)
    events: list = field(default_factory=list)
    lm_dropped: int = 0
    lm_unfixed: int = 0


class IncrementalStepper:
    def __init__(self, name: str, cfg, noise, lever_arm_b, t0: float, landmarks=None,
                 keep_graph: bool = True):
        """``keep_graph=False`` (a live run): no factor history is kept (an iSAM2 rebuild then
        has only the solver's own factors)."""
        self.name, self.cfg, self.noise = name, cfg, noise
        self.kind = "isam2" if name == "isam2" else "fixed-lag"
        self.fac = cfg.incremental_factorization
        self.solver = Solver(self.kind, cfg, self.fac, noise)
        self.arm = np.asarray(lever_arm_b, float)
        self.gate = OnlineGnssGate([], np.array([t0]), self.arm, cfg.gnss_gate_prob,
                                   cfg.gnss_gate_max_reject_s, cfg.gnss_gate_floor_m)
        self.lmb = landmarks
        #: isam2: every factor so far (the rebuild, the final smoothing); fixed-lag keeps none
        self.keep_graph = keep_graph  #: False (live): nothing kept for the end of the run
        self.all_graph = gtsam.NonlinearFactorGraph() if keep_graph and self.kind == "isam2" else None
        self.kf_t: list[float] = []
        self.book = StepBook()
        self.prev = None  #: (Pose3, v, bias) of the last keyframe
        self._next_cov_t = -np.inf
        self._lm_stamp: dict[int, float] = {}
        #: a live run falling behind: iSAM2 updates that relinearise only the newest
        #: RECENT_KEYFRAMES keyframes (counted)
        self.skip_relinearization = False
        self.relinearizations_skipped = 0
        self._old_keys = gtsam.KeyList() if not keep_graph and self.kind == "isam2" else None
        online_lm = landmarks is not None
        #: with landmarks (isam2, fixed-lag): the flight time of the one QR -> CHOLESKY
        #: rebuild (None: none)
        self._cholesky_at = (float(t0) + cfg.landmark_online_cholesky_after_s
                             if online_lm and cfg.landmark_online_cholesky_after_s is not None
                             else None)

    def _switch_to_cholesky(self, t: float) -> None:
        """The one QR -> CHOLESKY rebuild of an online run with landmarks, once the start-up
        yaw is observed (``landmark_online_cholesky_after_s``)."""
        self._cholesky_at = None
        if self.fac != "QR":
            return
        self.fac = "CHOLESKY"
        self.book.events.append((t, f"{self.name}: QR start-up done; rebuilt with CHOLESKY"))
        est = self.solver.estimate() if self.kind == "fixed-lag" else None
        # fixed-lag: the window's landmarks keep their last-sighting stamps
        stamps = {} if est is None else {k: t for k, t in self._lm_stamp.items() if est.exists(k)}
        self.solver = self._rebuild(gtsam.NonlinearFactorGraph(), gtsam.Values(), stamps, True)

    def step(self, kf: KeyframeInput, last: bool = False) -> KeyframeEstimate:
        """Add keyframe ``kf`` (``last``: the run's last keyframe, given a covariance)."""
        self.kf_t.append(float(kf.t))
        if kf.k > 0:
            self.gate.add(kf.k, float(kf.t), kf.records)
        fix_used = self.gate.screen(kf.k, self.prev, kf.pim, self.solver.marginal)
        g = gtsam.NonlinearFactorGraph()
        for f in kf.factors:
            if self.gate.admits(f):
                g.add(f)
        vals, stamps, R, p = self._initial(kf, fix_used)
        t_lm = time.perf_counter()
        if self.lmb is not None:
            self._landmarks(kf, g, vals, stamps, R, p)
        t_lm = time.perf_counter() - t_lm
        est = self._solve(kf, g, vals, stamps, last)
        if self._cholesky_at is not None and kf.t >= self._cholesky_at:
            t_sw = time.perf_counter()
            self._switch_to_cholesky(float(kf.t))
            t_lm += time.perf_counter() - t_sw
        if self.lmb is not None:  # the landmark factors and the one QR -> CHOLESKY rebuild
            # are part of the keyframe's update
            est = dataclasses.replace(est, latency_s=est.latency_s + t_lm)
        if not self.keep_graph:
            self.gate.forget()
        return est

    # ---- 2. the initial value
    def _initial(self, kf: KeyframeInput, fix_used: bool):
        k, t = kf.k, float(kf.t)
        if k == 0:
            (R, p, v), b = kf.start, bias_to_gtsam(np.zeros(3), np.zeros(3))
        else:
            pose_, v_, b = self.prev
            ns = kf.pim.predict(gtsam.NavState(pose_.rotation(), pose_.translation(), v_), b)
            R, p, v = ns.attitude().matrix(), ns.position(), ns.velocity()
            if kf.fix_p_ant_n0 is not None and fix_used:
                p = kf.fix_p_ant_n0 - R @ self.arm
                if kf.fix_v_ant_n0 is not None:
                    v = kf.fix_v_ant_n0
        vals = gtsam.Values()
        vals.insert(X(k), gtsam.Pose3(gtsam.Rot3(R), p))
        vals.insert(V(k), np.asarray(v, float))
        vals.insert(B(k), b)
        stamps = {X(k): t, V(k): t, B(k): t}
        ev = kf.extra_values
        if ev is not None:  # variables of the estimated IMU scale/misalignment, air data
            vals.insert(ev)
            if self.kind == "fixed-lag":  # the keyframe's own (baro offset, wind) at its
                # time; the calibration's shared ones at their last use
                stamps.update({int(key): t for key in ev.keys()
                               if gtsam.Symbol(key).chr() not in CALIBRATION_CHRS})
                stamps.update(calibration_stamps(kf.factors, t, self.gate.admits))
            else:
                stamps.update({key: t for key in ev.keys()})
        return vals, stamps, R, p

    # ---- 3. landmarks
    def _landmarks(self, kf: KeyframeInput, g, vals, stamps, R, p) -> None:
        t = float(kf.t)
        new_l, lf = self.lmb.process(kf.k, R, p)
        if self.kind == "fixed-lag":
            n0 = len(lf)
            lf = [f for f in lf if self._inside_window(f, kf.k)]
            self.book.lm_dropped += n0 - len(lf)  # a variable of it has left the window
            new_l, lf, n_bad = fixable_landmarks(new_l, lf, self._lm_stamp)
            self.book.lm_unfixed += n_bad
        for key, pt in new_l.items():
            vals.insert(key, pt)
        for f in lf:
            g.add(f)
            for key in f.keys():
                if gtsam.Symbol(key).chr() == ord("l"):
                    self._lm_stamp[key] = t
                    stamps[key] = t

    def _inside_window(self, f, k: int) -> bool:
        return inside_window(f, self._lm_stamp, self.kf_t, k, self.cfg)

    # ---- 4. the update
    def _solve(self, kf: KeyframeInput, g, vals, stamps, last: bool) -> KeyframeEstimate:
        k, t = kf.k, float(kf.t)
        t0 = time.perf_counter()
        pose_ = None
        updated = False
        for attempt in range(2):
            try:
                if attempt == 0:
                    self.solver.update(g, vals, stamps, self._no_relin())
                    updated = True
                pose_, v_, b_ = self.solver.state(k)
                c, cb = self._covariance(k, t, last)
                break
            except RuntimeError as e:
                if not bt.is_indeterminant(e) or attempt == 1:
                    if not bt.is_indeterminant(e) or pose_ is None:
                        raise
                    c, cb = _NAN9, _NAN6
                    self.book.events.append((t, f"{self.name}: no covariance at keyframe {k}"))
                    self._next_cov_t = t + self.cfg.online_covariance_interval_s
                    break
                self._fall_back(e, t, g, vals, stamps, updated)
        if self.all_graph is not None:  # fixed-lag keeps no history: bounded memory
            self.all_graph.push_back(g)
        self.prev = (pose_, v_, b_)
        if self._old_keys is not None and k >= RECENT_KEYFRAMES:
            j = k - RECENT_KEYFRAMES
            for key in (X(j), V(j), B(j)):
                self._old_keys.push_back(key)
        lat = time.perf_counter() - t0
        return KeyframeEstimate(k, t, pose_.rotation().matrix(), pose_.translation(), v_,
                                b_.gyroscope(), b_.accelerometer(), c, cb, lat)

    def _no_relin(self):
        """The keys held at their linearisation point in this update (None: relinearise as
        configured)."""
        if not self.skip_relinearization or self._old_keys is None or self._old_keys.empty():
            return None
        self.relinearizations_skipped += 1
        return self._old_keys

    def _covariance(self, k: int, t: float, last: bool):
        if t >= self._next_cov_t - 1e-9 or last:
            c, cb = self.solver.cov(k)
            self._next_cov_t = t + self.cfg.online_covariance_interval_s
            return c, cb
        return _NAN9, _NAN6

    def _fall_back(self, e: RuntimeError, t: float, g, vals, stamps, updated: bool) -> None:
        var = key_in_message(str(e))
        self.book.unobservable.append(var or "?")
        self.book.fallbacks += 1
        self.fac = "QR" if self.fac == "CHOLESKY" else "CHOLESKY"
        self.book.events.append((t, f"{self.name}: indeterminant near {var}; rebuilt with {self.fac}"))
        log_.warning("%s indeterminant near %s; rebuilding with %s", self.name, var, self.fac)
        self.solver = self._rebuild(g, vals, stamps, updated)

    def _rebuild(self, g, vals, stamps, updated: bool) -> Solver:
        """A fresh solver with the other factorization, fed the factors so far at the current
        estimate plus the new keyframe (``updated``: the failed update took them in)."""
        old = self.solver
        try:
            est = old.estimate()
        except RuntimeError:
            est = gtsam.Values()
        new = Solver(self.kind, self.cfg, self.fac, self.noise)
        full = gtsam.NonlinearFactorGraph()
        # isam2: every factor so far (kept, or the solver's own); fixed-lag: the current window
        if self.all_graph is not None:
            full.push_back(self.all_graph)
            g_in_old = False  # the keyframe's factors are kept after its update
        else:
            full.push_back(old.s.getFactors() if self.kind != "isam2" else old.s.getFactorsUnsafe())
            g_in_old = updated
        if not g_in_old:
            full.push_back(g)
        v = gtsam.Values()
        for key in est.keys():
            if not vals.exists(key):
                c = gtsam.Symbol(key).chr()
                v.insert(key, est.atPose3(key) if c == ord("x") else
                         est.atPoint3(key) if c in (ord("v"), ord("l")) else est.atConstantBias(key))
        v.insert(vals)
        if self.kind == "isam2":
            new.update(full, v, {})
            return new
        st = {key: self.kf_t[gtsam.Symbol(key).index()] for key in v.keys()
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

    # ---- fixed-lag: the window's lag-smoothed states
    def window_states(self, k: int):
        """(kk, R, p, v, bg, ba) of the keyframes of the current fixed-lag window up to ``k``."""
        est = self.solver.estimate()
        lo = int(np.searchsorted(self.kf_t, self.kf_t[k] - self.cfg.fixed_lag_s))
        for kk in range(lo, k + 1):
            if est.exists(X(kk)):
                ps = est.atPose3(X(kk))
                bb = est.atConstantBias(B(kk))
                yield (kk, ps.rotation().matrix(), ps.translation(), est.atVector(V(kk)),
                       bb.gyroscope(), bb.accelerometer())


def calibration_stamps(factors, t: float, admits) -> dict[int, float]:
    """Fixed-lag time stamps of the calibration variables the keyframe's (admitted) factors
    reach: a variable is stamped again whenever a new factor uses it (the scale/misalignment
    vector of a 10 s segment by each keyframe of it), so the smoother marginalises it only once
    the lag has passed its last use, as it does a keyframe's state."""
    return {int(key): t for f in factors if admits(f) for key in f.keys()
            if gtsam.Symbol(key).chr() in CALIBRATION_CHRS}


def inside_window(f, lm_stamp, kf_t, k: int, cfg) -> bool:
    """fixed-lag: no variable of landmark factor ``f`` has left (or is about to leave: 0.9
    of the lag) the window of keyframe ``k``."""
    horizon = kf_t[k] - 0.9 * cfg.fixed_lag_s
    for key in f.keys():
        sym = gtsam.Symbol(key)
        if sym.chr() == ord("l"):
            if key in lm_stamp and lm_stamp[key] < horizon:
                return False
        elif kf_t[sym.index()] < horizon:
            return False
    return True


def fixable_landmarks(new_l, lf, lm_stamp):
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
