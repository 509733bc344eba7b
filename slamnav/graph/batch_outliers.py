"""Batch GNSS outlier removal: after a first Levenberg-Marquardt solve (robust kernel on), the
GNSS fixes whose antenna residual at the solution fails the online gate's test (chi-square
``gnss_gate_prob``, 3 dof, against the fix's covariance plus ``gnss_gate_floor_m``; see
:mod:`.gnss_gate`) are taken out -- their position and velocity factors -- and the graph is
solved again from the first solution; every fix is tested again at the new solution (good fixes
pulled by a neighbouring spike come back), until the set no longer changes. The velocity factors
have their own test (:func:`velocity_outliers`): one that fails it goes out alone, its fix's
position factor stays. A kernel only
bounds a spike's pull (a 50 m spike claiming 1 cm still moved the Huber solution by 0.38 m on
the real walk log); removing it does not."""

from __future__ import annotations

import gtsam
import numpy as np

from .factors import mahalanobis
from .gnss_gate import gate_d2
from .keys import V, X


def outlier_fixes(records, values: gtsam.Values, lever_arm_b: np.ndarray, cfg) -> set[int]:
    """Keyframe indices whose GNSS position residual at ``values`` fails the gate's test."""
    rec = [r for r in records if r.kind == "pos"]
    if not rec or cfg.gnss_gate_prob <= 0.0:
        return set()
    poses = [values.atPose3(X(r.k)) for r in rec]
    pred = np.array([p.translation() + p.rotation().matrix() @ lever_arm_b for p in poses])
    for i, r in enumerate(rec):  # an estimated latency: the fix saw the antenna tau earlier
        if r.latency_key is not None:
            pred[i] -= float(values.atVector(r.latency_key)[0]) * values.atVector(V(r.k))
    C = np.array([r.cov_n0 for r in rec]) + cfg.gnss_gate_floor_m ** 2 * np.eye(3)
    d = mahalanobis(pred - np.array([r.z_n0 for r in rec]), C)
    return {r.k for r, dd in zip(rec, d) if dd ** 2 > gate_d2(cfg.gnss_gate_prob)}


def velocity_outliers(records, values: gtsam.Values, cfg) -> set[int]:
    """Keyframe indices whose GNSS velocity factor's residual at ``values`` fails its own gate:
    ``d^2 = r^T (C + floor^2 I)^-1 r`` above the chi-square quantile ``gnss_velocity_gate_prob``
    (3 dof), ``r`` the factor's unwhitened error (an estimated latency's term included), ``C`` the
    fix's velocity covariance."""
    rec = [r for r in records if r.kind == "vel"]
    if not rec or cfg.gnss_velocity_gate_prob <= 0.0:
        return set()
    res = np.array([r.factor.unwhitenedError(values) for r in rec])
    C = np.array([r.cov_n0 for r in rec]) + cfg.gnss_velocity_gate_floor_mps ** 2 * np.eye(3)
    d = mahalanobis(res, C)
    return {r.k for r, dd in zip(rec, d) if dd ** 2 > gate_d2(cfg.gnss_velocity_gate_prob)}


#: at most this share of the position fixes are taken for outliers. Beyond it the residuals say
#: that the fixes' sigmas (or the motion model) are wrong for much of the log -- heavy-tailed
#: errors, not isolated faults -- and removing them un-anchors the solution: on KITTI the first
#: pass flagged 44 of 470 fixes, each re-solve flagged more (76, 96, 111) and the fit fell from
#: 1.3 m to 20 m. Isolated spikes and short bursts are far rarer than this. The share is judged
#: on the final set of the passes.
MAX_OUTLIER_SHARE = 0.05


def too_many_outliers(found: set[int], records) -> str | None:
    """A one-line warning when the final outlier set ``found`` is more than
    :data:`MAX_OUTLIER_SHARE` of the position fixes of ``records`` (then no fix is removed: the
    first solution stays), else None. Intermediate passes may flag more (a spike-wrecked first
    solution without a kernel flags half the fixes; they come back at the next pass)."""
    n = sum(1 for r in records if r.kind == "pos")
    if n == 0 or len(found) <= MAX_OUTLIER_SHARE * n:
        return None
    return (f"GNSS outlier removal skipped: {len(found)} of {n} fixes fail the residual test "
            f"(more than {MAX_OUTLIER_SHARE:.0%}): their sigmas look too small for this log, so "
            "the robust kernel alone weights them; check the GNSS sigmas")


def without_fixes(factors_per_kf, records, ks: set[int], replace: dict | None = None,
                  vel_ks: frozenset[int] | set[int] = frozenset()) -> gtsam.NonlinearFactorGraph:
    """The graph of ``factors_per_kf`` without the GNSS factors of keyframes ``ks`` and the GNSS
    velocity factors of keyframes ``vel_ks`` (:func:`velocity_outliers`), each factor ``f`` with
    ``id(f)`` in ``replace`` replaced by its value (None: left out; the gated aircraft-sensor
    factors, :mod:`.aircraft_gate`)."""
    drop = {id(r.factor) for r in records if r.k in ks or (r.kind == "vel" and r.k in vel_ks)}
    replace = replace or {}
    graph = gtsam.NonlinearFactorGraph()
    for fs in factors_per_kf:
        for f in fs:
            if id(f) in drop:
                continue
            g = replace.get(id(f), f)
            if g is not None:
                graph.add(g)
    return graph
