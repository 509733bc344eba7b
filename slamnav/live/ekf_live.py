"""The EKF driven sample by sample: the offline filter's stepper
(:class:`slamnav.ekf.stepper.ForwardStepper`) over a time-ordered live stream.

The pass stops where ``run_forward`` stops: at the IMU sample a fix is tagged to (the last
sample at or before it: with the reorder buffer's total order, the last sample seen when the
fix arrives), at the first sample of every ``ekf.cov_output_interval_s`` and at a timed aid. The
increments are those of :func:`slamnav.ins.mechanization.increments_from_rates` sample by
sample, so a clean stream gives the offline forward trajectory. Memory: the IMU samples since
the last stop, nothing else that grows (no RTS history: ``keep_history=False``).

A row of the trajectory (:class:`Row`) is final once the next IMU sample has arrived (a second
fix at the same sample changes its posterior); rows are returned in time order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from ..config import SlamnavConfig
from ..ekf.fix_update import Fix
from ..ekf.gating import GateBook
from ..ekf.states import build_layout
from ..imu_belief import ekf_belief
from ..ekf.stepper import ForwardStepper, StepTiming
from ..ins.mechanization import increments_from_rates
from ..types import FlightMeta
from .align import AlignBuffer, Buffered
from .samples import GnssSample, ImuSample, Sample


@dataclass(frozen=True, eq=False)
class Row:
    t: float
    nav: np.ndarray  #: (10,) lat, lon, h, v_n, q_nb
    sig: np.ndarray  #: 1-sigmas of the stepper's sig_idx states
    par: np.ndarray  #: (18,) instrument parameters (biases at 0:3 and 6:9)


class TimedAid(Protocol):
    """An aid on a live stream: the :class:`~slamnav.ekf.aids.Aid` update, scheduled by time
    (``due`` is asked at every IMU sample) instead of by sample index."""

    def due(self, t: float) -> bool:
        ...

    def update(self, b: int, nav, par, P, dx_ep, counters: dict) -> None:
        ...


class LiveEkf:
    #: set by the runner when processing falls behind; the EKF has nothing to skip
    behind = False
    #: every fix after the alignment is fused at its epoch (a latency, a published estimate)
    fused = True
    #: no fix waits for a later sample
    waiting = False

    def __init__(self, config: SlamnavConfig, meta: FlightMeta, aids: Sequence[TimedAid] = ()):
        self.config, self.cfg, self.meta = config, config.ekf, meta
        self.layout = build_layout(self.cfg, ekf_belief(meta.imu_noise, self.cfg))
        self.aids = tuple(aids)
        self._buf: AlignBuffer | None = AlignBuffer(config, meta)
        self.st: ForwardStepper | None = None
        self.gnss_before_alignment = 0

    @property
    def aligned(self) -> bool:
        return self.st is not None

    @property
    def nav(self) -> np.ndarray:
        """The latest posterior (lat, lon, h, v_n, q_nb)."""
        return self.st.nav

    @property
    def sig_cols(self) -> dict[str, slice]:
        """Where the bias sigmas sit in ``Row.sig`` (navigation first, 9)."""
        out, k = {}, 9
        for b in ("gyro_bias", "accel_bias"):
            if self.layout.has(b):
                out[b] = slice(k, k + 3)
                k += 3
        return out

    def record_fields(self) -> dict:
        """run.json's estimator part: alignment, counters, events."""
        st = self.st
        counters = dict(st.counters) if st is not None else {}
        counters["gnss_before_alignment"] = self.gnss_before_alignment
        return {"aligned": st is not None, "alignment": st.align.method if st is not None else None,
                "counters": counters, "events": list(st.events) if st is not None else []}

    def idle(self) -> list[Row]:
        """Rows made off the critical path: none (the EKF's come with its stops)."""
        return []

    def push(self, s: Sample) -> list[Row]:
        """One sample of the time-ordered stream; returns the rows that became final."""
        if self._buf is not None:
            return self._push_unaligned(s)
        if isinstance(s, ImuSample):
            return self._imu(s)
        return self._fix(s)

    def finish(self) -> list[Row]:
        """The end of the stream: the last stop and the rows still held."""
        if self.st is None:
            return []
        out = self._stop([]) if self._pend_t else []
        out.append(self._held)
        self.st.finish(self._last_t)
        return out

    # ---- alignment
    def _push_unaligned(self, s: Sample) -> list[Row]:
        if not self._buf.add(s):
            return []
        b = self._buf.align()
        self._buf = None
        self._start(b)
        rows = []
        for k in range(b.align.k0 + 1, b.t.size):
            rows += self._imu(ImuSample(float(b.t[k]), b.gyro[k], b.accel[k]))
        late = self._early + [_sample_of(b.gnss, j) for j in np.flatnonzero(b.gnss.t > b.t[-1])]
        self._early = []
        for g in late:  # the fixes at or after the last buffered IMU sample
            rows += self._fix(g)
        return rows

    def _start(self, b: Buffered) -> None:
        cfg, k0 = self.cfg, b.align.k0
        dth, dvel, dt = increments_from_rates(b.t, b.gyro, b.accel, cfg.rate_integration)
        timing = StepTiming.from_dt(dt[k0 + 1:], cfg)
        self.st = ForwardStepper(b.align, self.layout, cfg, self.meta.lever_arm_b, timing,
                                 GateBook(cfg, b.t, dt, timing.gap_dt_s), keep_history=False)
        self._k = self._kprev = k0
        self._last_t, self._last_w, self._last_f = float(b.t[k0]), b.gyro[k0], b.accel[k0]
        self._pend_t: list[float] = []
        self._pend: list[tuple] = []
        # the epochs of np.arange(t0, t_end, interval): t0 + m * ((t0 + interval) - t0)
        t0 = float(b.t[k0])
        self._t_cov0, self._cov_step, self._m_cov = t0, (t0 + cfg.cov_output_interval_s) - t0, 1
        self._held = Row(float(b.t[k0]), self.st.nav.copy(), self.st.sigmas(), self.st.par.copy())
        first = (b.gnss.t >= b.t[k0]) & (b.gnss.t <= b.t[-1])
        self.gnss_before_alignment = int(np.sum(b.gnss.t < b.t[k0]))
        self._early = [_sample_of(b.gnss, j) for j in np.flatnonzero(first)]

    # ---- the stream
    def _imu(self, s: ImuSample) -> list[Row]:
        dth, dvel, dt = _increment(self._last_t, self._last_w, self._last_f, s,
                                   self.cfg.rate_integration == "trapezoid")
        out = []
        while self._early and self._early[0].t < s.t:  # buffered fixes, in stream order
            out += self._fix(self._early.pop(0))
        self._k += 1
        if dt > self.st.timing.gap_dt_s:
            self.st.book.gap_idx = np.append(self.st.book.gap_idx, self._k)
        self._last_t, self._last_w, self._last_f = s.t, s.gyro_b, s.accel_b
        self._pend_t.append(s.t)
        self._pend.append((dth, dvel, dt))
        due = [a for a in self.aids if a.due(s.t)]
        if s.t >= self._t_cov0 + self._m_cov * self._cov_step or due:
            while self._t_cov0 + self._m_cov * self._cov_step <= s.t:
                self._m_cov += 1
            out += self._stop([], due)
        return out

    def _fix(self, g: GnssSample) -> list[Row]:
        c = self.st.counters
        if int(g.quality) not in self.cfg.gnss_qualities:
            c["gnss_quality_skipped"] += 1
            return []
        has_v = bool(np.isfinite(g.vel_n).all()) and bool(self.cfg.use_gnss_velocity)
        fx = Fix(float(g.t), np.array(g.lla, float), np.array(g.vel_n, float),
                 np.array(g.pos_sigma_n, float), np.array(g.vel_sigma_n, float), has_v)
        return self._stop([fx])

    def _stop(self, fixes: list[Fix], aids: Sequence[TimedAid] = ()) -> list[Row]:
        """Propagate the pending samples and fuse at the last one."""
        st, out = self.st, []
        m = len(self._pend)
        if m:
            dth, dvel, dt = zip(*self._pend)  # row 0: the last sample already propagated
            inc = (np.vstack([np.zeros(3), *dth]), np.vstack([np.zeros(3), *dvel]),
                   np.array((0.0,) + dt))
            nav_o, sig_o = np.zeros((m + 1, 10)), np.zeros((m + 1, st.sig_idx.size))
            st.propagate(inc[0], inc[1], inc[2], 1, m + 1, nav_o, sig_o)
            out.append(self._held)
            par = st.par.copy()
            out += [Row(self._pend_t[i - 1], nav_o[i], sig_o[i], par) for i in range(1, m)]
            self._kprev = self._k
            self._pend_t, self._pend = [], []
        rec = st.epoch(self._kprev, self._last_t, fixes, aids)
        self._held = Row(self._last_t, st.nav.copy(), rec.sig, st.par.copy())
        return out


def _increment(t0: float, w0, f0, s: ImuSample, trapezoid: bool):
    """The increments of :func:`~slamnav.ins.mechanization.increments_from_rates` over
    (t0, s.t], one interval at a time (the same floating-point operations)."""
    dt = s.t - t0
    if trapezoid:
        return 0.5 * (s.gyro_b + w0) * dt, 0.5 * (s.accel_b + f0) * dt, dt
    return s.gyro_b * dt, s.accel_b * dt, dt


def _sample_of(g, j: int) -> GnssSample:
    return GnssSample(float(g.t[j]), g.lla[j], g.vel_n[j], g.pos_sigma_n[j], g.vel_sigma_n[j],
                      int(g.quality[j]))


def warm_up(config: SlamnavConfig, meta: FlightMeta, rate_hz: float = 100.0) -> None:
    """Run the live filter over a few seconds of a synthetic standstill (level, at the
    equator), so that the compiled kernels are loaded from numba's cache before the stream
    starts: their first call takes seconds, during which a socket would overflow."""
    ekf = LiveEkf(config, meta)
    f_b = np.array([0.0, 0.0, -9.78])
    lla = np.zeros(3)
    n = int((config.ekf.align_static_s + 3.0) * rate_hz)
    for k in range(n):
        t = k / rate_hz
        ekf.push(ImuSample(t, np.zeros(3), f_b))
        if k % int(rate_hz) == 0:
            ekf.push(GnssSample(t, lla, np.zeros(3), np.ones(3), np.full(3, 0.1), 1))
    ekf.finish()
