"""Shared steps of the binary autopilot-log readers (ULog, DataFlash): a sensor stream from
finite, strictly increasing rows on the log's clock; rows of one message interpolated onto the
stamps of another (linear for vectors, scipy's Slerp for attitude)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

import numpy as np

from ...errors import LogFormatError
from .streams import SensorStream, check_time_range, monotonic

log = logging.getLogger(__name__)

#: boot microseconds -> (t0_s, t, clock) of one log
Clock = Callable[[np.ndarray], tuple[int, np.ndarray, str]]


def sensor_stream(kind: str, path: Path, topic: str, ts_us: np.ndarray, values: np.ndarray,
                  sigma: float | None, clock: Clock, axes: str | None = None) -> SensorStream:
    """Finite rows on strictly increasing stamps, on the log's clock; ``sigma`` (the log's own
    tuning, where it has one) fills the per-sample 1-sigma, else NaN for the manifest to fill."""
    values = np.asarray(values, float).reshape(ts_us.size, -1)
    ok = np.isfinite(values).all(axis=1)
    if not ok.all():
        log.warning("%s: %d %s rows with non-finite values dropped", path, int((~ok).sum()), topic)
    ts_us, values = ts_us[ok], values[ok]
    if ts_us.size == 0:
        raise LogFormatError(f"{topic} has no finite {kind} sample", path=path)
    keep = monotonic(ts_us, path, topic)
    ts_us, values = ts_us[keep], values[keep]
    t0, t, clk = clock(ts_us)
    check_time_range(t, path)
    good = sigma is not None and np.isfinite(sigma) and sigma > 0
    sig = np.full(values.shape, float(sigma) if good else np.nan)
    return SensorStream(kind=kind, t0_s=t0, t=t, values=values, sigma=sig, clock=clk,
                        source=str(path), axes=axes)


def _usable(ts_us: np.ndarray, ok: np.ndarray) -> np.ndarray | None:
    """Rows of the valid source samples on strictly increasing stamps (a repeated or
    backward stamp is skipped), or None when fewer than two remain."""
    idx = np.flatnonzero(ok)
    if idx.size < 2:
        return None
    ts = ts_us[idx]
    keep = np.concatenate([[True], ts[1:] > np.maximum.accumulate(ts)[:-1]])
    idx = idx[keep]
    return idx if idx.size >= 2 else None


def interp_rows(ts_src_us: np.ndarray, values: np.ndarray, ts_us: np.ndarray) -> np.ndarray:
    """``values`` (N, k) at ``ts_src_us`` linearly interpolated onto ``ts_us``: NaN outside the
    span of the finite source rows (or where fewer than two are usable); a source row whose
    stamp repeats or goes back is skipped."""
    values = np.asarray(values, float)
    out = np.full((ts_us.size, values.shape[1]), np.nan)
    rows = _usable(ts_src_us, np.isfinite(values).all(axis=1))
    if rows is None:
        return out
    ts = ts_src_us[rows]
    inside = (ts_us >= ts[0]) & (ts_us <= ts[-1])
    for i in range(values.shape[1]):
        out[inside, i] = np.interp(ts_us[inside], ts, values[rows, i])
    return out


def slerp_rows(ts_src_us: np.ndarray, q_wxyz: np.ndarray, ts_us: np.ndarray) -> np.ndarray:
    """Scalar-first quaternions at ``ts_src_us`` interpolated (Slerp) onto ``ts_us``; NaN rows
    outside the span of the valid source rows."""
    from scipy.spatial.transform import Rotation, Slerp

    q_wxyz = np.asarray(q_wxyz, float)
    out = np.full((ts_us.size, 4), np.nan)
    ok = np.isfinite(q_wxyz).all(axis=1) & (np.linalg.norm(np.nan_to_num(q_wxyz), axis=1) > 0.5)
    rows = _usable(ts_src_us, ok)
    if rows is None:
        return out
    ts = ts_src_us[rows]
    inside = (ts_us >= ts[0]) & (ts_us <= ts[-1])
    slerp = Slerp(ts.astype(float), Rotation.from_quat(q_wxyz[rows][:, [1, 2, 3, 0]]))
    out[inside] = slerp(ts_us[inside].astype(float)).as_quat()[:, [3, 0, 1, 2]]
    return out
