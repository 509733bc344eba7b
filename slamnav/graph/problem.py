"""The navigation part of the factor graph built from a FlightLog (without truth).

Per keyframe ``k`` the problem holds the factors that become available at its time (causal order):
start-up priors at k = 0, the ``CombinedImuFactor`` from k-1 to k (with
``estimate_imu_scale_misalignment``: an ``ImuFactor`` plus the factors of :mod:`.imu_calibration`,
``b`` then being the interval's effective bias), and the GNSS position (``GPSFactorArm``) and
velocity (``PriorFactorVector``) factors of the fix at k. Initial values
come from a causal dead-reckoning pass (preintegrated IMU from the previous state with zero bias,
position/velocity reset to the GNSS fix where there is one), so online solvers may use them too;
with the aircraft sensors, the keyframes without a fix are placed from the air data instead
(compass heading, baro height, airspeed + the wind learnt at the fixes: :mod:`.air_initial`,
causal too).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import gtsam
import numpy as np

from .. import frames
from ..errors import EstimatorError
from ..imu_belief import ImuBelief, graph_belief
from ..ins.gnss_timing import time_tag_jumps, time_tag_warning
from ..ins.saturation import ImuRange, Saturation, detect_saturation, warning_text
from ..types import FlightLog, VehicleSpec
from . import alignment, factors as fb, imu_calibration as ic, latency as lat
from ..config.graph import GraphConfig
from .gnss import (GnssN0, acceleration_near, displacement_velocity, fix_at_keyframes,
                   gnss_in_frame, reset_to_fix, velocity_near)
from .imu import (bias_to_gtsam, imu_factor, imu_factor_const_bias, make_params, preintegrate,
                  preintegrate_const_bias, saturation_white_var, unmodelled_bias_var)
from .keyframes import ImuSegments, select_keyframes, split_imu
from .nhc_factors import nhc_factors
from .standstill_factors import standstill_factors
from .tangent import TangentFrame

log_ = logging.getLogger(__name__)

_DEADBAND_SIGMAS = 3.0  # input changes within this many noise sigmas are not counted
_GRAVITY_REFRESH_M = 100.0  # recompute the gravity vector after moving this far (15 urad)
_PROGRESS_STEP = 100  # keyframes between two progress reports


@dataclass(frozen=True)
class GnssFactorRecord:
    """What a GNSS factor measured, for residual/kernel-weight diagnostics."""

    k: int
    fix: int
    kind: str  #: "pos" | "vel"
    z_n0: np.ndarray  #: measured (antenna position, or body velocity after the arm term)
    cov_n0: np.ndarray
    factor: object = None  #: the gtsam factor in ``GraphProblem.factors[k]``
    latency_key: int | None = None  #: the fix's latency variable (:mod:`.latency`), if estimated


@dataclass(eq=False)
class GraphProblem:
    frame: TangentFrame
    kf_t: np.ndarray
    seg: ImuSegments
    gnss: GnssN0
    fix_at_kf: np.ndarray
    lever_arm_b: np.ndarray
    factors: list  #: per keyframe: list of gtsam factors
    pims: list  #: (K-1) preintegrations (about zero bias)
    init_R: np.ndarray  #: (K, 3, 3) R_n0b
    init_p: np.ndarray  #: (K, 3)
    init_v: np.ndarray  #: (K, 3)
    gnss_records: list[GnssFactorRecord] = field(default_factory=list)
    counters: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    #: per keyframe: initial values of variables other than x, v, b first used by its factors
    #: (the scale/misalignment vector k when it is estimated, air data, latencies)
    extra_values: list = field(default_factory=list)
    #: (t_start, t_end) of the standstills given zero-velocity / zero-motion factors
    standstills: tuple = ()
    #: one-line warnings for run.json (IMU saturation, GNSS time tags)
    warnings: list = field(default_factory=list)
    #: per fix of ``gnss``: its latency segment (:mod:`.latency`), when the latency is estimated
    latency_segments: np.ndarray | None = None
    #: the aircraft-sensor factors (:class:`~.aircraft_factors.AirRecord`), for the batch's gate
    aircraft_records: list = field(default_factory=list)
    #: chi-square probability of that gate (``aircraft.gate_probability``; 0: no gate)
    aircraft_gate_probability: float = 0.0

    @property
    def n(self) -> int:
        return int(self.kf_t.size)

    def initial_values(self, k0: int = 0, k1: int | None = None) -> gtsam.Values:
        from .keys import B, V, X
        vals = gtsam.Values()
        zero = bias_to_gtsam(np.zeros(3), np.zeros(3))
        for k in range(k0, self.n if k1 is None else k1):
            vals.insert(X(k), gtsam.Pose3(gtsam.Rot3(self.init_R[k]), self.init_p[k]))
            vals.insert(V(k), self.init_v[k])
            vals.insert(B(k), zero)
            if self.extra_values:
                vals.insert(self.extra_values[k])
        return vals


def _start_velocity(g: GnssN0, t0: float) -> np.ndarray | None:
    v0 = velocity_near(g, t0)
    return v0 if v0 is not None else displacement_velocity(g, t0)


def _initial_attitude(log: FlightLog, g: GnssN0, frame: TangentFrame, t0: float,
                      cfg: GraphConfig) -> tuple[np.ndarray, bool]:
    """R_n0b at t0 from levelling + GNSS track; returns (R, yaw_known)."""
    imu = log.imu
    m = (imu.t >= t0) & (imu.t <= t0 + 0.5)
    f_b = imu.accel[m].mean(axis=0) if m.any() else imu.accel[0]
    p0 = g.p_ant_n0[int(np.argmin(np.abs(g.t - t0)))]
    R_n0n = frame.R_n0n(frame.to_lla(p0))
    g_n = R_n0n.T @ frame.gravity_n0(p0)
    a_n = R_n0n.T @ acceleration_near(g, t0)
    v0 = _start_velocity(g, t0)
    yaw = alignment.track_yaw(R_n0n.T @ v0) if v0 is not None else None
    roll, pitch = alignment.level(f_b, a_n - g_n, 0.0 if yaw is None else yaw)
    R_nb = frames.euler_to_dcm(np.array([roll, pitch, 0.0 if yaw is None else yaw]))
    return R_n0n @ R_nb, yaw is not None


def interval_means(log: FlightLog, seg: ImuSegments) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per keyframe interval: its length T (s) and the time-weighted mean gyro (rad/s) and
    specific force (m/s^2), body FRD, of the zero-order-hold pieces."""
    starts = seg.start[:-1]
    T = np.add.reduceat(seg.dt, starts)
    w = seg.dt[:, None]
    w_mean = np.add.reduceat(log.imu.gyro[seg.sample] * w, starts) / T[:, None]
    f_mean = np.add.reduceat(log.imu.accel[seg.sample] * w, starts) / T[:, None]
    return T, w_mean, f_mean


def _accelerations(log: FlightLog, seg: ImuSegments, frame: TangentFrame, Rs: np.ndarray,
                   ps: np.ndarray) -> np.ndarray:
    """(K, 3) acceleration in n0 at each keyframe: the mean specific force of the interval
    ending there (the first interval for k = 0) at the initial attitude, plus gravity (the
    Coriolis term, ~1e-4 of the speed, left out)."""
    _, _, f_mean = interval_means(log, seg)
    f_k = np.vstack([f_mean[:1], f_mean])
    return np.array([R @ f + frame.gravity_n0(p) for R, f, p in zip(Rs, f_k, ps)])


def _gnss_factors(k: int, j: int, g: GnssN0, arm: np.ndarray, v_arm: np.ndarray, cfg: GraphConfig,
                  a_n0: np.ndarray | None, s: int = 0) -> list[GnssFactorRecord]:
    """The position (and velocity) factor of fix ``j`` at keyframe ``k``, with the latency
    variable ``D(s)`` of its segment (:mod:`.latency`) when ``a_n0`` (the keyframe's
    acceleration) is given."""
    kern = (cfg.gnss_robust, cfg.gnss_robust_k)
    dk = lat.D(s) if a_n0 is not None else None
    if a_n0 is not None:
        f = lat.latency_position_factor(k, g.p_ant_n0[j], fb.robust(fb.gaussian(g.pos_cov_n0[j]), *kern), arm, s)
    else:
        f = fb.gnss_position_factor(k, g.p_ant_n0[j], g.pos_cov_n0[j], arm, *kern)
    out = [GnssFactorRecord(k, j, "pos", g.p_ant_n0[j], g.pos_cov_n0[j], f, dk)]
    if g.has_vel[j] and cfg.use_gnss_velocity:
        z = g.v_ant_n0[j] - v_arm
        if a_n0 is not None:
            f = lat.latency_velocity_factor(k, z, fb.robust(fb.gaussian(g.vel_cov_n0[j]), *kern), a_n0, s)
        else:
            f = fb.gnss_velocity_factor(k, g.v_ant_n0[j], g.vel_cov_n0[j], v_arm, *kern)
        out.append(GnssFactorRecord(k, j, "vel", z, g.vel_cov_n0[j], f, dk))
    return out


def _fault_warnings(sat, gfix, imu_t: np.ndarray, counters: dict) -> list[str]:
    """IMU saturation and GNSS time-tag jumps: counted in ``counters``, logged, returned as
    one-line warnings."""
    jumps = time_tag_jumps(gfix)
    counters["imu_saturated_samples"] = sat.count
    counters["gnss_time_jumps"] = int(jumps.t.size)
    warnings = [w for w in (warning_text(sat, imu_t) if sat.count else None,
                            time_tag_warning(jumps)) if w]
    for w in warnings:
        log_.warning("%s", w)
    return warnings


def unmodelled_bias_densities(log: FlightLog, seg: ImuSegments, belief: ImuBelief,
                              cfg: GraphConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """Extra bias random-walk variance densities per keyframe interval ((K-1, 3) gyro
    (rad/s)^2/s, accel (m/s^2)^2/s), or None when ``cfg.unmodelled_imu_errors`` is off.

    The scale factors and misalignments the graph does not estimate make the effective bias
    ``b + (S + M) u`` move when the input ``u`` (rate, specific force) changes. The factor of
    interval k-1 -> k carries the variance of the change between the mean inputs of intervals
    k-2 and k-1 (known when it is added: causal, one interval late), as a density over its
    length. Magnitudes: the belief's scale and misalignment sigmas (:func:`graph_belief`). Changes
    within 3 sigma of the white noise of the two means (ARW, VRW) are not counted: the noise
    alone would otherwise widen the random walk everywhere (2x the tactical spec's density)."""
    if not cfg.unmodelled_imu_errors:
        return None
    T, w_mean, f_mean = interval_means(log, seg)
    # white noise of the difference of two interval means, 3-sigma: not an input change
    pair = np.sqrt(1.0 / T[1:] + 1.0 / T[:-1])
    vg = unmodelled_bias_var(w_mean, belief.gyro_scale_sigma, belief.gyro_misalign_sigma,
                             _DEADBAND_SIGMAS * belief.gyro_arw * pair)
    va = unmodelled_bias_var(f_mean, belief.accel_scale_sigma, belief.accel_misalign_sigma,
                             _DEADBAND_SIGMAS * belief.accel_vrw * pair)

    def lagged(v):  # interval k-1 carries the change into interval k-1 (row k-1 of v)
        return np.vstack([np.zeros((1, 3)), v[:-1]]) / T[:, None]

    return lagged(vg), lagged(va)


def _calibration_factors(log: FlightLog, seg: ImuSegments, kf_t: np.ndarray, belief: ImuBelief,
                         facs: list) -> list:
    """Factors of the estimated scale factors / misalignments (:mod:`.imu_calibration`) appended to
    ``facs`` per keyframe (the start-up bias prior among them); returns the per-keyframe initial
    values of the ``k`` chain."""
    T, w_mean, f_mean = interval_means(log, seg)
    # the last keyframe has no interval of its own: it keeps the last interval's input
    w_mean, f_mean, T = np.vstack([w_mean, w_mean[-1:]]), np.vstack([f_mean, f_mean[-1:]]), np.r_[T, T[-1]]
    U = [ic.input_matrix(f, w) for f, w in zip(f_mean, w_mean)]
    sig_k = ic.kappa_sigmas(belief.gyro_scale_sigma, belief.gyro_misalign_sigma,
                            belief.accel_scale_sigma, belief.accel_misalign_sigma)
    sba, sbg = belief.accel_bias_prior_sigma, belief.gyro_bias_prior_sigma
    seg_j = np.floor((kf_t - kf_t[0]) / ic.SEGMENT_S + 1e-9).astype(int)
    lin = ic.zero_point(len(facs), int(seg_j[-1]) + 1)
    facs[0].append(ic.kappa_prior(sig_k))
    facs[0].append(ic.start_bias_prior(U[0], np.r_[np.full(3, max(sba, 1e-9)), np.full(3, max(sbg, 1e-12))], lin))
    values = []
    for k in range(len(facs)):
        j = int(seg_j[k])
        v = gtsam.Values()
        if k == 0 or j != seg_j[k - 1]:
            v.insert(ic.KAPPA(j), np.zeros(ic.KAPPA_DIM))
            if k > 0:
                facs[k].append(ic.kappa_between(j, sig_k, ic.SEGMENT_S))
        if k > 0:  # the random walk between the two intervals' midpoints
            facs[k].append(ic.bias_step_factor(k, U[k - 1], U[k], int(seg_j[k - 1]),
                                               ic.bias_step_sigmas(belief, 0.5 * (T[k - 1] + T[k])), lin))
        values.append(v)
    return values


def _add_aircraft(log, aircraft, cfg, kf_t, frame, ps, seg, facs, extra_values, counters):
    """Append the aircraft-sensor factors to ``facs``; returns the per-keyframe extra values and
    the factors' records (:class:`~.aircraft_factors.AirRecord`). A window factor reaches back
    from its last sample's keyframe to its anchor (up to a window and a keyframe interval), so
    the windows are kept within half the fixed-lag smoother's lag less a keyframe interval:
    the anchor is still in the smoother when the factor comes."""
    from .aircraft_factors import aircraft_factors
    max_window = max(0.5 * (cfg.fixed_lag_s - cfg.keyframe_dt_s), 1e-3)
    air = aircraft_factors(log, aircraft, kf_t, frame, ps, seg, max_window)
    for k, fl in enumerate(air.factors):
        facs[k].extend(fl)
    if any(v.size() for v in air.values):
        extra_values = extra_values or [gtsam.Values() for _ in range(kf_t.size)]
        for k, v in enumerate(air.values):
            extra_values[k].insert(v)
    counters.update(air.counters)
    return extra_values, air.records


@dataclass(frozen=True, eq=False)
class ProblemSetup:
    """What the assembly steps of :func:`build_problem` share: the fixes inside the IMU span in
    the tangent frame, the keyframes and their IMU pieces, the IMU belief, the saturated samples
    and the unmodelled-error densities."""

    log: FlightLog
    cfg: GraphConfig
    gfix: object  #: the log's fixes inside the IMU span (:class:`~slamnav.types.GnssLog`)
    frame: TangentFrame
    g: GnssN0
    kf_t: np.ndarray
    seg: ImuSegments
    fix: np.ndarray  #: per keyframe: its fix index in ``g`` (-1: none)
    belief: ImuBelief
    lever_arm_b: np.ndarray
    sat: Saturation
    unmodelled: tuple[np.ndarray, np.ndarray] | None  #: :func:`unmodelled_bias_densities`
    kf_sample: np.ndarray  #: per keyframe: the IMU sample whose gyro gives the arm's velocity

    @property
    def K(self) -> int:
        return int(self.kf_t.size)

    @property
    def t0(self) -> float:
        return float(self.g.t[0])

    @property
    def calib(self) -> bool:
        return bool(self.cfg.estimate_imu_scale_misalignment)

    @property
    def has_arm(self) -> bool:
        return bool(np.any(self.lever_arm_b != 0.0))


@dataclass(frozen=True, eq=False)
class InitialPath:
    """The causal dead-reckoning pass: per keyframe R_n0b, p_n0, v_n0 (arrays, filled in place by
    :func:`~.air_initial.air_initial_values` with the aircraft sensors) and the (K-1)
    preintegrations about zero bias."""

    R_n0b: np.ndarray  #: (K, 3, 3)
    p_n0: np.ndarray  #: (K, 3)
    v_n0: np.ndarray  #: (K, 3)
    pims: list


@dataclass(frozen=True, eq=False)
class _Gravity:
    """The gravity vector at ``at`` and the preintegration parameters made with it."""

    at: np.ndarray
    g_n0: np.ndarray
    params: object


def _setup(log: FlightLog, cfg: GraphConfig, extra_keyframes: np.ndarray | None) -> ProblemSetup:
    """The fixes inside the IMU span, the tangent frame at the first, keyframes and IMU pieces."""
    if log.gnss is None or len(log.gnss) == 0:
        raise EstimatorError("the factor graph needs GNSS fixes to anchor its start (none in the log)")
    imu = log.imu
    inside = (log.gnss.t >= imu.t[0]) & (log.gnss.t <= imu.t[-1])
    if not inside.any():
        raise EstimatorError("no GNSS fix inside the IMU time span")
    gfix = log.gnss.select(inside)
    frame = TangentFrame(gfix.lla[0])
    g = gnss_in_frame(gfix, frame)
    kf_t = select_keyframes(float(g.t[0]), float(imu.t[-1]), cfg.keyframe_dt_s, g.t, extra_keyframes)
    if kf_t.size < 2:
        raise EstimatorError("flight too short for a factor graph (fewer than 2 keyframes)")
    seg = split_imu(imu.t, kf_t)
    belief = graph_belief(log.meta.imu_noise, cfg)
    return ProblemSetup(
        log=log, cfg=cfg, gfix=gfix, frame=frame, g=g, kf_t=kf_t, seg=seg,
        fix=fix_at_keyframes(g.t, kf_t), belief=belief,
        lever_arm_b=np.asarray(log.meta.lever_arm_b, float),
        sat=detect_saturation(imu.gyro, imu.accel, ImuRange.from_extra(log.meta.extra)),
        unmodelled=unmodelled_bias_densities(log, seg, belief, cfg),
        kf_sample=np.clip(np.searchsorted(imu.t, kf_t), 0, len(imu) - 1))


def _arm_velocity(s: ProblemSetup, k: int, R_n0b: np.ndarray) -> np.ndarray:
    """The antenna's velocity relative to the body origin at keyframe ``k`` (n0)."""
    if not s.has_arm:
        return np.zeros(3)
    w_nb_b = s.log.imu.gyro[int(s.kf_sample[k])] - R_n0b.T @ s.frame.omega_ie_n0
    return fb.lever_arm_velocity_n0(R_n0b, w_nb_b, s.lever_arm_b)


def _preint_omega(s: ProblemSetup) -> np.ndarray:
    """The Earth rate the preintegration removes (n0): zero only in the ablation's
    ``graph.earth_rotation = false``."""
    return s.frame.omega_ie_n0 if s.cfg.earth_rotation else np.zeros(3)


def _gravity_params(s: ProblemSetup, p_n0: np.ndarray, current: _Gravity | None) -> _Gravity:
    """``current`` while within :data:`_GRAVITY_REFRESH_M` of where it was made, else new
    parameters (one object per gravity vector, shared by the intervals that use it)."""
    if current is None or np.linalg.norm(p_n0 - current.at) > _GRAVITY_REFRESH_M:
        g_n0 = s.frame.gravity_n0(p_n0)
        return _Gravity(p_n0.copy(), g_n0, make_params(s.belief, g_n0, _preint_omega(s),
                                                        s.cfg.integration_sigma))
    return current


def _interval_pim(s: ProblemSetup, k: int, grav: _Gravity):
    """The preintegration (about zero bias) of interval k-1 -> k, with parameters weakened where
    the interval has unmodelled-error density or saturated samples."""
    sl = slice(s.seg.start[k - 1], s.seg.start[k])
    smp = s.seg.sample[sl]
    q_g = saturation_white_var(s.seg.dt[sl], s.sat.gyro[smp], s.sat.gyro_rail)
    q_a = saturation_white_var(s.seg.dt[sl], s.sat.accel[smp], s.sat.accel_rail)
    extra = s.unmodelled
    ex = extra is not None and (extra[0][k - 1].any() or extra[1][k - 1].any())
    params = grav.params
    if ex or q_g > 0 or q_a > 0:  # weakened: unmodelled errors, saturated samples
        params = make_params(s.belief, grav.g_n0, _preint_omega(s), s.cfg.integration_sigma,
                             extra[0][k - 1] if ex else None, extra[1][k - 1] if ex else None,
                             q_g, q_a)
    integrate = preintegrate_const_bias if s.calib else preintegrate
    imu = s.log.imu
    return integrate(params, bias_to_gtsam(np.zeros(3), np.zeros(3)), imu.accel[smp],
                     imu.gyro[smp], s.seg.dt[sl])


def _reset_to_fix(s: ProblemSetup, k: int, state: gtsam.NavState):
    """(R, p, v, state) at keyframe ``k``: the dead-reckoned state, its position (and velocity:
    the fix's, else the causal mean since the previous fix) reset to the fix where there is one."""
    R, p, v = state.attitude().matrix(), state.position(), state.velocity()
    j, g = s.fix[k], s.g
    if j < 0:
        return R, p, v, state
    v_fix = (g.v_ant_n0[j] - _arm_velocity(s, k, R)
             if g.has_vel[j] and s.cfg.use_gnss_velocity else None)
    prev = (float(g.t[j - 1]), g.p_ant_n0[j - 1]) if j > 0 else None
    p, v = reset_to_fix(R, v, float(g.t[j]), g.p_ant_n0[j], s.lever_arm_b, v_fix, prev)
    return R, p, v, gtsam.NavState(gtsam.Rot3(R), p, v)


def _dead_reckon(s: ProblemSetup, R_start: np.ndarray, progress_task) -> InitialPath:
    """The causal dead-reckoning pass from ``R_start`` at the first fix (see the module doc)."""
    K, g = s.K, s.g
    Rs, ps, vs = np.empty((K, 3, 3)), np.empty((K, 3)), np.empty((K, 3))
    Rs[0] = R_start
    ps[0] = g.p_ant_n0[s.fix[0]] - R_start @ s.lever_arm_b
    v0 = _start_velocity(g, s.t0)
    vs[0] = (v0 - _arm_velocity(s, 0, R_start)) if v0 is not None else np.zeros(3)
    pims = []
    grav = None
    zero = bias_to_gtsam(np.zeros(3), np.zeros(3))
    state = gtsam.NavState(gtsam.Rot3(Rs[0]), ps[0], vs[0])
    for k in range(1, K):
        grav = _gravity_params(s, ps[k - 1], grav)
        pim = _interval_pim(s, k, grav)
        pims.append(pim)
        Rs[k], ps[k], vs[k], state = _reset_to_fix(s, k, pim.predict(state, zero))
        if progress_task is not None and k % _PROGRESS_STEP == 0:
            progress_task.advance(_PROGRESS_STEP)
    if progress_task is not None:  # the last partial step: K - 1 intervals in all
        progress_task.advance((K - 1) % _PROGRESS_STEP)
    return InitialPath(Rs, ps, vs, pims)


def _track_heading_start(s: ProblemSetup, path: InitialPath, R0: np.ndarray) -> np.ndarray | None:
    """``R0`` rotated about down so that the dead-reckoned heading matches the GNSS track at the
    first keyframe with a usable one; None without such a keyframe."""
    for k in range(s.K):
        j = s.fix[k]
        if j >= 0 and s.g.has_vel[j]:
            p_ant = s.g.p_ant_n0[j]
            yaw = alignment.track_yaw(s.frame.R_n0n(s.frame.to_lla(p_ant)).T @ s.g.v_ant_n0[j])
            if yaw is not None:
                R = path.R_n0b[k]
                yaw_dr = math.atan2(R[1, 0], R[0, 0])
                return frames.euler_to_dcm(np.array([0.0, 0.0, yaw - yaw_dr])) @ R0
    return None


def _initial_path(s: ProblemSetup, progress_task) -> tuple[InitialPath, bool]:
    """The dead-reckoning pass from the levelled start; without a GNSS track there, a second
    pass from the heading of the first track. Returns (path, yaw_known)."""
    R0, yaw_known = _initial_attitude(s.log, s.g, s.frame, s.t0, s.cfg)
    if progress_task is not None:
        progress_task.set_total(s.K - 1)
    path = _dead_reckon(s, R0, progress_task)
    if yaw_known:
        return path, True
    R0 = _track_heading_start(s, path, R0)
    if R0 is None:
        return path, False
    if progress_task is not None:  # a second pass from the corrected heading
        progress_task.set_total(2 * (s.K - 1))
    return _dead_reckon(s, R0, progress_task), True


def _start_priors(s: ProblemSetup, path: InitialPath, yaw_known: bool, facs: list) -> list:
    """The start-up pose, velocity and bias priors appended to ``facs[0]`` (the bias prior on
    the slow bias with the estimated scale factors / misalignments, whose factors come too);
    returns the per-keyframe extra initial values (empty without calibration)."""
    cfg = s.cfg
    tilt = math.radians(cfg.prior_tilt_sigma_deg)
    yaw_sig = math.radians(cfg.prior_yaw_sigma_deg) if yaw_known else math.radians(90.0)
    R_n0n0 = s.frame.R_n0n(s.frame.to_lla(path.p_n0[0]))
    att_cov = R_n0n0 @ np.diag([tilt**2, tilt**2, yaw_sig**2]) @ R_n0n0.T
    pos_cov = np.eye(3) * 100.0**2  # loose: the GNSS factor at k = 0 carries the position
    pose0 = gtsam.Pose3(gtsam.Rot3(path.R_n0b[0]), path.p_n0[0])
    facs[0].append(fb.pose_prior_factor(0, pose0, att_cov, pos_cov))
    has_v0 = s.fix[0] >= 0 and s.g.has_vel[s.fix[0]] and cfg.use_gnss_velocity
    vsig = 10.0 * cfg.prior_vel_sigma_mps if has_v0 else cfg.prior_vel_sigma_mps
    facs[0].append(fb.velocity_prior_factor(0, path.v_n0[0], np.eye(3) * vsig**2))
    # start-up bias prior: the whole bias (turn-on and in-run); its random walk too (graph_belief)
    if s.calib:
        return _calibration_factors(s.log, s.seg, s.kf_t, s.belief, facs)
    facs[0].append(fb.bias_prior_factor(0, bias_to_gtsam(np.zeros(3), np.zeros(3)),
                                        s.belief.accel_bias_prior_sigma,
                                        s.belief.gyro_bias_prior_sigma))
    return []


def _latency_priors(s: ProblemSetup, latency_breaks: tuple[float, ...], facs: list,
                    extra_values: list) -> tuple[np.ndarray | None, list]:
    """With ``cfg.estimate_gnss_latency``: each fix's latency segment (:mod:`.latency`), the
    segments' variables and priors at keyframe 0. Returns (segments or None, extra values)."""
    if not s.cfg.estimate_gnss_latency:
        return None, extra_values
    lat_seg = lat.fix_segments(s.g.t, s.cfg.gnss_latency_segment_s,
                               np.r_[time_tag_jumps(s.gfix).t, np.asarray(latency_breaks, float)])
    extra_values = extra_values or [gtsam.Values() for _ in range(s.K)]
    for j in range(int(lat_seg.max()) + 1 if lat_seg.size else 0):
        extra_values[0].insert(lat.D(j), np.zeros(1))
        facs[0].append(lat.latency_prior(j))
    return lat_seg, extra_values


def _imu_gnss_factors(s: ProblemSetup, path: InitialPath, lat_seg: np.ndarray | None,
                      facs: list) -> tuple[list[GnssFactorRecord], dict]:
    """Per keyframe: the IMU factor from the previous one and the GNSS factors of its fix,
    appended to ``facs``; returns their records and the counters."""
    acc = (_accelerations(s.log, s.seg, s.frame, path.R_n0b, path.p_n0)
           if s.cfg.estimate_gnss_latency else None)
    make_imu_factor = imu_factor_const_bias if s.calib else imu_factor
    records: list[GnssFactorRecord] = []
    n_pos = n_vel = 0
    for k in range(s.K):
        if k > 0:
            facs[k].append(make_imu_factor(k - 1, k, path.pims[k - 1]))
        j = s.fix[k]
        if j < 0:
            continue
        recs = _gnss_factors(k, int(j), s.g, s.lever_arm_b, _arm_velocity(s, k, path.R_n0b[k]),
                             s.cfg, acc[k] if acc is not None else None,
                             int(lat_seg[j]) if lat_seg is not None else 0)
        facs[k] += [r.factor for r in recs]
        records += recs
        n_pos += 1
        n_vel += len(recs) - 1
    counters = {"keyframes": s.K, "gnss_factors": n_pos, "gnss_velocity_factors": n_vel,
                "gnss_fixes_unused": int(len(s.g.t) - n_pos), "imu_factors": s.K - 1}
    return records, counters


def _add_standstills(s: ProblemSetup, facs: list, counters: dict) -> tuple:
    """The zero-velocity / zero-motion factors of the detected standstills appended to ``facs``;
    returns the standstills."""
    if not s.cfg.standstill_factors:
        return ()
    still_f, stills, still_c = standstill_factors(s.log, s.kf_t, s.cfg.zero_velocity_sigma_mps,
                                                  s.cfg.zero_rotation_sigma_dph)
    for k, fl in still_f.items():
        facs[k].extend(fl)
    counters.update(still_c)
    return stills


def _add_nhc(s: ProblemSetup, facs: list, counters: dict) -> None:
    """A car's non-holonomic constraint factors appended to ``facs`` (with ``cfg.nhc``)."""
    vehicle = VehicleSpec.from_extra(s.log.meta.extra)
    if not (s.cfg.nhc and vehicle is not None and vehicle.kind == "car"):
        return
    for k, fl in nhc_factors(s.kf_t, vehicle.R_vb, s.cfg.nhc_sigma_mps, s.cfg.nhc_interval_s).items():
        facs[k].extend(fl)
        counters["nhc_factors"] = counters.get("nhc_factors", 0) + len(fl)


def build_problem(log: FlightLog, cfg: GraphConfig, extra_keyframes: np.ndarray | None = None,
                  progress_task=None, latency_breaks: tuple[float, ...] = (),
                  aircraft=None) -> GraphProblem:
    """Keyframes, preintegration, GNSS factors, priors and the dead-reckoning initial values
    (``latency_breaks``: extra fix times that start a latency segment, :mod:`.latency`); with
    ``aircraft`` (an :class:`~slamnav.config.aircraft.AircraftConfig`) the factors of the log's
    barometer, magnetometer and airspeed (:mod:`.aircraft_factors`)."""
    s = _setup(log, cfg, extra_keyframes)
    path, yaw_known = _initial_path(s, progress_task)
    if aircraft is not None:
        from .air_initial import air_initial_values
        air_initial_values(log, aircraft, s.frame, s.kf_t, s.fix, path.R_n0b, path.p_n0, path.v_n0)
    events = [] if yaw_known else [
        (s.t0, "no GNSS track above 3 m/s: initial yaw unknown (loose prior)")]
    facs: list[list] = [[] for _ in range(s.K)]
    extra_values = _start_priors(s, path, yaw_known, facs)
    lat_seg, extra_values = _latency_priors(s, latency_breaks, facs, extra_values)
    records, counters = _imu_gnss_factors(s, path, lat_seg, facs)
    air_records: list = []
    if aircraft is not None:
        extra_values, air_records = _add_aircraft(log, aircraft, cfg, s.kf_t, s.frame, path.p_n0,
                                                  s.seg, facs, extra_values, counters)
    stills = _add_standstills(s, facs, counters)
    _add_nhc(s, facs, counters)
    warnings = _fault_warnings(s.sat, s.gfix, log.imu.t, counters)
    log_.debug("graph problem: %d keyframes, %d GNSS position factors", s.K, counters["gnss_factors"])
    return GraphProblem(frame=s.frame, kf_t=s.kf_t, seg=s.seg, gnss=s.g, fix_at_kf=s.fix,
                        lever_arm_b=s.lever_arm_b, factors=facs, pims=path.pims,
                        init_R=path.R_n0b, init_p=path.p_n0, init_v=path.v_n0,
                        gnss_records=records, counters=counters, events=events,
                        extra_values=extra_values, warnings=warnings, latency_segments=lat_seg,
                        aircraft_records=air_records, aircraft_gate_probability=(
                            aircraft.gate_probability if aircraft is not None else 0.0),
                        standstills=tuple((t.t_start, t.t_end) for t in stills))
