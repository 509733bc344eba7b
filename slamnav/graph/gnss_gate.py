"""Online GNSS outlier gate of the incremental solvers (``isam2``, ``fixed-lag``).

Before a keyframe's GNSS factors enter the graph, the antenna position predicted by the
keyframe's preintegration from the previous keyframe's estimate is compared with the fix:

    d^2 = r^T (S_pred + C_fix)^-1 r,   r = z_ant - (p_k + R_k l_b)

``S_pred`` comes from the previous keyframe's marginals (pose 6x6 in gtsam's tangent
``[dtheta_b, dp_b]``, velocity 3x3; their cross-covariance is not queried, so each group's term
is doubled: ``Var(a + b) <= 2 Var(a) + 2 Var(b)``, a conservative bound) and the
preintegration's own noise. A fix with ``d^2`` above the chi-square quantile
``gnss_gate_prob`` (3 dof) is an outlier (``S_pred`` gets a model-mismatch allowance of
``gnss_gate_floor_m`` per axis first): neither its position nor its velocity factor is added.
After ``gnss_gate_max_reject_s`` without an accepted fix the next fix is admitted whatever its
residual (the robust kernel still applies), so a persistent offset cannot lock the estimator out.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from ..chi2 import chi2_ppf
from ..frames import skew


def predicted_antenna(pose: gtsam.Pose3, v_n0: np.ndarray, pim, bias, lever_arm_b: np.ndarray
                      ) -> np.ndarray:
    """Antenna position (n0) at the end of ``pim`` predicted from ``pose``, ``v_n0``."""
    ns = pim.predict(gtsam.NavState(pose.rotation(), pose.translation(), np.asarray(v_n0, float)), bias)
    return ns.position() + ns.attitude().matrix() @ lever_arm_b


def antenna_jacobians(pose: gtsam.Pose3, pim, lever_arm_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(predicted antenna)/d(pose tangent [dtheta_b, dp_b]) (3x6) and /d(v_n0) (3x3), first
    order (the Coriolis terms over one keyframe interval are neglected):
    ``p_k = p + v dt + g dt^2/2 + R dP``, ``R_k = R dR``, antenna ``p_k + R_k l``."""
    R = pose.rotation().matrix()
    dR = pim.deltaRij().matrix()
    J_x = np.hstack([-R @ skew(pim.deltaPij() + dR @ lever_arm_b), R])
    return J_x, pim.deltaTij() * np.eye(3)


def predicted_cov(pose: gtsam.Pose3, pim, lever_arm_b: np.ndarray, cov_x: np.ndarray,
                  cov_v: np.ndarray) -> np.ndarray:
    """Covariance (n0, m^2) of :func:`predicted_antenna` (see the module doc)."""
    J_x, J_v = antenna_jacobians(pose, pim, lever_arm_b)
    R_k = pose.rotation().matrix() @ pim.deltaRij().matrix()
    R = pose.rotation().matrix()
    Q = pim.preintMeasCov()  # [dtheta, dp, dv, ...] in the body frame of the interval start
    J_q = np.hstack([-R_k @ skew(lever_arm_b), R])  # rotation noise (body k ~ body i), position
    return 2.0 * J_x @ cov_x @ J_x.T + 2.0 * J_v @ cov_v @ J_v.T + J_q @ Q[:6, :6] @ J_q.T


def gate_d2(prob: float) -> float:
    """The squared-distance threshold of a 3-D position at chi-square probability ``prob``
    (0: no gate)."""
    return float(chi2_ppf(prob, 3)) if prob > 0.0 else np.inf


@dataclass(frozen=True)
class GateDecision:
    accept: bool
    d2: float  #: squared Mahalanobis distance of the fix against the prediction
    forced: bool = False  #: admitted only because no fix was accepted for too long


class GnssGate:
    """The gate's state over one run: the threshold and the time of the last accepted fix."""

    def __init__(self, prob: float, max_reject_s: float, t0: float):
        self.enabled = prob > 0.0
        self.d2_max = gate_d2(prob)
        self.max_reject_s = max_reject_s
        self.t_accepted = t0  #: the first keyframe's fix anchors the graph (not gated)

    def decide(self, t: float, residual: np.ndarray, S: np.ndarray) -> GateDecision:
        r = np.asarray(residual, float)
        d2 = float(r @ np.linalg.solve(S, r))
        ok = not (d2 > self.d2_max)  # NaN (no prediction) never rejects
        forced = not ok and t - self.t_accepted > self.max_reject_s
        if ok or forced:
            self.t_accepted = t
        return GateDecision(accept=ok or forced, d2=d2, forced=forced)


class OnlineGnssGate:
    """The gate applied keyframe by keyframe inside an incremental solver: which GNSS factors of
    keyframe k enter the graph, with the counts and the per-fix series of the run."""

    def __init__(self, records, kf_t: np.ndarray, lever_arm_b: np.ndarray, prob: float,
                 max_reject_s: float, floor_m: float = 0.0):
        self.gate = GnssGate(prob, max_reject_s, float(kf_t[0]))
        self.floor_cov = floor_m ** 2 * np.eye(3)
        self.kf_t, self.arm = [float(t) for t in kf_t], np.asarray(lever_arm_b, float)
        self.by_k: dict[int, list] = {}
        for r in records:
            self.by_k.setdefault(r.k, []).append(r)
        self.dropped: set[int] = set()  #: id() of the factors left out
        self.outliers = self.forced = 0
        self.t: list[float] = []
        self.d2: list[float] = []
        self.rejected: list[float] = []

    def add(self, k: int, t: float, records) -> None:
        """Keyframe ``k`` (the next one) at time ``t`` with its GNSS factor records: the gate
        fed as the keyframes arrive (a live run)."""
        if k == len(self.kf_t):
            self.kf_t.append(float(t))
        if records:
            self.by_k[k] = list(records)

    def forget(self) -> None:
        """Drop the decisions made so far (a live run asks only about the newest keyframe's
        factors; the ids of freed factors may be reused): bounded memory."""
        self.by_k.clear()
        self.dropped.clear()

    def screen(self, k: int, prev, pim, marginal) -> bool:
        """Decide on keyframe k's fix from the previous state ``prev = (pose, v, bias)`` and
        ``marginal(key_kind, k-1)`` (a callable returning a covariance); True when its factors
        are added (or it has none)."""
        recs = self.by_k.get(k, [])
        pos = [r for r in recs if r.kind == "pos"]
        if k == 0 or not pos or not self.gate.enabled:
            return True
        pose, v, b = prev
        try:
            S = predicted_cov(pose, pim, self.arm, marginal("x", k - 1), marginal("v", k - 1))
        except RuntimeError:  # no marginal (indeterminant): nothing to gate against
            S = np.full((3, 3), np.nan)
        r = pos[0].z_n0 - predicted_antenna(pose, v, pim, b, self.arm)
        dec = self.gate.decide(float(self.kf_t[k]), r, S + pos[0].cov_n0 + self.floor_cov) if np.isfinite(S).all() \
            else GateDecision(True, float("nan"))
        self.t.append(float(self.kf_t[k]))
        self.d2.append(dec.d2)
        self.rejected.append(0.0 if dec.accept else 1.0)
        self.forced += dec.forced
        if not dec.accept:
            self.outliers += 1
            self.dropped.update(id(r.factor) for r in recs)
        return dec.accept

    def admits(self, factor) -> bool:
        return id(factor) not in self.dropped
