"""Configuration of the EKF branch (section ``[ekf]``). Plain dataclasses: no numpy needed.

Every field is a TOML type; see ``docs/ekf.md`` for what each does and why the defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from .checks import SectionChecker, legacy_none

#: state layout presets (see slamnav/ekf/states.py): name -> instrument blocks after the 9 nav states
STATE_PRESETS = ("paper25", "paper25a", "ins15", "kfgins21")
INIT_MODES = ("auto", "config")
RATE_INTEGRATION = ("trapezoid", "rectangular")
#: optional keys (None: from the IMU noise spec) whose older TOML form said so with a negative
#: number / with 0 (slamnav.config.checks.legacy_none)
FROM_SPEC_IF_NEGATIVE = ("gyro_bias_instability_dph", "accel_bias_instability_mg",
                         "accel_misalign_sigma_mrad", "gyro_misalign_sigma_mrad",
                         "gyro_aniso_sigma_dph_per_g2")
FROM_SPEC_IF_ZERO = ("gyro_gdep_sigma_dph_per_g",)


#: consider-state kinds (``ekf.consider_states``) -> type code of the compiled kernels:
#: 0 gyro axis a per body rate w_j (rad / rad), 1 gyro axis a per load df_j / g0 (rad/s),
#: 2 accelerometer axis a per load df_j (unitless)
CONSIDER_KINDS = {"gyro_misalign": 0, "gyro_gdep": 1, "accel_misalign": 2}


def parse_consider_states(spec: str) -> tuple[str, ...]:
    """``"gyro_misalign+accel_misalign"`` -> names; ``""`` -> none (ConfigError if unknown)."""
    names = tuple(s.strip() for s in spec.split("+") if s.strip())
    for nm in names:
        if nm not in CONSIDER_KINDS:
            raise ConfigError(f"unknown consider-state kind {nm!r} (known: "
                              f"{', '.join(CONSIDER_KINDS)})", key="ekf.consider_states")
    return names



@dataclass(frozen=True)
class EkfConfig:
    #: state layout: a preset ("paper25" default = layout B of docs/ekf.md, 25 states; "paper25a" =
    #: layout A; "ins15" biases only; "kfgins21" biases + scale factors) or block names joined by
    #: "+", e.g. "gyro_bias+accel_bias+accel_scale"
    states: str = "paper25"
    #: chi-square gate probability for GNSS innovations (0 disables gating)
    gate_probability: float = 0.9999
    #: epsilon-mode divergence guard (see docs/ekf.md)
    eps_mode: bool = True
    #: use the GNSS velocity where a fix has it
    use_gnss_velocity: bool = True
    #: store the 9x9 navigation covariance for NEES every this many seconds
    cov_output_interval_s: float = 1.0
    # ---- propagation
    #: covariance propagation rate (Hz); the mechanization runs at the IMU rate
    cov_rate_hz: float = 20.0
    #: how rate samples become increments: "trapezoid" (point samples) or "rectangular"
    rate_integration: str = "trapezoid"
    #: an IMU interval longer than this many median periods is counted as a gap
    imu_gap_factor: float = 3.0
    # ---- measurements
    #: GNSS qualities (RTKLIB Q) accepted; others are counted in gnss_quality_skipped
    gnss_qualities: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    #: floors on the per-fix 1-sigma (m, m/s)
    gnss_pos_sigma_floor_m: float = 0.02
    gnss_vel_sigma_floor_mps: float = 0.02
    #: widen the GNSS velocity sigma where the innovations show a larger error than claimed
    #: (covariance matching over the last accepted fixes, slamnav/ekf/adaptive_noise.py)
    adaptive_gnss_velocity_noise: bool = True
    #: recovery from a gate lock-out (slamnav/ekf/gating.py): after at least this many
    #: consecutive rejections spanning gnss_reset_timeout_s, or at the first fix after a GNSS
    #: outage of gnss_outage_s or an IMU gap, the navigation covariance is inflated until the
    #: fix is consistent and the fix is fused
    gate_max_consecutive_rejections: int = 6
    gnss_reset_timeout_s: float = 2.0
    gnss_outage_s: float = 3.0
    # ---- non-holonomic constraint (slamnav/ekf/nhc.py), for a log whose [vehicle] is a car
    #: apply the constraint when the log's vehicle kind is "car"
    nhc: bool = True
    #: 1-sigma of the lateral / vertical vehicle velocity (skid, lever arm to the axle), m/s
    nhc_sigma_mps: float = 0.1
    #: interval of the constraint's updates, s
    nhc_interval_s: float = 0.5
    # ---- eps-mode divergence guard
    #: number of GNSS epochs in the NIS window
    eps_window: int = 20
    #: two-sided probability of the windowed-NIS chi-square bounds
    eps_probability: float = 0.999
    #: largest covariance inflation factor applied at one engagement
    eps_max_inflation: float = 100.0
    # ---- instrument-error model (beyond the log's ImuNoiseSpec)
    #: override of the in-run bias instability driving the gyro / accelerometer bias states
    #: (1-sigma of the Gauss-Markov part, deg/h, mg; with the log's bias_corr_time_s); the
    #: states' prior stays the noise spec's total bias sigma (turn-on and in-run). Unset (or
    #: negative, the older form): the spec's in-run sigma (``*_bias_sigma``); see docs/ekf.md
    gyro_bias_instability_dph: float | None = None
    accel_bias_instability_mg: float | None = None
    #: random-walk time constant of scale factors / misalignments / g-dependent drifts: the
    #: time in which each wanders by its prior 1-sigma, s (10 h: nearly random constants,
    #: still one driving noise per triad; see docs/ekf.md)
    instrument_rw_time_s: float = 36000.0
    #: widen the bias states' prior by the level-flight part of the unestimated
    #: f-proportional terms (g-dependent drift G_g[:, 2] g, accelerometer misalignment
    #: M_a[:, 2] g, the vertical scale factor when not estimated): in level flight
    #: f = (0, 0, -g0) makes each of them a constant bias (see docs/ekf.md)
    level_bias_prior: bool = True
    #: initial 1-sigma of the scale factors when the noise spec gives 0, ppm
    default_scale_sigma_ppm: float = 1000.0
    #: initial 1-sigma of the accelerometer misalignments, mrad; unset (or negative): the noise
    #: spec's accel_misalign_sigma when known, else 1 mrad
    accel_misalign_sigma_mrad: float | None = None
    #: initial 1-sigma of the g-dependent gyro drift, deg/h per g; unset (or 0, the older form):
    #: the gyro bias sigma
    gyro_gdep_sigma_dph_per_g: float | None = None
    #: consider-noise for the unmodelled gyro misalignment (non-orthogonality), mrad 1-sigma;
    #: unset (or negative): the noise spec's gyro_misalign_sigma when known, else 3 x the gyro
    #: scale-factor sigma of the noise spec, at most 0.5 mrad; 0: off
    gyro_misalign_sigma_mrad: float | None = None
    #: consider-noise for the g-dependent gyro drift terms no state holds (1-sigma
    #: gyro_gdep_sigma_dph_per_g), see slamnav/ekf/consider.py
    consider_gyro_gdep: bool = True
    #: anisoelastic gyro drift of the consider-noise, deg/h per g^2; unset (or negative): a
    #: tenth of the g-dependent sigma; 0: off
    gyro_aniso_sigma_dph_per_g2: float | None = None
    #: consider-noise for the accelerometer misalignments no state holds (1-sigma
    #: accel_misalign_sigma_mrad)
    consider_accel_misalign: bool = True
    #: consider-noise for the scale factors of axes the layout does not estimate
    consider_scale: bool = True
    #: Schmidt consider *states*: unestimated random constants carried in the covariance (their
    #: coupling propagated through F and H, never updated, never fed back), kinds joined by
    #: "+": "gyro_misalign" (6 non-orthogonality terms), "gyro_gdep" (the g-dependent drifts no
    #: state holds), "accel_misalign" (the misalignments no state holds); "" = none (all
    #: unestimated terms then use the consider-noise). A kind carried as states drops out of
    #: the consider-noise. See docs/ekf.md
    consider_states: str = "gyro_misalign"
    #: memory of the consider-noise: leak time constant of the swept-signal integrals (swept
    #: angle, load x time); longer than one manoeuvre (see docs/ekf.md), s
    consider_window_s: float = 60.0
    # ---- initialisation
    #: "auto" (coarse alignment from the data) or "config" (the init_* fields below)
    init_mode: str = "auto"
    #: longest part of the initial standstill averaged for levelling / gyrocompassing and the
    #: static gyro bias, s
    align_static_s: float = 5.0
    # ---- standstills (slamnav/ins/standstill.py; ZUPT / ZARU in slamnav/ekf/standstill_updates.py)
    #: zero-velocity and zero-angular-rate updates during every detected standstill
    standstill_updates: bool = True
    #: a standstill's gyro / accelerometer spread bound, in white-noise spreads of the grade
    standstill_gyro_factor: float = 4.0
    standstill_accel_factor: float = 6.0
    #: GNSS horizontal speed below which a block can be a standstill, m/s
    standstill_max_speed_mps: float = 0.2
    #: interval of the ZUPT / ZARU updates inside a standstill, s
    zupt_interval_s: float = 0.5
    #: 1-sigma of the zero velocity, m/s
    zupt_sigma_mps: float = 0.02
    #: floor on the 1-sigma of the zero angular rate (vibration), added to ARW / sqrt(T), deg/h
    zaru_sigma_floor_dph: float = 1.0
    #: heading from gyrocompassing only if its predicted 1-sigma is below this, deg
    gyrocompass_max_sigma_deg: float = 5.0
    #: GNSS horizontal speed above which the course gives the heading, m/s
    align_min_speed_mps: float = 1.0
    #: 1-sigma of a heading taken from the GNSS course, deg
    align_course_sigma_deg: float = 10.0
    #: while the heading is pending, match the inertial velocity changes to the GNSS ones
    #: (slamnav/ins/heading_match.py) and take that heading once its 1-sigma is within
    #: align_course_sigma_deg; the course is then used only above align_min_speed_mps (or when
    #: the matching window fills without converging: a straight steady track)
    align_velocity_match: bool = True
    #: initial state for init_mode = "config": [lat_deg, lon_deg, h_m] of the IMU, NED m/s,
    #: [roll, pitch, yaw] deg, and optionally [t] (relative s; empty: the first IMU sample)
    init_lla_deg: tuple[float, ...] = ()
    init_vel_n: tuple[float, ...] = (0.0, 0.0, 0.0)
    init_rpy_deg: tuple[float, ...] = ()
    init_time_s: tuple[float, ...] = ()
    init_pos_sigma_m: float = 5.0
    init_vel_sigma_mps: float = 0.5
    init_att_sigma_deg: tuple[float, ...] = (2.0, 2.0, 10.0)

    def __post_init__(self):
        c = SectionChecker(self, "ekf")
        if "+" not in self.states and self.states not in STATE_PRESETS:
            c.fail("states", f"must be one of {', '.join(STATE_PRESETS)} or blocks joined by '+', "
                             f"got {self.states!r}")
        c.positive("cov_output_interval_s", "cov_rate_hz", "imu_gap_factor", "instrument_rw_time_s",
                   "align_static_s", "align_min_speed_mps", "align_course_sigma_deg",
                   "gyrocompass_max_sigma_deg", "init_pos_sigma_m", "init_vel_sigma_mps",
                   "eps_max_inflation", "consider_window_s", "standstill_gyro_factor",
                   "standstill_accel_factor", "standstill_max_speed_mps", "zupt_interval_s",
                   "zupt_sigma_mps", "zaru_sigma_floor_dph", "gnss_reset_timeout_s",
                   "gnss_outage_s", "nhc_sigma_mps", "nhc_interval_s")
        c.nonnegative("gnss_pos_sigma_floor_m", "gnss_vel_sigma_floor_mps", "default_scale_sigma_ppm",
                      "gyro_gdep_sigma_dph_per_g")
        c.finite(*FROM_SPEC_IF_NEGATIVE)
        legacy_none(self, negative=FROM_SPEC_IF_NEGATIVE, zero=FROM_SPEC_IF_ZERO)
        c.sigmas_bounded()
        if not 0 <= self.gate_probability < 1:
            c.fail("gate_probability", "must be in [0, 1)")
        parse_consider_states(self.consider_states)
        c.one_of("rate_integration", RATE_INTEGRATION)
        c.one_of("init_mode", INIT_MODES)
        self._check_init(c)
        if self.eps_window < 2:
            c.fail("eps_window", "must be >= 2")
        if not 0 < self.eps_probability < 1:
            c.fail("eps_probability", "must be in (0, 1)")
        if self.gate_max_consecutive_rejections < 1:
            c.fail("gate_max_consecutive_rejections", "must be >= 1")

    def _check_init(self, c: SectionChecker) -> None:
        if self.init_mode == "config":
            if len(self.init_lla_deg) != 3:
                c.fail("init_lla_deg", "init_mode = 'config' needs [lat_deg, lon_deg, h_m]")
            if len(self.init_rpy_deg) != 3:
                c.fail("init_rpy_deg", "init_mode = 'config' needs [roll, pitch, yaw] in degrees")
        if len(self.init_time_s) > 1:
            c.fail("init_time_s", "must be empty or [t]")
        if len(self.init_vel_n) != 3:
            c.fail("init_vel_n", "must have 3 elements")
        if len(self.init_att_sigma_deg) != 3:
            c.fail("init_att_sigma_deg", "must have 3 elements")
