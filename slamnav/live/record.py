"""A live run's statistics and its run.json record.

``update_latency``: from the arrival of a GNSS message to the posterior that fuses it (the
estimate published), median / p95 / max (the layout of the offline runs). ``backlog``: how far
behind its arrival the processing of a sample is (s), the maximum per wall second (``series``,
bounded to :data:`MAX_BACKLOG_POINTS`), the overall maximum and the value at the end; a backlog
that grows over the run means the estimator does not keep up.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..config import SlamnavConfig
from ..configtools import to_dict
from .samples import Arrival

MAX_BACKLOG_POINTS = 36_000  #: ten hours at one point per second


@dataclass
class LiveStats:
    latencies_s: list = field(default_factory=list)
    #: per latency: (queued, reorder, estimate) s, see :func:`latency_stages`
    stages_s: list = field(default_factory=list)
    backlog_series: deque = field(default_factory=lambda: deque(maxlen=MAX_BACKLOG_POINTS))
    backlog_max_s: float = 0.0
    backlog_last_s: float = 0.0
    _sec: float | None = None
    _sec_max: float = 0.0

    def latency(self, a: Arrival, released_s: float, now: float) -> None:
        """Arrival ``a`` estimated (and published) at ``now``; it left the reorder buffer at
        ``released_s``."""
        self.latencies_s.append(now - a.arrival_s)
        self.stages_s.append((a.dequeued_s - a.arrival_s, released_s - a.dequeued_s,
                              now - released_s))

    def backlog(self, now: float, s: float) -> None:
        self.backlog_last_s = s
        self.backlog_max_s = max(self.backlog_max_s, s)
        if self._sec is None:
            self._sec = now
        if now - self._sec >= 1.0:
            self.backlog_series.append((self._sec, self._sec_max))
            self._sec, self._sec_max = now, s
        else:
            self._sec_max = max(self._sec_max, s)


def latency_stats(lat) -> dict | None:
    if len(lat) == 0:
        return None
    a = np.asarray(lat, float)
    return {"count": int(a.size), "median_s": float(np.median(a)),
            "p95_s": float(np.percentile(a, 95)), "max_s": float(np.max(a))}


#: the parts of an update latency, in order
STAGES = ("queued", "reorder", "estimate")


def latency_stages(st: LiveStats) -> dict | None:
    """The update latency in its parts: ``queued`` (arrival -> taken from the reader's queue by
    the estimator's loop: the loop was busy), ``reorder`` (-> released by the reorder buffer:
    the wait for a sample one window newer), ``estimate`` (-> the estimate made, published and
    counted)."""
    if not st.stages_s:
        return None
    a = np.asarray(st.stages_s, float)
    return {name: latency_stats(a[:, i]) for i, name in enumerate(STAGES)}


def backlog_stats(st: LiveStats) -> dict:
    ser = np.array(st.backlog_series, float).reshape(-1, 2)
    t0 = ser[0, 0] if ser.size else 0.0
    half = ser.shape[0] // 2
    return {"max_s": st.backlog_max_s, "final_s": st.backlog_last_s,
            "p95_s": float(np.percentile(ser[:, 1], 95)) if ser.size else None,
            "first_half_mean_s": float(ser[:half, 1].mean()) if half else None,
            "second_half_mean_s": float(ser[half:, 1].mean()) if half else None,
            "per_second_max": [[float(a - t0), float(b)] for a, b in ser]}


def live_record(setup, config: SlamnavConfig, est, counters, stats: LiveStats, csv, wall: float,
                time_ref_s: float, stopped_by: str, warnings: list, estimator: str) -> dict:
    """run.json of a live run; ``est``: the live estimator (its ``record_fields()``)."""
    fields = est.record_fields()
    return {
        "estimator": estimator,
        "mode": "live",
        "slamnav_version": __version__,
        "log": str(setup.path.resolve()),
        "source": {"url": setup.source.url, "format": setup.source.format},
        "flight": setup.meta.name,
        "time_system": "gpst" if setup.source.format == "tail" else "file",
        "time_ref_s": time_ref_s,
        "stopped_by": stopped_by,
        "aligned": fields["aligned"],
        "alignment": fields["alignment"],
        "wall_time_s": wall,
        "trajectory_rows": csv.n_rows,
        "update_latency": latency_stats(stats.latencies_s),
        "update_latency_stages": latency_stages(stats),
        "backlog": backlog_stats(stats),
        "stream_counters": counters.as_dict(),
        "counters": fields["counters"],
        "events": [[t, s] for t, s in fields["events"][:1000]],
        "warnings": warnings,
        "files": ["trajectory.csv", "live.csv"],
        "config": to_dict(config),
    }
