"""The ``ekf`` and ``ekf-rts`` estimators: the paper's loosely coupled INS/GNSS filter.

``make_estimator("ekf" | "ekf-rts").run(log, config, progress) -> RunResult``. The trajectory
is at the IMU rate from the first GNSS fix on (the alignment epoch), with position/velocity/
attitude 1-sigmas, gyro/accelerometer bias estimates (body FRD, rad/s, m/s^2) and their
sigmas, and the 9x9 navigation covariance ``[dp_n, dv_n, dtheta_n]`` every
``config.ekf.cov_output_interval_s``. For ``ekf-rts`` the smoothed solution is the trajectory and
the filter's is ``extra_trajectories["forward"]``.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from .. import geo
from ..config import SlamnavConfig
from ..config.aircraft import AircraftConfig
from ..config.ekf import EkfConfig
from ..errors import ConfigError, EstimatorError
from ..estimator import RunDiagnostics, RunResult, TimeSeries
from ..imu_belief import ekf_belief
from ..frames import euler_sigma, euler_to_dcm, quat_mul, quat_to_euler, rotvec_to_quat
from ..ins.alignment import Alignment, coarse_alignment
from ..ins.mechanization import increments_from_rates
from ..ins.standstill import StillThresholds, detect_standstills
from ..ins.gnss_timing import time_tag_jumps, time_tag_warning
from ..ins.saturation import ImuRange, detect_saturation, per_sample_sigmas, warning_text
from ..progress import NULL_PROGRESS, Progress
from ..types import FlightLog, GnssFixes, Trajectory
from .aircraft_setup import aircraft_aids, aircraft_layout
from .filter import ForwardResult, run_forward
from .inputs import clean_gnss, clean_imu
from .nhc import NhcUpdater, VehicleSpec
from .rts import rts_backward
from .standstill_updates import StandstillUpdater
from .states import StateLayout, build_layout

log = logging.getLogger(__name__)

NAMES = ("ekf", "ekf-rts")


def make_estimator(name: str) -> "EkfEstimator":
    if name not in NAMES:
        raise ConfigError(f"unknown EKF estimator {name!r}; choose one of {', '.join(NAMES)}")
    return EkfEstimator(name)


class EkfEstimator:
    def __init__(self, name: str):
        self.name = name
        self.smooth = name == "ekf-rts"

    def run(self, log_: FlightLog, config: SlamnavConfig, progress: Progress = NULL_PROGRESS) -> RunResult:
        cfg = config.ekf
        wall0 = time.perf_counter()
        inp, fwd = forward_filter(log_, cfg, config.aircraft, progress, smoother=self.smooth)
        t, align, layout, air, counters = inp.t, inp.align, inp.layout, inp.air, inp.counters
        stills, warnings = inp.stills, inp.warnings
        counters.update(fwd.counters)
        counters.update({f"{nm}_{c}": counters.get(f"{nm}_{c}", 0) for a in air
                         for nm in a.names for c in ("used", "rejected")})
        counters.update(inp.checks)
        events = [(float(t[align.k0]), f"initialised: {align.method}")] + fwd.events
        traj_f = _trajectory(t, fwd, layout, cfg, label=f"{self.name}-forward" if self.smooth else self.name)
        extra = {}
        traj = traj_f
        if self.smooth:
            with progress.task("rts backward", total=None, unit="epoch"):
                traj = _smoothed(t, fwd, layout, cfg, label=self.name)
            extra["forward"] = traj_f
        wall = time.perf_counter() - wall0
        values = {"wall_time_s": wall, "imu_rate_hz": float(1.0 / np.median(np.diff(t))),
                  "realtime_factor": float((t[-1] - t[align.k0]) / max(wall, 1e-9)),
                  "n_states": float(layout.n), "n_noise_inputs": float(layout.n_noise),
                  "n_consider_states": float(layout.n_consider),
                  "state_blocks": "+".join(layout.names()), "alignment": align.method}
        counters["standstills"] = len(stills)
        ser = _series(fwd)
        if stills:  # a 0/1 step per standstill edge, for plots and the rerun recording
            edges = np.array([(x, y) for s in stills for x, y in ((s.t_start, 1.0), (s.t_end, 0.0))])
            ser["standstill"] = TimeSeries(edges[:, 0], edges[:, 1], ("still",), "")
        diag = RunDiagnostics(counters=counters, values=values, series=ser, events=events,
                              standstills=tuple((s.t_start, s.t_end) for s in stills),
                              warnings=warnings)
        note = (f"IMU rate ({values['imu_rate_hz']:.1f} Hz) from the alignment epoch t="
                f"{t[align.k0]:.3f} s; sigmas per covariance step ({cfg.cov_rate_hz:g} Hz)")
        return RunResult(self.name, traj, None, extra, diag, note)


@dataclass(frozen=True, eq=False)
class FilterInputs:
    """What the forward filter runs on, prepared from a log and the configuration."""

    t: np.ndarray  #: (n,) IMU stamps after cleaning, s
    dth: np.ndarray  #: (n-1, 3) angle increments, rad
    dvel: np.ndarray  #: (n-1, 3) velocity increments, m/s
    dt: np.ndarray  #: (n-1,) s
    gnss: GnssFixes  #: the usable fixes
    align: Alignment
    layout: StateLayout
    aids: tuple  #: the extra updaters (standstill, car constraint, aircraft sensors)
    air: tuple  #: the aircraft-sensor aids among them
    stills: tuple  #: the detected standstills
    sample_sigmas: np.ndarray | None  #: per-sample sigmas of saturated samples
    counters: dict  #: of the cleaning
    warnings: list
    checks: dict  #: counters of the saturation and GNSS time-tag checks


def prepare_inputs(log_: FlightLog, cfg: EkfConfig, aircraft: AircraftConfig) -> FilterInputs:
    """Clean the streams, resolve the IMU belief and the state layout, detect standstills,
    align, integrate the increments, check saturation / GNSS time tags and build the aids
    (``[ekf]`` and, for the aircraft sensors, ``[aircraft]``)."""
    t, gyro, accel, counters = clean_imu(log_.imu.t, log_.imu.gyro, log_.imu.accel,
                                         cfg.imu_gap_factor)
    if t.size < 3:
        raise EstimatorError(f"only {t.size} usable IMU samples")
    gnss, n_bad = clean_gnss(log_.gnss)
    counters["gnss_nonfinite_dropped"] = n_bad
    meta = log_.meta
    layout = aircraft_layout(build_layout(cfg, ekf_belief(meta.imu_noise, cfg)), log_, aircraft)
    stills = detect_standstills(t, gyro, accel, meta.imu_noise, gnss, StillThresholds(
        gyro_factor=cfg.standstill_gyro_factor, accel_factor=cfg.standstill_accel_factor,
        max_speed_mps=cfg.standstill_max_speed_mps))
    align = initial_state(t, gyro, accel, gnss, meta, cfg, stills)
    dth, dvel, dt = increments_from_rates(t, gyro, accel, cfg.rate_integration)
    sat = detect_saturation(gyro, accel, ImuRange.from_extra(meta.extra))
    jumps = time_tag_jumps(gnss)
    warnings = [w for w in (warning_text(sat, t) if sat.count else None,
                            time_tag_warning(jumps)) if w]
    for w in warnings:
        log.warning("%s", w)
    zs = (StandstillUpdater(t, dth, dvel, dt, stills, align.k0, align.static_span, cfg, layout)
          if cfg.standstill_updates else None)
    vehicle = VehicleSpec.from_extra(meta.extra)
    nhc = (NhcUpdater(t, align.k0, stills, vehicle, cfg, layout)
           if cfg.nhc and vehicle is not None and vehicle.kind == "car" else None)
    air = aircraft_aids(log_, t, align, aircraft, layout)
    aids = tuple(a for a in (zs, nhc) if a is not None) + air
    return FilterInputs(t, dth, dvel, dt, gnss, align, layout, aids, air, stills,
                        per_sample_sigmas(sat, dt) if sat.count else None, counters, warnings,
                        {"imu_saturated_samples": sat.count, "gnss_time_jumps": int(jumps.t.size)})


def forward_filter(log_: FlightLog, cfg: EkfConfig, aircraft: AircraftConfig,
                   progress: Progress = NULL_PROGRESS,
                   smoother: bool = True) -> tuple[FilterInputs, ForwardResult]:
    """The forward filter over a log (without truth) as ``ekf`` runs it: its inputs and result
    (``smoother`` False: without the stacks only the RTS pass reads, see ``run_forward``)."""
    inp = prepare_inputs(log_, cfg, aircraft)
    fwd = run_forward(inp.t, inp.dth, inp.dvel, inp.dt, inp.gnss, inp.align, inp.layout,
                      cfg, log_.meta.lever_arm_b, progress, inp.aids, inp.sample_sigmas,
                      smoother=smoother)
    return inp, fwd


def initial_state(t, gyro, accel, gnss, meta, cfg: EkfConfig,
                  standstills=None) -> Alignment:
    """The filter's initial state: from ``[ekf]`` (``init_mode = "config"``) or the coarse
    alignment on the log."""
    if cfg.init_mode == "config":
        t0 = cfg.init_time_s[0] if cfg.init_time_s else t[0]
        k0 = int(np.clip(np.searchsorted(t, t0, side="left"), 0, t.size - 2))
        lat, lon, h = cfg.init_lla_deg
        sig = np.concatenate([np.full(3, cfg.init_pos_sigma_m), np.full(3, cfg.init_vel_sigma_mps),
                              np.radians(cfg.init_att_sigma_deg)])
        return Alignment(k0, np.array([math.radians(lat), math.radians(lon), h]),
                         np.array(cfg.init_vel_n, float), euler_to_dcm(np.radians(cfg.init_rpy_deg)),
                         sig, False, "initial state from the configuration")
    return coarse_alignment(t, gyro, accel, gnss, meta.imu_noise, meta.lever_arm_b,
                            static_s=cfg.align_static_s,
                            gyrocompass_max_sigma_deg=cfg.gyrocompass_max_sigma_deg,
                            min_speed_mps=cfg.align_min_speed_mps,
                            course_sigma_deg=cfg.align_course_sigma_deg,
                            standstills=standstills)


#: epochs per slice of :func:`_euler_sigma_diag`: its (N, 3, 3) temporaries, ~10 of them, held
#: for a slice at a time (an IMU-rate run of 51 000 epochs: ~30 MB of them at once otherwise;
#: measured on the 510 s benchmark log: -5 MB of the whole run's peak RSS)
_EULER_SLICE = 8192


def _euler_sigma_diag(q_nb, att_var_n):
    """(roll, pitch, yaw) 1-sigma (rad) from the per-axis variances of dtheta_n (the filter's
    correlations between the attitude axes are neglected here); row by row, in slices."""
    out = np.empty(np.shape(att_var_n))
    for i in range(0, out.shape[0], _EULER_SLICE):
        sl = slice(i, i + _EULER_SLICE)
        cov = np.zeros(att_var_n[sl].shape + (3,))
        cov[..., [0, 1, 2], [0, 1, 2]] = att_var_n[sl]
        out[sl] = euler_sigma(quat_to_euler(q_nb[sl]), cov)
    return out


#: the gyro and accelerometer bias columns of ``ForwardResult.par_hist``
_BIAS_COLS = np.array([0, 1, 2, 6, 7, 8])


def _bias_arrays(par_rows, sig_rows, fwd: ForwardResult, layout: StateLayout,
                 accel_cols: slice = slice(6, 9)):
    """The biases (gyro ``par_rows[:, 0:3]``, accelerometer ``par_rows[:, accel_cols]``) and
    their sigmas where the layout estimates them."""
    out = {}
    k = 9
    for name, sl, key in (("gyro_bias", slice(0, 3), "gyro"), ("accel_bias", accel_cols, "accel")):
        out[key] = par_rows[:, sl]
        out[key + "_sig"] = None
        if layout.has(name):
            out[key + "_sig"] = sig_rows[:, k:k + 3]
            k += 3
    return out


def _cov_epochs(t, fwd: ForwardResult, cfg, P):
    tk = t[fwd.ep_k]
    want = np.arange(tk[0], t[-1] + 1e-9, cfg.cov_output_interval_s)
    sel = np.unique(np.clip(np.searchsorted(tk, want - 1e-9, side="left"), 0, tk.size - 1))
    return tk[sel], P[sel][:, :9, :9]


def _trajectory(t, fwd: ForwardResult, layout: StateLayout, cfg, label: str) -> Trajectory:
    k0 = fwd.k0
    nav = fwd.nav[k0:]
    sig = fwd.sig[k0:]
    ks = np.arange(k0, t.size)
    # the bias columns only (gyro 0:3, accel 6:9 of the 18): the rows are an IMU-rate copy
    par_rows = fwd.par_hist[:, _BIAS_COLS][np.searchsorted(fwd.par_k, ks, side="right") - 1]
    b = _bias_arrays(par_rows, sig, fwd, layout, accel_cols=slice(3, 6))
    cov_t, nav_cov = _cov_epochs(t, fwd, cfg, fwd.P_plus)
    return Trajectory(t[k0:], nav[:, 0:3], nav[:, 3:6], nav[:, 6:10], sig[:, 0:3], sig[:, 3:6],
                      _euler_sigma_diag(nav[:, 6:10], sig[:, 6:9] ** 2), b["gyro"], b["accel"],
                      b["gyro_sig"], b["accel_sig"], cov_t, nav_cov, label=label)


def _smoothed(t, fwd: ForwardResult, layout: StateLayout, cfg, label: str) -> Trajectory:
    e_s, e_m, P_s = rts_backward(fwd.P_plus, fwd.P_minus, fwd.Phi, fwd.dx, fwd.restart)
    k0 = fwd.k0
    ks = np.arange(k0, t.size)
    tk = t[fwd.ep_k]
    seg = np.clip(np.searchsorted(fwd.ep_k, ks, side="right") - 1, 0, fwd.ep_k.size - 1)
    nxt = np.minimum(seg + 1, fwd.ep_k.size - 1)
    span = np.where(nxt > seg, tk[nxt] - tk[seg], 1.0)
    frac = np.clip((t[ks] - tk[seg]) / span, 0.0, 1.0)
    at_epoch = fwd.ep_k[seg] == ks
    frac = np.where(at_epoch | (nxt == seg), 0.0, frac)
    err = (1.0 - frac)[:, None] * e_s[seg] + frac[:, None] * e_m[nxt]
    nav = fwd.nav[k0:]
    lla = geo.ned_offset_to_lla(nav[:, 0:3], -err[:, 0:3])
    vel = nav[:, 3:6] - err[:, 3:6]
    q = quat_mul(rotvec_to_quat(-err[:, 6:9]), nav[:, 6:10])
    par_rows = fwd.par_hist[np.searchsorted(fwd.par_k, ks, side="right") - 1].copy()
    par_rows[:, layout.par_index] += err[:, 9:layout.n]  # consider states are not estimates
    var_ep = np.diagonal(P_s, axis1=1, axis2=2)[:, fwd.sig_idx]
    var = np.column_stack([np.interp(t[ks], tk, var_ep[:, i]) for i in range(var_ep.shape[1])])
    sig = np.sqrt(np.maximum(var, 0.0))
    b = _bias_arrays(par_rows, sig, fwd, layout)
    cov_t, nav_cov = _cov_epochs(t, fwd, cfg, P_s)
    return Trajectory(t[ks], lla, vel, q, sig[:, 0:3], sig[:, 3:6], _euler_sigma_diag(q, var[:, 6:9]),
                      b["gyro"], b["accel"], b["gyro_sig"], b["accel_sig"], cov_t, nav_cov,
                      label=label)


def _series(fwd: ForwardResult) -> dict:
    out = {}
    spec = {"nis": ("gnss_nis", ("nis",), ""),
            "innov_pos": ("gnss_innovation_pos", ("n", "e", "d"), "m"),
            "innov_vel": ("gnss_innovation_vel", ("n", "e", "d"), "m/s"),
            "gated": ("gnss_gated", ("accepted",), ""),
            "eps": ("eps_mode", ("engaged",), ""),
            "rejection": ("gnss_rejection", ("kind",), "")}  # 1 outlier, 2 lock-out
    for key, (name, cols, unit) in spec.items():
        rows = fwd.series[key]
        if not rows:
            continue
        a = np.array(rows, float)
        vals = a[:, 1] if a.shape[1] == 2 else a[:, 1:]
        out[name] = TimeSeries(a[:, 0], vals, cols, unit)
    return out
