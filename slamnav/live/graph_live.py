"""``isam2`` / ``fixed-lag`` driven by a live stream: the keyframes of
:class:`slamnav.graph.live_problem.LiveProblem` into the offline solvers' stepper
(:class:`slamnav.graph.stepper.IncrementalStepper`).

The start: the stream is buffered until the IMU is :data:`START_S` past the first GNSS fix
(longer while the initial heading is unknown, up to :data:`START_MAX_S`), then the start
buffer's problem is built as ``slamnav run`` builds it. Rows (:class:`~slamnav.live.ekf_live.Row`)
are the causal output of the offline run: between keyframes, forward strapdown integration
from the latest keyframe estimate with its biases; sigmas from the latest covariance epoch. A
keyframe's rows are final once the next keyframe is estimated.

Falling behind (``behind``, set by the runner from the backlog): iSAM2 updates are made
without relinearisation (``relinearizations_skipped``); no sample is dropped.
"""

from __future__ import annotations

import functools
import logging
import time

import numpy as np

from ..config import SlamnavConfig
from ..graph.live_output import integrate_interval, local_nav
from ..graph.live_problem import LiveProblem, check_live_config
from ..graph.output import nav_covariance
from ..graph.stepper import IncrementalStepper, KeyframeEstimate
from ..types import FlightLog, FlightMeta, GnssFixes, ImuSamples
from .ekf_live import Row
from .samples import GnssSample, ImuSample, Sample

log = logging.getLogger(__name__)

START_S = 3.0
START_MAX_S = 120.0
_PRE_FIX_KEEP_S = 1.0
#: the rows between keyframes are made at most this often (wall s; live.csv flushes every 1 s)
ROWS_EVERY_S = 0.5
#: bias sigmas in Row.sig after [pos_n, vel_n, tilt_n]
SIG_COLS = {"gyro_bias": slice(9, 12), "accel_bias": slice(12, 15)}


class LiveGraph:
    def __init__(self, config: SlamnavConfig, meta: FlightMeta, name: str):
        check_live_config(config.graph)
        self.config, self.cfg, self.meta, self.name = config, config.graph, meta, name
        self.problem: LiveProblem | None = None
        self.st: IncrementalStepper | None = None
        self._imu: list[ImuSample] = []
        self._gnss: list[GnssSample] = []
        self._tried = -np.inf
        self._prev: KeyframeEstimate | None = None
        self._sig: _Sigmas | None = None  #: of the latest covariance epoch
        #: intervals whose rows are not made yet: (estimate at their start, sigmas, pieces)
        self._pend: list = []
        self._rows_wall = time.monotonic()
        self.behind = False
        #: the last push estimated a fix's keyframe (the runner's latency and published
        #: estimate): a fix pushed with its rate sample already here, or the IMU sample that
        #: completes a waiting fix; a fix closer than keyframe_dt_s to the previous keyframe is
        #: not one
        self.fused = False
        self._rows_due = False
        self.gnss_before_alignment = 0

    @property
    def aligned(self) -> bool:
        return self.st is not None

    @property
    def sig_cols(self) -> dict[str, slice]:
        return SIG_COLS

    @property
    def nav(self) -> np.ndarray:
        """The latest keyframe estimate as (lat, lon, h, v_n, q_nb)."""
        e = self._prev
        lla, v_n, q = local_nav(self.problem.frame, e.R[None], e.p[None], e.v[None])
        return np.r_[lla[0], v_n[0], q[0]]

    @property
    def waiting(self) -> bool:
        """The last fix pushed is a keyframe waiting for its rate sample (the next IMU one)."""
        return self.problem is not None and self.problem.waiting

    def push(self, s: Sample) -> list[Row]:
        """One sample; the rows between keyframes come from :meth:`idle`."""
        if self.problem is None:
            return self._buffer(s)
        if isinstance(s, ImuSample):
            kfs = self.problem.imu(s.t, s.gyro_b, s.accel_b)
        else:
            kfs = self.problem.fix(s.t, s.lla, s.pos_sigma_n, s.vel_n, s.vel_sigma_n, s.quality)
        self.fused = any(kf.fix_p_ant_n0 is not None for kf in kfs)
        self._steps(kfs)
        return []

    def idle(self) -> list[Row]:
        """The rows of the intervals estimated since the last call, at most every
        :data:`ROWS_EVERY_S` (wall): asked by the runner once an estimate is published, so
        that they are off the update's latency."""
        if self._rows_due and time.monotonic() - self._rows_wall >= ROWS_EVERY_S:
            self._rows_due = False
            return self._interval_rows()
        return []

    def finish(self) -> list[Row]:
        if self.problem is None:
            return []
        kfs = self.problem.finish()
        out = []
        for i, kf in enumerate(kfs):
            out += self._step(kf, last=i == len(kfs) - 1)
        return out + self._interval_rows() + [self._newest_row()]

    # ---- the start
    def _buffer(self, s: Sample) -> list[Row]:
        if isinstance(s, ImuSample):
            self._imu.append(s)
            if not self._gnss:
                while s.t - self._imu[0].t > _PRE_FIX_KEEP_S:
                    self._imu.pop(0)
        else:
            self._gnss.append(s)
        if not self._gnss or not isinstance(s, ImuSample):
            return []
        span = s.t - self._gnss[0].t
        if span < START_S or s.t - self._tried < 1.0:
            return []
        self._tried = s.t
        prob = LiveProblem(self._start_log(), self.cfg)
        if any("initial yaw unknown" in e for _, e in prob.events) and span < START_MAX_S:
            return []  # wait for a GNSS track
        self.problem, self._imu, self._gnss = prob, [], []
        self.st = IncrementalStepper(self.name, self.cfg, self.meta.imu_noise, prob.arm,
                                     prob.t_last, keep_graph=False)
        self._steps(prob.start())
        return []

    def _start_log(self) -> FlightLog:
        im, gs = self._imu, self._gnss
        imu = ImuSamples(np.array([x.t for x in im]), np.array([x.gyro_b for x in im]),
                         np.array([x.accel_b for x in im]))
        gnss = GnssFixes(np.array([x.t for x in gs]), np.array([x.lla for x in gs]),
                         np.array([x.pos_sigma_n for x in gs]), np.array([x.vel_n for x in gs]),
                         np.array([x.vel_sigma_n for x in gs]),
                         np.array([x.quality for x in gs], dtype=np.int64))
        self.gnss_before_alignment = int(np.sum(gnss.t < imu.t[0]))
        return FlightLog(meta=self.meta, imu=imu, gnss=gnss)

    # ---- keyframes
    def _steps(self, kfs) -> None:
        for kf in kfs:
            self._step(kf)

    def _step(self, kf, last: bool = False) -> list[Row]:
        """Estimate keyframe ``kf``; ``last``: the run's last, its rows at once."""
        self.st.skip_relinearization = self.behind
        est = self.st.step(kf, last=last)
        if self._prev is not None:  # the interval k-1 -> k, integrated from keyframe k-1
            self._pend.append((self._prev, self._sig, self.problem.intervals.pop(kf.k)))
        if np.isfinite(est.cov_xv).all() and np.isfinite(est.cov_b).all():
            self._sig = _Sigmas(self.problem.frame, est)
        self._prev = est
        self._rows_due = True
        return self._interval_rows() if last else []

    def _par(self, e: KeyframeEstimate) -> np.ndarray:
        par = np.zeros(18)
        par[0:3], par[6:9] = e.bg, e.ba
        return par

    def _newest_row(self) -> Row:
        """The row at the newest keyframe (its sigmas are the newest: ``_sig``)."""
        return Row(self._prev.t, self.nav, _sig(self._sig), self._par(self._prev))

    def _interval_rows(self) -> list[Row]:
        """The causal rows of the pending intervals (without the one at the newest keyframe)."""
        self._rows_wall = time.monotonic()
        if not self._pend:
            return []
        fr = self.problem.frame
        states = [integrate_interval(fr, e.R, e.p, e.v, e.bg, e.ba, pc.dt, pc.gyro, pc.accel)
                  for e, _, pc in self._pend]
        lla, v_n, q = local_nav(fr, *(np.concatenate([s[i] for s in states]) for i in range(3)))
        t = np.concatenate([pc.t0 for _, _, pc in self._pend])
        which = np.repeat(np.arange(len(self._pend)), [pc.t0.size for _, _, pc in self._pend])
        pars = [self._par(e) for e, _, _ in self._pend]
        nav = np.hstack([lla, v_n, q])
        sigs = [_sig(sg) for _, sg, _ in self._pend]
        out = [Row(float(t[m]), nav[m], sigs[i], pars[i]) for m, i in enumerate(which)]
        self._pend = []
        return out

    def record_fields(self) -> dict:
        st = self.st
        return {"aligned": st is not None,
                "alignment": "graph start buffer" if st is not None else None,
                "counters": self._counters(),
                "events": list(self.problem.events) + st.book.events if st is not None else []}

    def _counters(self) -> dict:
        if self.st is None:
            return {"gnss_before_alignment": self.gnss_before_alignment}
        b, g = self.st.book, self.st.gate
        return dict(self.problem.counters, solver_fallbacks=b.fallbacks, gnss_outliers=g.outliers,
                    gnss_outliers_readmitted=g.forced,
                    relinearizations_skipped=self.st.relinearizations_skipped,
                    gnss_before_alignment=self.gnss_before_alignment)


class _Sigmas:
    """The row sigmas of a covariance epoch's estimate (nav [pos_n, vel_n, tilt_n], gyro
    bias, accel bias), computed once, when a row first needs them: off the update's latency."""

    def __init__(self, frame, e: KeyframeEstimate):
        self.frame, self.e = frame, e

    @functools.cached_property
    def value(self) -> np.ndarray:
        e = self.e
        nav = nav_covariance(self.frame, e.R[None], e.p[None], e.cov_xv[None])[0]
        sd = np.sqrt(np.maximum(np.diag(nav), 0.0))
        sb = np.sqrt(np.maximum(np.diag(e.cov_b), 0.0))  # [accel, gyro]
        return np.r_[sd, sb[3:6], sb[0:3]]


def _sig(s: _Sigmas | None) -> np.ndarray | None:
    return None if s is None else s.value


def warm_up(config: SlamnavConfig, meta: FlightMeta, name: str, rate_hz: float = 100.0) -> None:
    """Run the live graph over a few seconds of a synthetic level flight north at 10 m/s (at
    the equator), so that the modules and gtsam's first calls are loaded before the stream
    starts: the start buffer's problem is built while the stream's samples queue up."""
    lg = LiveGraph(config, meta, name)
    f_b = np.array([0.0, 0.0, -9.78])
    speed, n = 10.0, int((START_S + 3.0) * rate_hz)
    for k in range(n):
        t = k / rate_hz
        lg.push(ImuSample(t, np.zeros(3), f_b))
        if k % int(rate_hz / 5) == 0:
            lla = np.array([speed * t / 6.378e6, 0.0, 0.0])
            lg.push(GnssSample(t, lla, np.array([speed, 0.0, 0.0]), np.ones(3), np.full(3, 0.1), 1))
    lg.finish()
