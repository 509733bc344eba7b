"""The graph problem built keyframe by keyframe from a live stream (the stepper's inputs).

The start is :func:`~slamnav.graph.problem.build_problem` on the buffered first seconds of the
stream (:class:`LiveProblem` takes that buffer as a FlightLog): tangent frame, initial
attitude, start-up priors, the first keyframes. Its keyframes up to the last one at a GNSS fix
are those of the offline problem (keyframe selection is causal but for the end of the log).
From there on each keyframe is made as ``build_problem`` makes it, from the samples since the
previous one:

- a fix at least ``keyframe_dt_s`` after the previous keyframe becomes one (with its GNSS
  factors); it is completed at the first IMU sample at or after it (the lever-arm velocity's
  rate sample, as offline);
- in an outage, a keyframe every ``keyframe_dt_s`` once the IMU is ``2 dt`` past the previous
  one (offline places them when the next fix shows the gap: the same epochs);
- the end of the stream: a last keyframe at the last IMU sample.

The preintegration (zero-order hold pieces of :func:`~slamnav.graph.keyframes.split_imu`),
the gravity refresh and the dead-reckoning pass (positions/velocities reset at fixes) are the
offline ones. Not available live: standstill factors after the start buffer, IMU saturation
weakening, ``unmodelled_imu_errors``, ``estimate_imu_scale_misalignment``, the GNSS latency,
aircraft sensors, landmarks (:func:`check_live_config`). Memory: the samples since the
previous keyframe.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from ..errors import ConfigError
from ..types import FlightLog, GnssFixes
from . import factors as fb
from .gnss import gnss_in_frame, reset_to_fix
from .imu import bias_to_gtsam, imu_factor, make_params, preintegrate
from .keyframes import _TOL, split_imu
from ..imu_belief import graph_belief
from .problem import _GRAVITY_REFRESH_M, _gnss_factors, build_problem
from .stepper import KeyframeInput

_UNSUPPORTED = ("unmodelled_imu_errors", "estimate_imu_scale_misalignment", "estimate_gnss_latency")


@dataclass(frozen=True, eq=False)
class Pieces:
    """A keyframe interval's constant-input pieces (zero-order hold): start times, lengths,
    the held rate (rad/s) and specific force (m/s^2), body FRD."""

    t0: np.ndarray
    dt: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray


def check_live_config(cfg) -> None:
    for name in _UNSUPPORTED:
        if getattr(cfg, name):
            raise ConfigError(f"graph.{name} is not available in a live run")
    if not cfg.earth_rotation:
        raise ConfigError("graph.earth_rotation = false (an ablation setting) is not available in a live run")


class LiveProblem:
    def __init__(self, prefix: FlightLog, cfg):
        check_live_config(cfg)
        self.cfg = cfg
        prob = build_problem(prefix, cfg)
        self.frame, self.arm = prob.frame, prob.lever_arm_b
        self.noise = graph_belief(prefix.meta.imu_noise, cfg)
        self.counters = dict(prob.counters)
        self.events, self.warnings, self.standstills = prob.events, prob.warnings, prob.standstills
        # the last keyframe at a fix clear of the buffer's end (the end rules of the offline
        # keyframe selection)
        clear = (prob.fix_at_kf >= 0) & (prob.kf_t < prefix.imu.t[-1] - 2.0 * cfg.keyframe_dt_s)
        if not clear.any():
            raise ConfigError("the live start buffer holds no keyframe at a GNSS fix")
        self.k = int(np.flatnonzero(clear)[-1])  #: the last keyframe made
        n_fix = int(np.sum(prob.fix_at_kf[:self.k + 1] >= 0))
        n_vel = sum(1 for r in prob.gnss_records if r.kind == "vel" and r.k <= self.k)
        self.counters.update(keyframes=self.k + 1, imu_factors=self.k, gnss_factors=n_fix,
                             gnss_velocity_factors=n_vel, gnss_fixes_unused=int(
                                 np.sum(prob.gnss.t <= prob.kf_t[self.k] + _TOL)) - n_fix)
        self.t_last = float(prob.kf_t[self.k])
        self._start = prob
        self._state = gtsam.NavState(gtsam.Rot3(prob.init_R[self.k]), prob.init_p[self.k],
                                     prob.init_v[self.k])
        self._g_at = prob.init_p[0].copy()
        for k in range(1, self.k + 1):
            if np.linalg.norm(prob.init_p[k - 1] - self._g_at) > _GRAVITY_REFRESH_M:
                self._g_at = prob.init_p[k - 1].copy()
        self._params = self._make_params()
        g = prob.gnss
        jl = int(np.searchsorted(g.t, self.t_last + _TOL, side="right") - 1)
        self._prev_fix = (float(g.t[jl]), g.p_ant_n0[jl].copy())
        imu = self._imu0 = prefix.imu
        i0 = int(np.searchsorted(imu.t, self.t_last + _TOL, side="right") - 1)
        i1 = int(np.searchsorted(imu.t, self.t_last + _TOL, side="right"))
        self._t = [float(x) for x in imu.t[i0:i1]]  # the held sample at or before t_last
        self._w, self._f = list(imu.gyro[i0:i1]), list(imu.accel[i0:i1])
        #: per keyframe: the IMU pieces of the interval ending there, for the output between
        #: keyframes (taken by the caller)
        self.intervals: dict = {}
        #: the last fix that made no keyframe (GnssN0 of one fix) and the fix before it
        self._unused = None
        self._pending = None  #: a fix keyframe waiting for its rate sample (GnssN0 of one fix)
        self._rest = (imu.t[i1:], imu.gyro[i1:], imu.accel[i1:], g, g.t > self.t_last + _TOL)

    def start(self) -> list[KeyframeInput]:
        """The start buffer's keyframes, then those of its samples after them."""
        from .incremental import keyframe_inputs
        prob = self._start
        out = [kf for kf in keyframe_inputs(prob, self.cfg.use_gnss_velocity) if kf.k <= self.k]
        seg, imu = prob.seg, self._imu0
        for k in range(1, self.k + 1):
            a, b = int(seg.start[k - 1]), int(seg.start[k])
            smp = seg.sample[a:b]
            self.intervals[k] = Pieces(seg.t0[a:b], seg.dt[a:b], imu.gyro[smp], imu.accel[smp])
        t, w, f, g, later = self._rest
        self._imu0 = None
        self._start = self._rest = None
        fixes = list(np.flatnonzero(later))
        for i in range(t.size):
            while fixes and g.t[fixes[0]] < t[i]:
                out += self._fix(_one(g, fixes.pop(0)))
            out += self.imu(float(t[i]), w[i], f[i])
        for j in fixes:
            out += self._fix(_one(g, j))
        return out

    @property
    def waiting(self) -> bool:
        """A fix keyframe waits for its rate sample (made at the next IMU sample)."""
        return self._pending is not None

    def fix(self, t: float, lla, pos_sigma_n, vel_n, vel_sigma_n, quality: int) -> list[KeyframeInput]:
        """A GNSS fix of the stream (time-ordered with the IMU samples)."""
        fx = GnssFixes(np.array([t]), np.array([lla], float), np.array([pos_sigma_n], float),
                       np.array([vel_n], float), np.array([vel_sigma_n], float),
                       np.array([quality], dtype=np.int64))
        return self._fix(gnss_in_frame(fx, self.frame))

    def _fix(self, g) -> list[KeyframeInput]:
        t = float(g.t[0])
        out, used = [], False
        if self._pending is None and t > self.t_last + _TOL:
            out = self._fill(t)
            if t - self.t_last >= self.cfg.keyframe_dt_s * (1.0 - 1e-6):
                used, self._pending = True, g
                if self._t[-1] >= t:  # its rate sample is here
                    out.append(self._keyframe(t, g))
        if not used:
            self.counters["gnss_fixes_unused"] = self.counters.get("gnss_fixes_unused", 0) + 1
            self._unused = (g, self._prev_fix)  # the fix, and the one before it
            self._prev_fix = (t, g.p_ant_n0[0].copy())
        return out

    def imu(self, t: float, gyro_b, accel_b) -> list[KeyframeInput]:
        """An IMU sample of the stream."""
        self._t.append(float(t))
        self._w.append(np.asarray(gyro_b, float))
        self._f.append(np.asarray(accel_b, float))
        if self._pending is not None:
            g = self._pending
            return [self._keyframe(float(g.t[0]), g)]
        dt = self.cfg.keyframe_dt_s
        if t - self.t_last >= 2.0 * dt - _TOL:  # an outage: the grid keyframe the next fix
            return [self._keyframe(self.t_last + dt, None)]  # would place
        return []

    def finish(self) -> list[KeyframeInput]:
        """The end of the stream: a fix keyframe still waiting (rate sample: the last one),
        then a last keyframe at the last IMU sample."""
        out = [self._keyframe(float(self._pending.t[0]), self._pending)] if self._pending is not None else []
        t_end = self._t[-1]
        out += self._fill(t_end)
        if t_end - self.t_last > _TOL:  # with a fix at that time (offline: fix_at_keyframes)
            g, before = self._unused or (None, None)
            at_end = g is not None and abs(float(g.t[0]) - t_end) <= _TOL
            if at_end:
                self.counters["gnss_fixes_unused"] -= 1
                self._prev_fix = before
            out.append(self._keyframe(t_end, g if at_end else None))
        return out

    def _fill(self, t: float) -> list[KeyframeInput]:
        dt, out = self.cfg.keyframe_dt_s, []
        while t - self.t_last >= 2.0 * dt - _TOL:
            out.append(self._keyframe(self.t_last + dt, None))
        return out

    def _keyframe(self, t_k: float, g) -> KeyframeInput:
        """Keyframe ``k + 1`` at ``t_k`` (with fix ``g``): preintegration from the previous one,
        the dead-reckoning state, the factors."""
        self._pending = None
        k, cfg = self.k + 1, self.cfg
        ts = np.array(self._t)
        seg = split_imu(ts, np.array([self.t_last, t_k]))
        smp = seg.sample
        if np.linalg.norm(self._state.position() - self._g_at) > _GRAVITY_REFRESH_M:
            self._g_at = self._state.position().copy()
            self._params = self._make_params()
        w, f = np.array(self._w), np.array(self._f)
        pim = preintegrate(self._params, bias_to_gtsam(np.zeros(3), np.zeros(3)), f[smp], w[smp], seg.dt)
        st = pim.predict(self._state, bias_to_gtsam(np.zeros(3), np.zeros(3)))
        R, p, v = st.attitude().matrix(), st.position(), st.velocity()
        facs, recs, fix_p, fix_v = [imu_factor(k - 1, k, pim)], (), None, None
        if g is not None:
            i = min(int(np.searchsorted(ts, t_k)), ts.size - 1)  # the rate sample (offline's)
            v_arm = self._arm_velocity(R, w[i])
            fix_p = g.p_ant_n0[0]
            if g.has_vel[0] and cfg.use_gnss_velocity:
                fix_v = g.v_ant_n0[0]
            p, v = reset_to_fix(R, v, t_k, fix_p, self.arm, None if fix_v is None else fix_v - v_arm,
                                self._prev_fix)
            recs = tuple(_gnss_factors(k, 0, g, self.arm, v_arm, cfg, None))
            facs += [r.factor for r in recs]
            self._prev_fix = (t_k, g.p_ant_n0[0].copy())
            self._count(len(recs))
            st = gtsam.NavState(gtsam.Rot3(R), p, v)
        self.counters["keyframes"] = self.counters.get("keyframes", 0) + 1
        self.counters["imu_factors"] = self.counters.get("imu_factors", 0) + 1
        self.intervals[k] = Pieces(seg.t0, seg.dt, w[smp], f[smp])
        self._state, self.k, self.t_last = st, k, float(t_k)
        keep = int(np.searchsorted(ts, t_k + _TOL, side="right") - 1)  # the sample held at t_k
        self._t, self._w, self._f = self._t[keep:], self._w[keep:], self._f[keep:]
        return KeyframeInput(k=k, t=float(t_k), factors=facs, pim=pim, fix_p_ant_n0=fix_p,
                             fix_v_ant_n0=fix_v, records=recs)

    def _arm_velocity(self, R: np.ndarray, gyro_b: np.ndarray) -> np.ndarray:
        if not np.any(self.arm != 0.0):
            return np.zeros(3)
        return fb.lever_arm_velocity_n0(R, gyro_b - R.T @ self.frame.omega_ie_n0, self.arm)

    def _count(self, n_recs: int) -> None:
        c = self.counters
        c["gnss_factors"] = c.get("gnss_factors", 0) + 1
        c["gnss_velocity_factors"] = c.get("gnss_velocity_factors", 0) + n_recs - 1

    def _make_params(self):
        return make_params(self.noise, self.frame.gravity_n0(self._g_at), self.frame.omega_ie_n0,
                           self.cfg.integration_sigma)


def _one(g, j: int):
    """Fix ``j`` of a GnssN0 as a GnssN0 of one fix."""
    return type(g)(**{name: getattr(g, name)[j:j + 1] for name in
                      ("t", "p_ant_n0", "pos_cov_n0", "v_ant_n0", "vel_cov_n0", "has_vel", "v_ned")})
