"""The incremental solvers behind one small interface: iSAM2, or gtsam's incremental / batch
fixed-lag smoother (``graph.fixed_lag_kind``), with the iSAM2 parameters of the run."""

from __future__ import annotations

import gtsam
import numpy as np

from .isam2_recent import RecentRelinearization
from .keys import B, V, X


def isam_params(cfg, factorization: str, noise=None) -> gtsam.ISAM2Params:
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
            # the scale/misalignment vector k (imu_calibration) only enters linear factors:
            # relinearising it never changes anything (and it is in every keyframe's factors)
            th.insert(("k", np.full(18, 1e12)))
        p.setRelinearizeThreshold(th)
    else:
        p.setRelinearizeThreshold(cfg.isam2_relinearize_threshold)
    p.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(cfg.isam2_wildfire_threshold))
    p.enablePartialRelinearizationCheck = True
    p.relinearizeSkip = cfg.isam2_relinearize_skip
    p.setFactorization(factorization)
    return p


class Solver:
    """iSAM2 or IncrementalFixedLagSmoother/BatchFixedLagSmoother behind one small interface."""

    def __init__(self, kind: str, cfg, factorization: str, noise=None):
        self.kind, self.cfg, self.factorization = kind, cfg, factorization
        if kind == "isam2":
            self.s = gtsam.ISAM2(isam_params(cfg, factorization, noise))
            self.recent = RecentRelinearization(
                cfg.isam2_recent_relinearization_keyframes, cfg.isam2_relinearize_skip,
                cfg.isam2_recent_relinearization_heading_ratio * cfg.isam2_relinearize_threshold)
        elif cfg.fixed_lag_kind == "incremental":
            self.s = gtsam.IncrementalFixedLagSmoother(cfg.fixed_lag_s,
                                                       isam_params(cfg, factorization, noise))
        else:
            lm = gtsam.LevenbergMarquardtParams()
            lm.setLinearSolverType("MULTIFRONTAL_QR" if factorization == "QR" else "MULTIFRONTAL_CHOLESKY")
            self.s = gtsam.BatchFixedLagSmoother(cfg.fixed_lag_s, lm)
        self._window_marginals = None

    def update(self, graph, values, stamps, no_relin=None):
        """One update; ``no_relin`` (iSAM2: a KeyList) keys not to relinearise in it (a live
        run falling behind: nor the newest keyframes' full relinearisation then)."""
        self._window_marginals = None
        if self.kind != "isam2":
            self.s.update(graph, values, stamps)
            return
        self.recent.add(values)
        if no_relin is not None:
            up = gtsam.ISAM2UpdateParams()
            up.noRelinKeys = no_relin
            self.s.update(graph, values, up)
        else:
            self.s.update(graph, values)
        if self.recent.due() and no_relin is None:
            self.recent.update(self.s)

    def estimate(self) -> gtsam.Values:
        return self.s.calculateEstimate()

    def state(self, k: int):
        s = self.s
        return (s.calculateEstimatePose3(X(k)), s.calculateEstimateVector(V(k)),
                s.calculateEstimateConstantBias(B(k)))

    def _marginal_of(self, key: int) -> np.ndarray:
        if not isinstance(self.s, gtsam.BatchFixedLagSmoother):
            return self.s.marginalCovariance(key)
        # gtsam's Python BatchFixedLagSmoother has no marginalCovariance: the marginals of its
        # window (its factors, the marginalised past among them as linear factors, at its
        # estimate), built once per update
        if self._window_marginals is None:
            g, live = self.s.getFactors(), gtsam.NonlinearFactorGraph()
            for i in range(g.size()):
                if g.exists(i):
                    live.add(g.at(i))
            self._window_marginals = gtsam.Marginals(live, self.s.calculateEstimate())
        return self._window_marginals.marginalCovariance(key)

    def marginal(self, kind: str, k: int) -> np.ndarray:
        return self._marginal_of(X(k) if kind == "x" else V(k))

    def cov(self, k: int):
        cx = self._marginal_of(X(k))
        if self.kind == "isam2":  # the gate of the newest keyframes' full relinearisation
            self.recent.observe(self.s.calculateEstimatePose3(X(k)).rotation().matrix(), cx[:3, :3])
        cv = self._marginal_of(V(k))
        cb = self._marginal_of(B(k))
        c = np.zeros((9, 9))
        c[:6, :6], c[6:, 6:] = cx, cv
        return c, cb
