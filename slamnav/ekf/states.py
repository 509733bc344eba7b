"""The filter's error state, built from named blocks.

Always first: ``pos`` (dp_n, m NED), ``vel`` (dv_n, m/s NED), ``att`` (dtheta_n, rad; project
convention ``R_est = Exp(dtheta_n) R_true``). Then instrument-error blocks, each a slice of the
18 instrument parameters of :mod:`slamnav.ins._kernels` (body FRD, "measured minus true"):

====================  ====  ====================================  ========================
block                 size  parameter                             driving noise
====================  ====  ====================================  ========================
gyro_bias             3     gyro drift b_g, rad/s                  Gauss-Markov (triad)
gyro_scale            3     gyro scale factor dK                   random walk (triad)
gyro_scale_vertical   1     scale factor of the vertical gyro      none (random constant)
accel_bias            3     accelerometer offset, m/s^2            Gauss-Markov (triad)
accel_scale           3     accelerometer scale factor dQ          random walk (triad)
accel_misalign        3     (delta_yx, delta_yz, delta_zx), rad    random walk (triad)
gyro_gdep             3     g-dependent drift, rad/s per g         random walk (triad)
gyro_gdep_vertical    1     g-dependent drift, vertical gyro       none (random constant)
====================  ====  ====================================  ========================

"Vertical gyro" is the paper's y (normal) axis = body FRD -z. Noise inputs: gyro and
accelerometer white noise (3 + 3) plus one driving noise per triad block, so the default
``paper25`` (layout B of docs/ekf.md) has 25 states and 21 noise inputs, as has ``paper25a``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from ..types import G0_STD
from ..config.ekf import EkfConfig
from ..imu_belief import ImuBelief
from .consider import ConsiderNoise, build_consider, build_consider_states

#: block name -> (first parameter index in the 18-vector, size)
INSTRUMENT_BLOCKS = {
    "gyro_bias": (0, 3),
    "gyro_scale": (3, 3),
    "gyro_scale_vertical": (5, 1),
    "accel_bias": (6, 3),
    "accel_scale": (9, 3),
    "accel_misalign": (12, 3),
    "gyro_gdep": (15, 3),
    "gyro_gdep_vertical": (17, 1),
}

PRESET_BLOCKS = {
    # layout B (default): gyro drift, gyro scale, accel offset, accel scale, accel misalignment,
    # one g-dependent drift of the vertical gyro
    "paper25": ("gyro_bias", "gyro_scale", "accel_bias", "accel_scale", "accel_misalign",
                "gyro_gdep_vertical"),
    # layout A: gyro drift, accel offset, accel scale, accel misalignment, g-dependent drift
    # (3), vertical-gyro scale factor
    "paper25a": ("gyro_bias", "accel_bias", "accel_scale", "accel_misalign", "gyro_gdep",
                 "gyro_scale_vertical"),
    "ins15": ("gyro_bias", "accel_bias"),
    "kfgins21": ("gyro_bias", "accel_bias", "gyro_scale", "accel_scale"),
}

NAV_BLOCKS = (("pos", 3), ("vel", 3), ("att", 3))


@dataclass(frozen=True, eq=False)
class StateLayout:
    """Named blocks, their slices, and the filter's stochastic model for each state."""

    blocks: tuple[tuple[str, int], ...]  #: (name, size) in state order, nav blocks first
    par_index: np.ndarray  #: (n - 9,) index into the 18 instrument parameters
    decay: np.ndarray  #: (n,) 1/tau of each state's first-order Markov model (0: random walk)
    qc: np.ndarray  #: (n,) continuous white-noise density driving each state (diagonal)
    sigma0: np.ndarray  #: (n,) initial 1-sigma of the instrument states (nav entries unused)
    n_noise: int  #: number of independent noise inputs
    consider: ConsiderNoise = field(default_factory=ConsiderNoise.off)  #: unmodelled terms
    #: (k,) Schmidt consider states carried after the n estimated ones (codes of
    #: :func:`slamnav.ekf.consider.build_consider_states`) and their prior 1-sigmas
    consider_code: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    consider_sigma0: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        """Number of estimated states."""
        return int(sum(s for _, s in self.blocks))

    @property
    def n_par(self) -> int:
        """Length of the parameter vector: the 18 instrument parameters, and the aircraft-sensor
        parameters after them where the layout has their blocks (:mod:`.aircraft_states`)."""
        return max(18, int(self.par_index.max()) + 1 if self.par_index.size else 18)

    @property
    def n_consider(self) -> int:
        return int(self.consider_code.size)

    @property
    def n_total(self) -> int:
        """Size of the covariance: estimated + consider states."""
        return self.n + self.n_consider

    def slice(self, name: str) -> slice:
        i = 0
        for b, s in self.blocks:
            if b == name:
                return slice(i, i + s)
            i += s
        raise KeyError(name)

    def has(self, name: str) -> bool:
        return any(b == name for b, _ in self.blocks)

    def names(self) -> tuple[str, ...]:
        return tuple(b for b, _ in self.blocks)


def parse_blocks(states: str) -> tuple[str, ...]:
    if states in PRESET_BLOCKS:
        return PRESET_BLOCKS[states]
    names = tuple(s.strip() for s in states.split("+") if s.strip())
    for nm in names:
        if nm not in INSTRUMENT_BLOCKS:
            raise ConfigError(f"unknown state block {nm!r} (known: {', '.join(INSTRUMENT_BLOCKS)})",
                              key="ekf.states")
    used: set[int] = set()
    for nm in names:
        i0, s = INSTRUMENT_BLOCKS[nm]
        idx = set(range(i0, i0 + s))
        if used & idx:
            raise ConfigError(f"block {nm!r} overlaps another block", key="ekf.states")
        used |= idx
    return names


def level_bias_variance(cfg: EkfConfig, belief: ImuBelief,
                        names) -> tuple[np.ndarray, np.ndarray]:
    """Per body axis (FRD), the variance the unestimated ``f``-proportional terms add to the
    gyro / accelerometer bias in level flight, ``f = (0, 0, -g0)``: the g-dependent drift
    ``G_g[a, 2]`` (1-sigma ``gyro_gdep_sigma``; axis z is held by a ``gyro_gdep*`` state when
    the layout has one), the accelerometer misalignments ``M_a[a, 2]`` a layout never
    estimates (x and y: ``g0 sigma_m``) and, without an ``accel_scale`` block, the vertical
    scale factor ``g0 sigma_s`` of axis z. The consider-noise and consider states carry only
    the load beyond level flight (``df = f - (0, 0, -g0)``), so the bias prior has to hold
    that constant part.

    Only for a *split* noise spec, one that gives the instrument's misalignment sigma apart
    from its bias (``belief.*_misalign_in_spec``, as the simulator's belief does): its bias figures describe the bias alone. A single data-sheet
    bias figure (the presets, most logs) is measured at 1 g and already holds these level
    terms, so nothing is added. Zeros when ``ekf.level_bias_prior`` is false."""
    vg, va = np.zeros(3), np.zeros(3)
    if not cfg.level_bias_prior:
        return vg, va
    est = set()
    for nm in names:
        i0, s = INSTRUMENT_BLOCKS[nm]
        est |= set(range(i0, i0 + s))
    if cfg.consider_gyro_gdep and belief.gyro_misalign_in_spec:
        vg[:] = belief.gyro_gdep_sigma ** 2
        if 17 in est:  # G_g[2, 2], the vertical gyro's axial term, is a state
            vg[2] = 0.0
    if belief.accel_misalign_in_spec:
        if cfg.consider_accel_misalign:
            va[0:2] = (G0_STD * belief.accel_misalign_sigma) ** 2
        if 11 not in est and cfg.consider_scale:
            va[2] = (G0_STD * belief.accel_scale_sigma) ** 2
    return vg, va


def build_layout(cfg: EkfConfig, belief: ImuBelief) -> StateLayout:
    """The state layout of ``cfg.states`` with the stochastic model of ``belief``
    (:func:`slamnav.imu_belief.ekf_belief`)."""
    names = parse_blocks(cfg.states)
    blocks = NAV_BLOCKS + tuple((nm, INSTRUMENT_BLOCKS[nm][1]) for nm in names)
    n = sum(s for _, s in blocks)
    par_index = []
    decay = np.zeros(n)
    qc = np.zeros(n)
    sigma0 = np.zeros(n)
    qc[3:6] = belief.accel_vrw ** 2
    qc[6:9] = belief.gyro_arw ** 2
    tau = belief.bias_corr_time_s
    gm = not belief.bias_is_random_walk
    t_rw = cfg.instrument_rw_time_s
    sg, sa = belief.gyro_scale_sigma, belief.accel_scale_sigma
    sm, sgd = belief.accel_misalign_sigma, belief.gyro_gdep_sigma
    lvl_g, lvl_a = level_bias_variance(cfg, belief, names)
    n_noise = 6
    i = 9
    for nm in names:
        i0, s = INSTRUMENT_BLOCKS[nm]
        par_index.extend(range(i0, i0 + s))
        sl = slice(i, i + s)
        if nm == "gyro_bias":
            # prior: the whole bias (turn-on + in-run); driving noise: the in-run part only.
            # With a turn-on part the state does not decay: one state cannot let the in-run
            # part decay and keep the turn-on constant, and decaying the whole covariance
            # (e^{-2t/tau}) tells the filter that a constant it has not yet observed fades; the
            # in-run Gauss-Markov is then propagated as the random walk of its driving density
            # 2 s^2 / tau (the same for t << tau, conservative beyond)
            sigma0[sl] = np.sqrt(belief.gyro_bias_prior_sigma ** 2 + lvl_g)
            decay[sl] = 1.0 / tau if gm and belief.gyro_bias_turn_on_sigma == 0.0 else 0.0
            qc[sl] = belief.gyro_bias_rw ** 2
        elif nm == "accel_bias":
            sigma0[sl] = np.sqrt(belief.accel_bias_prior_sigma ** 2 + lvl_a)
            decay[sl] = 1.0 / tau if gm and belief.accel_bias_turn_on_sigma == 0.0 else 0.0
            qc[sl] = belief.accel_bias_rw ** 2
        else:
            sig = {"gyro_scale": sg, "gyro_scale_vertical": sg, "accel_scale": sa,
                   "accel_misalign": sm, "gyro_gdep": sgd, "gyro_gdep_vertical": sgd}[nm]
            sigma0[sl] = sig
            # triads get a slow random walk; single states are random constants
            qc[sl] = sig ** 2 / t_rw if s == 3 else 0.0
        if s == 3:
            n_noise += 3
        i += s
    sigma0 = np.maximum(sigma0, 1e-12)
    par_index = np.array(par_index, dtype=np.int64)
    code, sig_c = build_consider_states(cfg, belief, par_index)
    return StateLayout(blocks, par_index, decay, qc, sigma0, n_noise,
                       build_consider(cfg, belief, par_index), code, sig_c)
