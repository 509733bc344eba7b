"""``slamnav live MANIFEST --estimator ekf|isam2|fixed-lag --out DIR``: source -> reorder buffer -> estimator ->
``DIR/live.csv`` (+ ``--publish``, + the live rerun logger), until the end of the stream
(``idle_timeout_s`` without a message), SIGINT or SIGTERM; then ``trajectory.csv`` and
``run.json`` are written through the run-folder life cycle (:mod:`slamnav.io.run_dir`)."""

from __future__ import annotations

import logging
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterator

from ..config import SlamnavConfig
from ..errors import ConfigError
from ..io.run_dir import RunFolder, commit_run_folder, discard_run_folder, open_run_folder, output_errors
from ..runwarnings import collect_warnings, merge_warnings
from .ekf_live import LiveEkf, warm_up
from .live_csv import LiveCsv
from .manifest import LiveSetup
from .record import LiveStats, live_record
from .reorder import ReorderBuffer, StreamCounters
from .samples import GNSS, Arrival
from .source import mavlink_arrivals, open_connection, threaded

log = logging.getLogger(__name__)

LIVE_CSV = "live.csv"
ESTIMATORS = ("ekf", "isam2", "fixed-lag")


@dataclass(frozen=True)
class LiveOptions:
    estimator: str = "ekf"
    publish_url: str | None = None
    rerun_path: Path | None = None
    rerun_serve: bool = False
    #: where a message for the user goes (the served recording's URL)
    announce: Callable[[str], None] = lambda s: None


@dataclass(frozen=True)
class LiveSummary:
    out_dir: Path
    stopped_by: str
    rows: int
    record: dict = field(default_factory=dict)


class _Stop:
    """SIGINT / SIGTERM end the run cleanly (the loop checks ``flag`` between messages)."""

    def __init__(self):
        self.why: str | None = None

    def __call__(self) -> bool:
        return self.why is not None

    def handler(self, signum, frame):
        self.why = signal.Signals(signum).name


@contextmanager
def _signals(stop: _Stop) -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, stop.handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def run_live(setup: LiveSetup, config: SlamnavConfig, out: str | Path,
             opts: LiveOptions = LiveOptions()) -> LiveSummary:
    if opts.estimator not in ESTIMATORS:
        raise ConfigError(f"live estimator {opts.estimator!r} is not available; choose one of: "
                          f"{', '.join(ESTIMATORS)}")
    rf = open_run_folder(out, opts.rerun_path)
    try:
        with collect_warnings() as logged:
            summary = _run(setup, config, rf, opts, logged)
    except BaseException:
        discard_run_folder(rf)
        raise
    return summary


def _run(setup: LiveSetup, config: SlamnavConfig, rf: RunFolder, opts: LiveOptions,
         logged) -> LiveSummary:
    counters, stop, stats = StreamCounters(), _Stop(), LiveStats()
    est = _estimator(opts.estimator, config, setup)
    buf = ReorderBuffer(setup.source.reorder_window_s, counters)
    arrivals, close, clock = _open_source(setup, counters, stop)
    try:
        with output_errors(rf.out):  # live.csv appears once the source is open
            rf.out.mkdir(parents=True, exist_ok=True)
            csv = LiveCsv(rf.out / LIVE_CSV, est.sig_cols, config.output.rate_hz, opts.estimator)
        sinks = _Sinks(csv, opts, rf)
    except BaseException:
        close()
        raise
    wall0 = time.monotonic()
    try:
        with _signals(stop):
            for arr in arrivals:
                csv.time_ref_s = _time_ref(clock)
                if arr is not None and arr.sample.kind == GNSS:
                    arr = replace(arr, dequeued_s=time.monotonic())
                if arr is not None:
                    for a in buf.push(arr):
                        _process(a, est, sinks, stats, setup.source.behind_s)
                sinks.rows(est.idle())  # after the estimates of this arrival are out
                sinks.tick(stats)
            for a in buf.flush():  # the end: their wait for a newer sample is no latency
                _process(a, est, sinks, None)
            sinks.rows(est.finish())
    finally:
        close()
        sinks.close()
    wall = time.monotonic() - wall0
    with output_errors(rf.out):
        csv.copy_to(rf.staging / "trajectory.csv")
        rec = live_record(setup, config, est, counters, stats, csv, wall, csv.time_ref_s,
                          stop.why or "end of stream",
                          merge_warnings((), logged, [], []), opts.estimator)
        from ..pipeline import write_json
        write_json(rf.staging / "run.json", rec)
    commit_run_folder(rf)
    return LiveSummary(rf.out, rec["stopped_by"], csv.n_rows, rec)


def _open_source(setup: LiveSetup, counters: StreamCounters, stop):
    """``(arrivals, close, clock)``: the source's arrivals (None ticks included), how to close
    it, and the clock of file sources (None: the messages' own clock, time_ref_s 0)."""
    if setup.source.format == "tail":
        from .tail import tail_source
        arrivals, clock = tail_source(setup, stop)
        return arrivals, lambda: None, clock
    conn = open_connection(setup.source.url)
    s = setup.source
    return threaded(mavlink_arrivals(conn, setup.scale, counters, idle_timeout_s=s.idle_timeout_s,
                                     start_timeout_s=s.start_timeout_s, stop=stop)), conn.close, None


def _time_ref(clock) -> float:
    return float(clock.ref_s) if clock is not None and clock.ref_s is not None else 0.0


def _process(a: Arrival, est, sinks: "_Sinks", stats: LiveStats | None, behind_s: float = 0.0) -> None:
    """One sample into the estimator; ``behind_s`` > 0: it is told when the sample's backlog
    is above that (isam2 then skips relinearisation; no sample is ever skipped). A fix's
    estimate (made at its push, or at the IMU sample a waiting graph keyframe needed) is
    published, then its latency counted from the fix's arrival."""
    released = time.monotonic()
    if stats is not None:
        est.behind = behind_s > 0 and released - a.arrival_s > behind_s
    rows = est.push(a.sample)
    fix = _estimated_fix(a, released, est, sinks)
    if fix is not None:
        sinks.estimate(fix[0].sample.t, est)
        now = time.monotonic()
        if stats is not None:
            stats.latency(fix[0], fix[1], now)
    now = time.monotonic()
    if stats is not None:
        stats.backlog(now, now - a.arrival_s)
    sinks.rows(rows)


def _estimated_fix(a: Arrival, released: float, est, sinks: "_Sinks"):
    """``(arrival, released)`` of the fix whose estimate the push of ``a`` made, if any; a
    fix whose graph keyframe waits for its rate sample is held in ``sinks.waiting`` until the
    IMU sample that completes it."""
    if not est.aligned:
        return None
    if a.sample.kind == GNSS:
        if est.fused:
            return a, released
        if est.waiting and sinks.waiting is None:
            sinks.waiting = (a, released)
        return None
    fix = sinks.waiting
    if est.fused and fix is not None:
        sinks.waiting = None
        return fix
    return None


def _estimator(name: str, config: SlamnavConfig, setup: LiveSetup):
    """The live estimator, its compiled code loaded before the stream starts."""
    if name == "ekf":
        warm_up(config, setup.meta)
        return LiveEkf(config, setup.meta)
    from .graph_live import LiveGraph, warm_up as warm_up_graph
    warm_up_graph(config, setup.meta, name)
    return LiveGraph(config, setup.meta, name)


class _Sinks:
    """Where the estimate goes: live.csv, the publisher, the live recording."""

    def __init__(self, csv: LiveCsv, opts: LiveOptions, rf: RunFolder):
        self.csv = csv
        self.pub = None
        if opts.publish_url:
            from .publish import Publisher
            self.pub = Publisher(opts.publish_url)
        self.viz = None
        if rf.recording is not None or opts.rerun_serve:
            from ..viz.live import LiveRecording
            self.viz = LiveRecording(rf.recording_target, serve=opts.rerun_serve,
                                     name=opts.estimator, announce=opts.announce)
        self._t = None
        #: (arrival, released) of a fix whose estimate waits for a later IMU sample
        self.waiting: tuple[Arrival, float] | None = None

    def rows(self, rows) -> None:
        self.csv.add(rows)
        if rows:
            self._t = rows[-1].t

    def estimate(self, t: float, est) -> None:
        if self.pub is not None:
            self.pub.send(t, est.nav)

    def tick(self, stats: LiveStats) -> None:
        chunk = self.csv.flush_if_due()
        if self.viz is not None and chunk is not None:
            self.viz.chunk(chunk)
            lat = stats.latencies_s[-1] if stats.latencies_s else None
            self.viz.diagnostics(self._t, lat, stats.backlog_last_s)

    def close(self) -> None:
        chunk = self.csv.close()
        if self.pub is not None:
            self.pub.close()
        if self.viz is not None:
            if chunk is not None:
                self.viz.chunk(chunk)
            self.viz.close()
