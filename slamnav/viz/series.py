"""Time-series content of a recording (``plots/...``), logged column-wise with ``send_columns``:
errors versus truth with ±3σ bounds, NEES, every ``RunDiagnostics.series`` generically (EKF
innovations, NIS, gating decisions; graph residuals per factor type, robust-kernel weights...),
IMU bias estimates (deg/h, mg) against the true constant biases, GNSS availability, events.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from ..eval.consistency import chi2_interval, nees_series as nees_of
from ..eval.errors import NavErrors
from ..types import Trajectory
from ..units import MPS2_TO_MG, RAD_TO_DEG, RPS_TO_DPH
from . import paths as P
from .scene import decimate

#: at most this many samples per logged series
MAX_SAMPLES = 6000


def _send(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: np.ndarray) -> None:
    """Scalars at times ``t``; ``values`` (N,) or (N, k) (k series on one entity)."""
    v = np.asarray(values, float)
    if v.ndim == 1:
        v = v[:, None]
    i = decimate(v.shape[0], MAX_SAMPLES)
    cols = rr.Scalars.columns(scalars=v[i].reshape(-1))
    if v.shape[1] > 1:
        cols = cols.partition([v.shape[1]] * i.size)
    rec.send_columns(entity, indexes=[rr.TimeColumn(P.TIMELINE, duration=np.asarray(t)[i])],
                     columns=cols)


def _style(rec, entity: str, names, color, *, width: float = 1.5, dashed_bounds: bool = False) -> None:
    names = list(names)
    c = list(color)
    cols = [c] * len(names) if not dashed_bounds else [c + [120]] * len(names)
    rec.log(entity, rr.SeriesLines(colors=cols, names=names,
                                   widths=[0.8 if dashed_bounds else width] * len(names)),
            static=True)


def log_errors(rec: rr.RecordingStream, name: str, err: NavErrors, k: int) -> None:
    col = P.color(name, k)
    groups = {"pos": (err.dp_n, err.pos_sigma_n, 1.0),
              "vel": (err.dv_n, err.vel_sigma_n, 1.0),
              "att": (err.deuler, err.att_sigma, RAD_TO_DEG)}
    for g, (e, sig, scale) in groups.items():
        for c, comp in enumerate(P.ERROR_GROUPS[g][1]):
            ent = P.error_series(g, comp, name)
            _style(rec, ent, [name], col)
            _send(rec, ent, err.t, e[:, c] * scale)
            if sig is not None:
                b = P.error_bounds(g, comp, name)
                _style(rec, b, [f"{name} +3σ", f"{name} -3σ"], col, dashed_bounds=True)
                _send(rec, b, err.t, np.column_stack([3 * sig[:, c], -3 * sig[:, c]]) * scale)


def log_nees(rec: rr.RecordingStream, name: str, err: NavErrors, tr: Trajectory, k: int) -> bool:
    if tr.nav_cov is None:
        return False
    ns = nees_of(err, tr.cov_t, tr.nav_cov)
    if ns is None:
        return False
    ent = P.nees_series(name)
    _style(rec, ent, [f"{name} NEES"], P.color(name, k))
    _send(rec, ent, ns.t, ns.nees)
    lo, hi = chi2_interval(ns.dof)
    b = f"{P.PLOTS}/nees/chi2_95"
    _style(rec, b, ["χ² 95% lo", "χ² 95% hi"], (60, 160, 60), dashed_bounds=True)
    _send(rec, b, ns.t[[0, -1]], np.array([[lo, hi], [lo, hi]]))
    return True


def log_diagnostics(rec: rr.RecordingStream, name: str, diagnostics, k: int) -> list[str]:
    """Every diagnostic series, generically; returns the entity paths logged."""
    out = []
    for sname, ts in diagnostics.series.items():
        t = np.asarray(ts.t, float)
        v = np.asarray(ts.values, float)
        if t.size == 0:
            continue
        if v.ndim == 1:
            v = v[:, None]
        ent = P.diag_series(name, sname)
        cols = list(ts.columns) if len(ts.columns) == v.shape[1] else \
            [sname] if v.shape[1] == 1 else [f"{sname}[{j}]" for j in range(v.shape[1])]
        unit = f" [{ts.unit}]" if ts.unit else ""
        rec.log(ent, rr.SeriesLines(names=[c + unit for c in cols]), static=True)
        # NaN rows (e.g. no innovation at that epoch) are left out per column
        finite = np.isfinite(v).all(axis=1)
        if finite.any():
            _send(rec, ent, t[finite], v[finite])
        out.append(ent)
    for t, text in diagnostics.events[:2000]:
        rec.set_time(P.TIMELINE, duration=float(t))
        rec.log(P.events(name), rr.TextLog(text, level="INFO"))
    return out


def log_biases(rec: rr.RecordingStream, name: str, tr: Trajectory, k: int,
               imu_errors_truth) -> None:
    col = P.color(name, k)
    for field, kind, scale, key in (("gyro_bias", "gyro_dph", RPS_TO_DPH, "gyro_bias_dph"),
                                    ("accel_bias", "accel_mg", MPS2_TO_MG, "accel_bias_mg")):
        v = getattr(tr, field)
        if v is None:
            continue
        ent = P.bias_series(kind, name)
        rec.log(ent, rr.SeriesLines(names=[f"{name} {a}" for a in "xyz"],
                                    colors=[col, tuple(int(0.6 * c) for c in col),
                                            tuple(min(255, int(c + 90)) for c in col)]),
                static=True)
        _send(rec, ent, tr.t, v * scale)
        truth = (imu_errors_truth or {}).get(key)
        if truth is not None:
            tb = P.bias_series(kind, "truth")
            rec.log(tb, rr.SeriesLines(names=[f"true {a}" for a in "xyz"],
                                       colors=[(200, 200, 200)] * 3, widths=[0.8] * 3), static=True)
            tv = np.asarray(truth, float).reshape(1, 3)
            _send(rec, tb, tr.t[[0, -1]], np.repeat(tv, 2, axis=0))


def log_gnss_availability(rec: rr.RecordingStream, gnss_t: np.ndarray,
                          outages: list[tuple[float, float]], t_span) -> None:
    """1 where GNSS is available, 0 inside outages (a step series), and outage events."""
    pts = [(t_span[0], 1.0)]
    for t0, t1 in outages:
        pts += [(t0, 1.0), (t0 + 1e-3, 0.0), (t1 - 1e-3, 0.0), (t1, 1.0)]
    pts.append((t_span[1], 1.0))
    a = np.array(sorted(pts))
    _, u = np.unique(a[:, 0], return_index=True)
    a = a[u]
    rec.log(P.GNSS_AVAILABLE, rr.SeriesLines(names=["GNSS available"], colors=[(0, 200, 120)]),
            static=True)
    _send(rec, P.GNSS_AVAILABLE, a[:, 0], a[:, 1])
    for k, (t0, t1) in enumerate(outages):
        rec.set_time(P.TIMELINE, duration=float(t0))
        rec.log(P.events("gnss"), rr.TextLog(f"GNSS outage {k} starts ({t1 - t0:.1f} s)",
                                             level="WARN"))
        rec.set_time(P.TIMELINE, duration=float(t1))
        rec.log(P.events("gnss"), rr.TextLog(f"GNSS outage {k} ends", level="INFO"))
