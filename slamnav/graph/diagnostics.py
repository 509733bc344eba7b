"""Residual diagnostics of a solved graph: whitened GNSS residuals and robust-kernel weights."""

from __future__ import annotations

import numpy as np

from ..estimator import TimeSeries
from ..config.graph import GraphConfig
from .factors import kernel_weight, mahalanobis
from .output import KeyframeStates


def _residuals(rec, states: KeyframeStates, lever_arm_b: np.ndarray, kind: str):
    """(predicted - measured, the factors' covariances, keyframe indices) of GNSS records."""
    k = np.array([r.k for r in rec])
    z = np.array([r.z_n0 for r in rec])
    C = np.array([r.cov_n0 for r in rec])
    if kind == "pos":
        pred = states.p[k] + np.einsum("nij,j->ni", states.R[k], lever_arm_b)
    else:
        pred = states.v[k]
    return pred - z, C, k


def gnss_series(records, states: KeyframeStates, kf_t: np.ndarray, lever_arm_b: np.ndarray,
                cfg: GraphConfig, admitted=None) -> dict[str, TimeSeries]:
    """Whitened residual and kernel weight of every GNSS factor at the final states; a factor
    ``admitted(factor)`` says was left out (the online gate) has weight 0."""
    out: dict[str, TimeSeries] = {}
    for kind in ("pos", "vel"):
        rec = [r for r in records if r.kind == kind]
        if not rec:
            continue
        r, C, k = _residuals(rec, states, lever_arm_b, kind)
        d = mahalanobis(r, C)
        t = kf_t[k]
        out[f"gnss_{kind}_whitened_residual"] = TimeSeries(t=t, values=d, columns=("d",), unit="sigma")
        w = kernel_weight(cfg.gnss_robust, cfg.gnss_robust_k, d)
        if admitted is not None:
            w = np.where([admitted(r.factor) for r in rec], w, 0.0)
        name = "gnss_kernel_weight" if kind == "pos" else "gnss_vel_kernel_weight"
        out[name] = TimeSeries(t=t, values=w, columns=("w",), unit="")
    return out


def gate_series(gate) -> dict[str, TimeSeries]:
    """The online gate's decision per GNSS fix: squared distance and 1 = rejected outlier."""
    if not gate.t:
        return {}
    t = np.array(gate.t)
    return {"gnss_gate_d2": TimeSeries(t=t, values=np.array(gate.d2), columns=("d2",), unit="sigma^2"),
            "gnss_outlier_rejected": TimeSeries(t=t, values=np.array(gate.rejected),
                                                columns=("rejected",), unit="")}


def downweighted(series: dict[str, TimeSeries]) -> int:
    """GNSS position factors in the graph that the robust kernel down-weights at the solution
    (weight in (0, 1); 0 = left out as an outlier)."""
    w = series.get("gnss_kernel_weight")
    return 0 if w is None else int(np.sum((w.values > 0.0) & (w.values < 1.0)))


def outlier_series(prob, outliers: set[int]) -> dict[str, TimeSeries]:
    """Batch: 1 at the GNSS fixes taken out as outliers, 0 at the others."""
    ks = np.array([r.k for r in prob.gnss_records if r.kind == "pos"], int)
    if ks.size == 0:
        return {}
    rej = np.array([1.0 if k in outliers else 0.0 for k in ks])
    return {"gnss_outlier_rejected": TimeSeries(t=prob.kf_t[ks], values=rej, columns=("rejected",))}
