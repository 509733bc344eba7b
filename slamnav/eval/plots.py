"""PNG plots of evaluations (matplotlib, Agg backend: headless-safe).

- :func:`plot_error_panels`: one figure per estimator, errors versus time with ±3σ bounds (the
  estimator's own sigmas) for position N/E/D, velocity N/E/D and roll/pitch/yaw; GNSS outages
  shaded. The style of the paper's Fig. 1.
- :func:`plot_fig1`: the paper's Fig. 1 quantities for every estimator on one page: latitude
  error Δφ (as north metres) and north velocity error ΔV_x, with ±3σ.
- :func:`plot_nees`: NEES versus time with the per-epoch 95 % χ² interval.
- :func:`plot_outages`: per-outage maximum and end horizontal errors per estimator.
- :func:`plot_tracks`: top view (east/north) of the truth, each estimate and the landmarks.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from ..io.atomic import atomic_path
from ..units import MPS2_TO_MG, RAD_TO_DEG, RPS_TO_DPH
from .consistency import NeesSeries, chi2_interval
from .errors import NavErrors
from .outage import OutageResult

#: at most this many points per plotted line (decimated evenly)
MAX_POINTS = 2500
COLORS = {"ekf": "tab:blue", "ekf-rts": "tab:green", "batch": "tab:red", "isam2": "tab:purple",
          "fixed-lag": "tab:orange"}


def _plt():
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


def _dec(n: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / MAX_POINTS))))


def _color(name: str, k: int) -> str:
    return COLORS.get(name, f"C{k % 10}")


def _save(fig, path: Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    _plt().close(fig)
    return path


def _robust_limit(e: np.ndarray, bound: np.ndarray | None) -> float:
    """Symmetric y-limit that shows the errors and the usual bound width, not the huge initial
    uncertainty of the first seconds (which then runs off the chart). Missing values (a truth
    without attitude) are left out; 0.0 when nothing is left."""
    e = e[np.isfinite(e)]
    vals = [np.percentile(np.abs(e), 99.5)] if e.size else [0.0]
    if bound is not None and np.isfinite(bound).any():
        vals.append(np.nanpercentile(np.abs(bound), 90))
    v = float(np.nanmax(vals))
    return 1.25 * v if np.isfinite(v) else 0.0


def _shade(ax, outages) -> None:
    for t0, t1 in outages:
        ax.axvspan(t0, t1, color="0.85", zorder=0, lw=0)


def plot_error_panels(name: str, err: NavErrors, outages: list[tuple[float, float]],
                      path: Path, versus: str = "truth") -> Path:
    """Position, velocity, attitude error panels of one run (against ``versus``)."""
    plt = _plt()
    fig, axes = plt.subplots(3, 3, figsize=(13, 8.5), sharex=True)
    s = _dec(len(err))
    t = err.t[s]
    groups = [
        ("position error [m]", err.dp_n, err.pos_sigma_n, ("north", "east", "down"), 1.0),
        ("velocity error [m/s]", err.dv_n, err.vel_sigma_n, ("north", "east", "down"), 1.0),
        ("attitude error [deg]", err.deuler, err.att_sigma, ("roll", "pitch", "yaw"),
         RAD_TO_DEG),
    ]
    for r, (title, e, sig, labels, k) in enumerate(groups):
        for c in range(3):
            ax = axes[r, c]
            _shade(ax, outages)
            ax.plot(t, e[s, c] * k, color="tab:blue", lw=0.9, label="error")
            if sig is not None:
                ax.plot(t, 3 * sig[s, c] * k, color="tab:red", lw=0.7, ls="--", label="±3σ")
                ax.plot(t, -3 * sig[s, c] * k, color="tab:red", lw=0.7, ls="--")
            ax.set_title(f"{labels[c]} {title}", fontsize=9)
            ax.grid(alpha=0.3)
            lim = _robust_limit(e[:, c] * k, None if sig is None else 3 * sig[:, c] * k)
            if lim > 0:
                ax.set_ylim(-lim, lim)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.suptitle(f"{name}: errors versus {versus} (grey: GNSS outages)")
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.07, top=0.91, wspace=0.18, hspace=0.28)
    return _save(fig, path)


def plot_fig1(errors: Mapping[str, NavErrors], outages, path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for ax in axes:
        _shade(ax, outages)
    for k, (name, err) in enumerate(errors.items()):
        s = _dec(len(err))
        col = _color(name, k)
        axes[0].plot(err.t[s], err.dp_n[s, 0], color=col, lw=0.9, label=name)
        axes[1].plot(err.t[s], err.dv_n[s, 0], color=col, lw=0.9, label=name)
        if err.pos_sigma_n is not None:
            axes[0].fill_between(err.t[s], -3 * err.pos_sigma_n[s, 0], 3 * err.pos_sigma_n[s, 0],
                                 color=col, alpha=0.12, lw=0)
        if err.vel_sigma_n is not None:
            axes[1].fill_between(err.t[s], -3 * err.vel_sigma_n[s, 0], 3 * err.vel_sigma_n[s, 0],
                                 color=col, alpha=0.12, lw=0)
    axes[0].set_ylabel("Δφ: latitude error [m north]")
    axes[1].set_ylabel("ΔV_x: north velocity error [m/s]")
    axes[1].set_xlabel("flight time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("Latitude and north-velocity errors with ±3σ (shaded) — cf. the paper's Fig. 1")
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.92, hspace=0.12)
    return _save(fig, path)


def plot_nees(nees: Mapping[str, NeesSeries], path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 4.5))
    dof = 9
    for k, (name, ns) in enumerate(nees.items()):
        s = _dec(ns.t.size)
        ax.semilogy(ns.t[s], np.maximum(ns.nees[s], 1e-6), color=_color(name, k), lw=0.8,
                    label=f"{name} (mean {np.mean(ns.nees):.3g}; {ns.source})")
        dof = ns.dof
    lo, hi = chi2_interval(dof)
    ax.axhspan(lo, hi, color="tab:green", alpha=0.12, label=f"95 % χ²({dof}) per epoch")
    ax.axhline(dof, color="k", lw=0.6, ls=":")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"NEES ({dof} dof)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_outages(outages: Mapping[str, list[OutageResult]], path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 4.5))
    names = list(outages)
    n_out = max((len(v) for v in outages.values()), default=0)
    w = 0.8 / max(1, len(names))
    for k, name in enumerate(names):
        res = outages[name]
        x = np.arange(len(res)) + k * w
        ax.bar(x, [r.max_h_m for r in res], width=w, color=_color(name, k), alpha=0.85,
               label=f"{name} max")
        ax.scatter(x, [r.end_h_m for r in res], color="k", s=12, zorder=3,
                   label="end of outage" if k == 0 else None)
    labels = []
    first = next((v for v in outages.values() if v), [])
    for j in range(n_out):
        r = first[j] if j < len(first) else None
        labels.append(f"#{j}\n{r.t_start:.0f}–{r.t_end:.0f} s" if r else f"#{j}")
    ax.set_xticks(np.arange(n_out) + 0.4 - w / 2, labels, fontsize=8)
    ax.set_ylabel("horizontal error [m]")
    ax.set_title("GNSS outages: maximum (bars) and end (dots) horizontal error")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_tracks(truth_en: np.ndarray, tracks_en: Mapping[str, np.ndarray], path: Path, *,
                landmarks_true_en: np.ndarray | None = None,
                landmarks_est_en: Mapping[str, np.ndarray] | None = None,
                outage_segments_en: list[np.ndarray] | None = None) -> Path:
    """Top view; all inputs are (N, 2+) east/north metres about a common origin."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 8))
    for k, seg in enumerate(outage_segments_en or []):
        ax.plot(seg[:, 0], seg[:, 1], color="tab:orange", lw=6, alpha=0.5,
                label="GNSS outage" if k == 0 else None)
    s = _dec(truth_en.shape[0])
    ax.plot(truth_en[s, 0], truth_en[s, 1], color="k", lw=1.6, label="truth")
    for k, (name, p) in enumerate(tracks_en.items()):
        s = _dec(p.shape[0])
        ax.plot(p[s, 0], p[s, 1], color=_color(name, k), lw=0.9, label=name)
    if landmarks_true_en is not None and len(landmarks_true_en):
        ax.scatter(landmarks_true_en[:, 0], landmarks_true_en[:, 1], marker="^", s=30,
                   facecolors="none", edgecolors="k", label="landmarks (truth)")
    for k, (name, p) in enumerate((landmarks_est_en or {}).items()):
        if len(p):
            ax.scatter(p[:, 0], p[:, 1], marker="x", s=20, color=_color(name, k),
                       label=f"landmarks ({name})")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_biases(trajs: Mapping[str, "object"], imu_errors_truth, path: Path) -> Path:
    """Estimated IMU biases (deg/h, mg; body FRD) with ±3σ per estimator against the true
    constant biases (dashed) — the paper's slow (100–140 s) convergence of systematic errors."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    groups = (("gyro_bias", "gyro_bias_sigma", "gyro_bias_dph", RPS_TO_DPH, "deg/h"),
              ("accel_bias", "accel_bias_sigma", "accel_bias_mg", MPS2_TO_MG, "mg"))
    truth = imu_errors_truth or {}
    for r, (f, fs, key, scale, unit) in enumerate(groups):
        for c, axn in enumerate("xyz"):
            ax = axes[r, c]
            for k, (name, tr) in enumerate(trajs.items()):
                v = getattr(tr, f)
                if v is None:
                    continue
                s = _dec(len(tr))
                col = _color(name, k)
                ax.plot(tr.t[s], v[s, c] * scale, color=col, lw=0.9, label=name)
                sg = getattr(tr, fs)
                if sg is not None:
                    ax.fill_between(tr.t[s], (v[s, c] - 3 * sg[s, c]) * scale,
                                    (v[s, c] + 3 * sg[s, c]) * scale, color=col, alpha=0.1, lw=0)
            if key in truth:
                ax.axhline(float(np.asarray(truth[key], float).reshape(3)[c]), color="k", ls="--",
                           lw=1.0, label="true constant")
            ax.set_title(f"{f.replace('_', ' ')} {axn} [{unit}]", fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("IMU bias estimates with ±3σ (shaded) against the true constant biases")
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.09, top=0.9, wspace=0.2, hspace=0.25)
    return _save(fig, path)
