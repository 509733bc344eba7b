"""Monte-Carlo figures (matplotlib, Agg backend, PNG): average NEES and NIS against their χ²
bounds, and per-epoch error statistics against the estimator's own sigmas."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path
from .aggregate import McConsistency


def _figure(nrows: int, ncols: int, size):
    # a bare Figure (no pyplot): rendered by Agg on savefig, no global backend switch. Fixed
    # margins (in inches, so both figure sizes look alike) instead of layout="constrained",
    # whose extra layout pass of every tick label doubled the rendering time
    from matplotlib.figure import Figure
    w, h = size
    fig = Figure(figsize=size)
    fig.subplots_adjust(left=0.75 / w, right=1 - 0.2 / w, bottom=0.55 / h, top=1 - 0.75 / h,
                        wspace=0.75 / (w / ncols), hspace=0.75 / (h / nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return path


def _broken(t, y, factor: float = 5.0):
    """``(t, y)`` with a NaN inserted in every gap longer than ``factor`` median steps, so a
    line is not drawn across a GNSS outage."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.size < 3:
        return t, y
    d = np.diff(t)
    gaps = np.flatnonzero(d > factor * np.median(d)) + 1
    return np.insert(t, gaps, np.nan), np.insert(y, gaps, np.nan)


def _band(ax, t, series, lo, hi, label, settle_s):
    tt, yy = _broken(t, series)
    _, lo_b = _broken(t, np.broadcast_to(lo, np.shape(t)))
    _, hi_b = _broken(t, np.broadcast_to(hi, np.shape(t)))
    ax.plot(tt, yy, lw=1.0, label=label)
    ax.fill_between(tt, lo_b, hi_b, color="tab:green", alpha=0.15, lw=0, label="95% χ² interval")
    ax.plot(tt, lo_b, color="tab:green", lw=0.6)
    ax.plot(tt, hi_b, color="tab:green", lw=0.6)
    if settle_s > 0:
        ax.axvline(settle_s, color="0.5", ls=":", lw=0.8)
    ax.grid(True, alpha=0.3)


def plot_consistency(mc: McConsistency, path: Path, title: str = "") -> Path:
    """ANEES (9 dof and the three 3-dof blocks) and ANIS versus time."""
    rows = 3 if mc.nis_t.size else 2
    fig, ax = _figure(rows, 2, (11, 3.0 * rows))
    lo9, hi9 = mc.nees_bounds
    lo3, hi3 = mc.block_bounds
    a = ax[0, 0]
    _band(a, mc.t, mc.anees, lo9, hi9, f"ANEES (9 dof), {mc.n_runs} runs", mc.settle_s)
    a.set_title(f"navigation state: {100 * mc.nees_fraction_inside():.0f}% of epochs inside")
    a.set_ylabel("average NEES")
    for axx, b, name in ((ax[0, 1], "pos", "position"), (ax[1, 0], "vel", "velocity"),
                         (ax[1, 1], "att", "attitude")):
        _band(axx, mc.t, mc.anees_blocks[b], lo3, hi3, f"ANEES {name} (3 dof)", mc.settle_s)
        axx.set_title(f"{name}: {100 * mc.nees_fraction_inside(b):.0f}% inside")
        axx.set_ylabel("average NEES")
    if mc.nis_t.size:
        a = ax[2, 0]
        _band(a, mc.nis_t, mc.anis, mc.nis_lo, mc.nis_hi, "ANIS (GNSS)", mc.settle_s)
        a.set_title(f"GNSS NIS: {100 * mc.nis_fraction_inside():.0f}% of updates inside")
        a.set_ylabel("average NIS")
        a.set_xlabel("t (s)")
        b = ax[2, 1]
        b.plot(*_broken(mc.nis_t, mc.anis / mc.nis_dof_mean), lw=1.0, label="ANIS / dof")
        b.axhline(1.0, color="k", lw=0.6)
        b.set_title("normalised ANIS (1 = consistent)")
        b.grid(True, alpha=0.3)
        b.set_xlabel("t (s)")
    else:
        ax[1, 0].set_xlabel("t (s)")
        ax[1, 1].set_xlabel("t (s)")
    for a in ax.flat:
        if a.lines:
            a.legend(fontsize=7, loc="upper right")
    fig.suptitle(title or f"{mc.estimator}: Monte-Carlo consistency")
    return _save(fig, path)


def plot_errors(mc: McConsistency, path: Path, title: str = "") -> Path:
    """Per-epoch RMS over runs of each error component, the mean (bias), and the RMS of the
    estimator's 1-sigma (a consistent estimator's two RMS curves coincide)."""
    fig, ax = _figure(3, 3, (12, 8))
    names = [["north (m)", "east (m)", "down (m)"], ["v north (m/s)", "v east (m/s)",
                                                       "v down (m/s)"],
             ["dθ north (deg)", "dθ east (deg)", "dθ down (deg)"]]
    for j in range(9):
        a = ax[j // 3, j % 3]
        s = np.degrees(1.0) if j >= 6 else 1.0
        a.plot(mc.t, mc.err_rms[:, j] * s, lw=1.0, label="RMS error")
        if np.isfinite(mc.sigma_rms[:, j]).any():
            a.plot(mc.t, mc.sigma_rms[:, j] * s, lw=1.0, ls="--", label="RMS 1-σ (filter)")
        a.plot(mc.t, mc.err_mean[:, j] * s, lw=0.8, color="0.4", label="mean error")
        a.set_title(names[j // 3][j % 3], fontsize=9)
        a.grid(True, alpha=0.3)
        if j >= 6:
            a.set_xlabel("t (s)")
    ax[0, 0].legend(fontsize=7)
    fig.suptitle(title or f"{mc.estimator}: errors over {mc.n_runs} runs")
    return _save(fig, path)
