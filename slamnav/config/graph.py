"""Configuration of the GTSAM backend (section ``[graph]``). Must not import gtsam.

Every field is a TOML type; new fields are validated in :meth:`GraphConfig.__post_init__`
(raising :class:`~slamnav.errors.ConfigError` naming the key). See ``docs/graph.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .checks import SectionChecker, legacy_none

ROBUST_KERNELS = ("none", "huber", "cauchy")
FACTORIZATIONS = ("CHOLESKY", "QR")
FIXED_LAG_KINDS = ("incremental", "batch")


@dataclass(frozen=True)
class GraphConfig:
    #: keyframe interval in seconds (keyframes continue through GNSS outages); GNSS fixes closer
    #: than this to the previous keyframe are not used
    keyframe_dt_s: float = 0.25
    #: robust kernel on GNSS factors: "none" | "huber" | "cauchy"
    gnss_robust: str = "huber"
    #: robust kernel parameter (in sigmas)
    gnss_robust_k: float = 2.0
    #: online GNSS outlier gate (isam2, fixed-lag; docs/graph.md): a fix whose antenna position
    #: is farther from the preintegrated prediction than this chi-square probability (3 dof,
    #: prediction + fix covariance) is not added; 0 = no gate. Batch counts the factors whose
    #: final residual exceeds the same threshold as outliers
    gnss_gate_prob: float = 0.9999
    #: model-mismatch allowance of the gate, m (1-sigma per axis, added to the prediction's
    #: covariance): the graph's marginals do not know unmodelled motion (a handheld IMU picked
    #: up: 0.13 m residual against a 0.015 m predicted sigma on the real walk log, docs/graph.md)
    gnss_gate_floor_m: float = 0.5
    #: after this long without an accepted fix the next one is admitted whatever its residual
    gnss_gate_max_reject_s: float = 2.0
    #: use the GNSS velocity where a fix has it
    use_gnss_velocity: bool = True
    #: the GNSS velocity factors' own gate (batch; docs/graph.md): after each solve, a velocity
    #: factor whose residual at the solution exceeds this chi-square probability (3 dof, against
    #: the fix's velocity covariance plus the floor below) is taken out, its position factor kept
    #: (counted in ``gnss_velocity_outliers``); 0 = no gate, the default: on the real walk log
    #: the gate at 0.9999 made the outages worse (withheld h RMSE 0.346 -> 0.364 m)
    gnss_velocity_gate_prob: float = 0.0
    #: model-mismatch allowance of that gate, m/s (1-sigma per axis)
    gnss_velocity_gate_floor_mps: float = 0.0
    #: use landmark observations when the log has them
    use_landmarks: bool = True
    #: robust kernel on landmark factors: "none" | "huber" | "cauchy"
    landmark_robust: str = "cauchy"
    #: landmark robust kernel parameter (in sigmas)
    landmark_robust_k: float = 3.0
    #: use at most one observation per landmark (and sensor) per this interval, s (0: all)
    landmark_min_interval_s: float = 1.0
    #: pixel landmarks: minimum parallax (deg) between sightings before triangulating
    landmark_min_parallax_deg: float = 2.0
    #: the Earth's rotation in the preintegration (gtsam's Coriolis option: the Earth rate on the
    #: attitude, the Coriolis terms on velocity and position, in the Earth-fixed tangent frame
    #: n0; docs/graph.md); off only to measure what it brings (scripts/graph_ablation.py)
    earth_rotation: bool = True
    #: 1-sigma of the preintegration's integration noise, m/s/sqrt(s) (its square >= 1e-6, see
    #: docs/graph.md: smaller values make 4.3's Cholesky fail)
    integration_sigma: float = 1e-3
    #: start-up prior: roll/pitch 1-sigma (deg) from the levelling
    prior_tilt_sigma_deg: float = 2.0
    #: start-up prior: yaw 1-sigma (deg) when the heading comes from the GNSS track
    prior_yaw_sigma_deg: float = 20.0
    #: start-up prior: velocity 1-sigma (m/s) when no GNSS velocity is available
    prior_vel_sigma_mps: float = 2.0
    #: start-up prior on the accelerometer / gyro bias, 1-sigma (m/s^2, rad/s); unset (or 0, the
    #: older form) = the IMU noise spec's bias 1-sigma (used when a data set states a start-up
    #: bias uncertainty separately from its bias random walk, as gtsam's KITTI example does)
    prior_accel_bias_sigma: float | None = None
    prior_gyro_bias_sigma: float | None = None
    #: first factorization tried; the other one is the fallback on IndeterminantLinearSystem
    factorization: str = "CHOLESKY"
    #: factorization of the incremental solvers (isam2, fixed-lag): QR by default because 4.3's
    #: Cholesky rejects the start-up system of tactical/navigation-grade bias models (info ratio
    #: ~1e15); CHOLESKY is tried first when set, with QR as the fallback
    incremental_factorization: str = "QR"
    #: causal (online) marginal covariances at keyframes no closer than this (s); 0 = every one
    online_covariance_interval_s: float = 1.0
    #: zero-velocity / zero-motion factors in the detected standstills
    #: (slamnav/graph/standstill_factors.py) and their 1-sigmas
    standstill_factors: bool = True
    zero_velocity_sigma_mps: float = 0.02
    zero_rotation_sigma_dph: float = 1.0
    #: a car (manifest [vehicle] kind = "car"): the non-holonomic constraint as factors
    #: (slamnav/graph/nhc_factors.py), their 1-sigma (m/s) and spacing (s); off by default: on
    #: KITTI it cuts the outage maxima by 30 % but costs 10x the batch's time (Python factors)
    nhc: bool = False
    nhc_sigma_mps: float = 0.1
    nhc_interval_s: float = 1.0
    #: Levenberg-Marquardt iteration cap (batch)
    lm_max_iterations: int = 50
    #: iSAM2 relinearisation thresholds per variable type (max-abs of the tangent delta):
    #: attitude (rad) -- also used for every type when ``isam2_per_type_thresholds`` is false --
    #: position (m), velocity (m/s), landmarks (m); biases (fraction of their start-up 1-sigma)
    isam2_relinearize_threshold: float = 0.002
    isam2_per_type_thresholds: bool = True
    isam2_position_threshold_m: float = 0.5
    isam2_velocity_threshold_mps: float = 0.1
    isam2_landmark_threshold_m: float = 0.5
    isam2_bias_threshold_sigmas: float = 0.5
    isam2_relinearize_skip: int = 10
    #: at each iSAM2 relinearisation check (every ``isam2_relinearize_skip`` updates) one more
    #: update relinearises every variable of the newest this many keyframes (the older ones and
    #: the other variables stay with the thresholded check): the check's deltas of old states
    #: are wildfire-stale, and on a weakly observable heading which stale decisions round-off
    #: flips moved the causal attitude by 0.45 deg (a live stream's float32 values; 0.03 deg
    #: with 25, 10 s at 2.5 keyframes/s; docs/graph.md "Solvers"). 0: no such update
    isam2_recent_relinearization_keyframes: int = 25
    #: ... only while the causal heading 1-sigma (the online covariance epochs) is above this
    #: many times ``isam2_relinearize_threshold`` (its attitude part): the round-off
    #: sensitivity is that of a weakly observed heading, and the update is whole-tree in gtsam
    #: (its cost grows with the flight). 0: at every check; open until the first epoch (an
    #: infinite interval: always open)
    isam2_recent_relinearization_heading_ratio: float = 10.0
    #: iSAM2 wildfire threshold of the back-substitution (the online estimate of old states may
    #: lag by up to this; the final smoothed solution is fully back-substituted). In mixed units
    #: (rad, m, m/s, bias units). Not only an output lag: iSAM2 decides relinearisation from
    #: these deltas, so stale ones keep old IMU factors linearised at a wrong attitude and bias
    #: the new keyframe. 1.0 (~30 % fewer CPU-seconds in the 1800 s loop) left the walk log's
    #: causal state before its first outage 1.1 deg / 0.07 m/s^2 off the causal optimum after
    #: the start-up heading correction (outage max 13.3 -> 30.5 m; docs/graph.md)
    isam2_wildfire_threshold: float = 0.01
    #: forced relinearisation updates at the end of an iSAM2 run (the final smoothed solution)
    #: (each with a full back-substitution first; 2 instead of 3: ~1.4 s less on the one-hour
    #: flight, paper_uav smoothed 0.3773 vs 0.3771 m = batch)
    isam2_final_relinearizations: int = 2
    #: fixed-lag smoother window length, s, and implementation "incremental" | "batch"
    fixed_lag_s: float = 5.0
    fixed_lag_kind: str = "incremental"
    #: smoothed marginal covariances (batch, isam2 "smoothed") at keyframes no closer than this
    #: (s); 0 = every keyframe. Outputs interpolate sigmas between these epochs; 1 s cuts the
    #: one-hour flight's marginals from 12160 joint queries to 3000
    covariance_interval_s: float = 1.0
    #: the same when landmarks are in the graph (each query passes the big landmark clique:
    #: ~30 ms), with pose/velocity blocks without cross-covariance
    landmark_covariance_interval_s: float = 1.0
    #: online solvers (isam2, fixed-lag): at most this many landmarks tracked at a time, a
    #: landmark being active while observed within the last ``landmark_online_window_s``; the
    #: landmarks in view form one dense separator of the incremental Bayes tree, so an update
    #: costs ~(3 x active)^3 (survey_grid: ~270 active, ~2 s per update; 40: 0.8x real time,
    #: 20: 2.5x, in CPU seconds, docs/graph.md). 0 = no cap: with
    #: ``landmark_online_cholesky_after_s`` = 5, isam2 runs the whole survey_grid uncapped in
    #: fewer CPU seconds than capped with QR (docs/graph.md "Measured"). Batch uses every landmark
    landmark_online_max_active: int = 20
    landmark_online_window_s: float = 5.0
    #: online solvers with landmarks: QR for this long (s) from the start, then one rebuild with
    #: CHOLESKY (docs/graph.md "Solvers": the start-up yaw-landmark mode against the bias
    #: random walk, condition ~4e16, defeats Cholesky only until the yaw is observed). None:
    #: ``incremental_factorization`` throughout
    landmark_online_cholesky_after_s: float | None = None
    #: opt-in: widen the bias random walk where the IMU input changes by what the unmodelled
    #: scale factors and misalignments move the effective bias (docs/graph.md)
    unmodelled_imu_errors: bool = False
    #: their misalignment 1-sigma, mrad; unset (or negative): the noise spec's misalignment
    #: sigma when it gives one, else 3 x the spec's scale-factor sigma, at most 0.5 mrad (the
    #: EKF's rule)
    unmodelled_gyro_misalign_mrad: float | None = None
    unmodelled_accel_misalign_mrad: float | None = None
    #: opt-in: estimate the IMU's scale factors and misalignments (an 18-vector per 10 s,
    #: chained; effective bias = slow bias + K u per interval, docs/graph.md) with the same prior
    #: sigmas as above; batch, isam2 and fixed-lag; excludes unmodelled_imu_errors
    estimate_imu_scale_misalignment: bool = False
    #: opt-in: estimate one constant GNSS latency (s; a fix stamped t measured the antenna at
    #: t - latency) as a graph variable (batch only; docs/graph.md)
    estimate_gnss_latency: bool = False
    #: its segments (s): one latency per segment, so a receiver clock jump is found and
    #: corrected; inf: one constant latency for the whole log
    gnss_latency_segment_s: float = 20.0

    def __post_init__(self):
        c = SectionChecker(self, "graph")
        c.one_of("gnss_robust", ROBUST_KERNELS)
        c.one_of("landmark_robust", ROBUST_KERNELS)
        c.one_of("factorization", FACTORIZATIONS)
        c.one_of("incremental_factorization", FACTORIZATIONS)
        c.one_of("fixed_lag_kind", FIXED_LAG_KINDS)
        c.nonnegative("prior_accel_bias_sigma", "prior_gyro_bias_sigma", "gnss_gate_max_reject_s",
                      "gnss_gate_floor_m", "gnss_velocity_gate_floor_mps")
        c.finite("unmodelled_gyro_misalign_mrad", "unmodelled_accel_misalign_mrad")
        legacy_none(self, negative=("unmodelled_gyro_misalign_mrad", "unmodelled_accel_misalign_mrad"),
                    zero=("prior_accel_bias_sigma", "prior_gyro_bias_sigma"))
        c.sigmas_bounded()
        c.positive("keyframe_dt_s", "gnss_robust_k", "landmark_robust_k", "prior_tilt_sigma_deg",
                   "prior_yaw_sigma_deg", "prior_vel_sigma_mps", "fixed_lag_s",
                   "isam2_relinearize_threshold", "landmark_min_parallax_deg",
                   "isam2_position_threshold_m", "isam2_velocity_threshold_mps",
                   "isam2_landmark_threshold_m", "isam2_wildfire_threshold",
                   "isam2_bias_threshold_sigmas", "zero_velocity_sigma_mps", "nhc_sigma_mps", "nhc_interval_s",
                   "zero_rotation_sigma_dph", "landmark_online_window_s",
                   "landmark_online_cholesky_after_s")
        for key in ("gnss_gate_prob", "gnss_velocity_gate_prob"):
            if not (0.0 <= getattr(self, key) < 1.0):
                c.fail(key, f"must be in [0, 1) (0 = no gate), got {getattr(self, key)!r}")
        for key in ("online_covariance_interval_s", "landmark_min_interval_s",
                    "landmark_covariance_interval_s", "covariance_interval_s"):
            if not getattr(self, key) >= 0:
                c.fail(key, "must be >= 0")
        if not (math.isfinite(self.integration_sigma) and self.integration_sigma ** 2 >= 1e-7):
            c.fail("integration_sigma", "must be >= 3.2e-4 (variance >= 1e-7; see docs/graph.md)")
        if self.estimate_imu_scale_misalignment and self.unmodelled_imu_errors:
            c.fail("estimate_imu_scale_misalignment",
                   "estimating the scale factors/misalignments excludes unmodelled_imu_errors")
        if not (isinstance(self.landmark_online_max_active, int) and self.landmark_online_max_active >= 0):
            c.fail("landmark_online_max_active", "must be an integer >= 0 (0 = no cap)")
        if not self.gnss_latency_segment_s > 0:  # inf allowed: one constant latency
            c.fail("gnss_latency_segment_s", "must be > 0 (inf: one latency for the whole log)")
        if not (self.lm_max_iterations >= 1 and self.isam2_relinearize_skip >= 1):
            c.fail("lm_max_iterations", "iteration counts must be >= 1")
        if not (isinstance(self.isam2_recent_relinearization_keyframes, int)
                and self.isam2_recent_relinearization_keyframes >= 0):
            c.fail("isam2_recent_relinearization_keyframes", "must be an integer >= 0 (0 = off)")
        if not self.isam2_recent_relinearization_heading_ratio >= 0:
            c.fail("isam2_recent_relinearization_heading_ratio", "must be >= 0 (0: at every check)")
