"""Consider-noise of the unestimated instrument errors: which terms each layout considers, and
the compiled kernel's injected variance against the variance a random constant times a known
signal really adds (sigma^2 (swept angle)^2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ekf_simkit import layout_of
from slamnav import frames
from slamnav.ekf import _propagate
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.consider import ConsiderNoise, build_consider
from slamnav.errors import ConfigError
from slamnav.imu_belief import ekf_belief
from slamnav.imu_presets import preset
from slamnav.types import G0_STD

DPH = math.pi / 180.0 / 3600.0


def test_paper25_considers_exactly_the_unestimated_terms():
    """With consider_states = "" every unestimated term is consider-noise."""
    noise = preset("tactical")
    lay = layout_of(EkfConfig(consider_states=""), noise)
    assert lay.n_consider == 0 and lay.n_total == lay.n == 25
    c = lay.consider
    off = ~np.eye(3, dtype=bool)
    # gyro misalignment: all six, 3 x 150 ppm = 0.45 mrad; scale factors are states
    np.testing.assert_allclose(c.c_w[off], (0.45e-3) ** 2)
    assert np.all(np.diag(c.c_w) == 0.0)
    # g-dependent drift: every term but the vertical gyro's axial one (a state), 1 deg/h per g
    expect = np.full((3, 3), (1.0 * DPH / G0_STD) ** 2)
    expect[2, 2] = 0.0
    np.testing.assert_allclose(c.c_gf, expect)
    np.testing.assert_allclose(c.c_ae, (0.1 * DPH / G0_STD ** 2) ** 2)
    # accelerometer misalignment: the paper's three (FRD (2,0), (2,1), (1,0)) are states
    expect = np.zeros((3, 3))
    expect[0, 1] = expect[0, 2] = expect[1, 2] = 1e-6
    np.testing.assert_allclose(c.c_af, expect)


def test_default_carries_gyro_misalignment_as_schmidt_states():
    """Default paper25: 25 estimated states + the 6 gyro non-orthogonality terms as consider
    states (prior 0.45 mrad = 3 x 150 ppm), which then leave the consider-noise."""
    noise = preset("tactical")
    lay = layout_of(EkfConfig(), noise)
    assert lay.n == 25 and lay.n_noise == 21 and lay.n_consider == 6 and lay.n_total == 31
    # codes 9 type + 3 a + j: type 0, every (a, j) with a != j
    assert sorted(lay.consider_code.tolist()) == [1, 2, 3, 5, 6, 7]
    np.testing.assert_allclose(lay.consider_sigma0, 0.45e-3)
    assert np.all(lay.consider.c_w == 0.0)
    ref = layout_of(EkfConfig(consider_states=""), noise).consider
    np.testing.assert_array_equal(lay.consider.c_gf, ref.c_gf)
    np.testing.assert_array_equal(lay.consider.c_af, ref.c_af)
    # all three kinds: g-dependent (8 unestimated in paper25) and the 3 unlisted accel ones
    lay = layout_of(EkfConfig(consider_states="gyro_misalign+gyro_gdep+accel_misalign"), noise)
    assert lay.n_consider == 6 + 8 + 3
    assert 9 + 3 * 2 + 2 not in lay.consider_code  # the vertical gyro's axial term is a state
    assert sorted(c for c in lay.consider_code if c >= 18) == [19, 20, 23]
    assert not lay.consider.c_gf.any() and not (lay.consider.c_af * ~np.eye(3, dtype=bool)).any()
    with pytest.raises(ConfigError, match="consider_states"):
        EkfConfig(consider_states="gyro_bogus")


def test_other_layouts_and_switches():
    noise = preset("tactical")
    c = layout_of(EkfConfig(states="ins15"), noise).consider
    np.testing.assert_allclose(np.diag(c.c_w), 150e-6 ** 2)  # unestimated gyro scale factors
    np.testing.assert_allclose(np.diag(c.c_af), 300e-6 ** 2)
    assert np.all(c.c_af[~np.eye(3, dtype=bool)] == 1e-6)  # all six accel misalignments
    c = layout_of(EkfConfig(states="paper25a"), noise).consider
    assert np.all(np.diag(c.c_gf) == 0.0) and c.c_gf[0, 1] > 0  # g-dependent triad estimated
    assert c.c_w[2, 2] == 0.0 and c.c_w[0, 0] == pytest.approx(150e-6 ** 2)
    cfg = EkfConfig(states="ins15", gyro_misalign_sigma_mrad=0.0, consider_states="",
                    consider_gyro_gdep=False,
                    consider_accel_misalign=False, consider_scale=False,
                    gyro_aniso_sigma_dph_per_g2=0.0)
    c = build_consider(cfg, ekf_belief(noise, cfg), layout_of(cfg, noise).par_index)
    assert not (c.c_w.any() or c.c_gf.any() or c.c_ae.any() or c.c_af.any())
    with pytest.raises(ConfigError, match="consider_window_s"):
        EkfConfig(consider_window_s=0.0)


def _run(rates, T_each, cons, P, c: ConsiderNoise):
    """Propagate a level, resting platform through constant-rate pieces; return the attitude
    block of P (NED) after each piece. No other noise: qc = 0, no decay."""
    lay = layout_of(EkfConfig(states="ins15"), preset("tactical"))
    nav = np.concatenate([[math.radians(50.0), 0.1, 100.0], np.zeros(3), [1.0, 0.0, 0.0, 0.0]])
    out = []
    h = 0.005
    for w in rates:
        N = int(round(T_each / h))
        dt = np.full(N + 1, h)
        dt[0] = 0.0
        dth = np.tile(np.asarray(w) * h, (N + 1, 1))
        dvel = np.tile(np.array([0.0, 0.0, -G0_STD]) * h, (N + 1, 1))
        _propagate.propagate(nav, np.zeros(18), P, np.eye(lay.n), np.zeros(6), dth, dvel, dt, 1,
                             N + 1, 10, 1.0, lay.par_index, np.zeros(lay.n), np.zeros(lay.n),
                             np.arange(9), np.zeros((N + 1, 10)), np.zeros((N + 1, 9)),
                             np.zeros(6), cons, c.c_w, c.c_gf, c.c_ae, c.c_af, c.tau,
                             np.zeros(0, dtype=np.int64))
        out.append(P[6:9, 6:9].copy())
    return out


def test_kernel_injects_the_swept_angle_variance():
    """A 0.2 rad roll about body x with 0.5 mrad misalignments: body y and z each get
    sigma^2 phi^2; rolling back (the swept angle returns to 0) adds nothing."""
    s = 0.5e-3
    c_w = np.full((3, 3), s ** 2)
    np.fill_diagonal(c_w, 0.0)
    z = np.zeros((3, 3))
    c = ConsiderNoise(c_w, z, np.zeros(3), z, 1e9)
    P = np.zeros((15, 15))
    cons = np.zeros(9)
    after_in, after_out = _run([(0.1, 0.0, 0.0), (-0.1, 0.0, 0.0)], 2.0, cons, P, c)
    assert np.trace(after_in) == pytest.approx(2 * s ** 2 * 0.2 ** 2, rel=0.02)
    assert np.trace(after_out) == pytest.approx(np.trace(after_in), rel=0.02)
    # the variance is on the axes the misalignment couples into (body y, z = NED E, D rolled)
    R = frames.euler_to_dcm([0.2, 0.0, 0.0])
    Pb = R.T @ after_in @ R
    assert Pb[0, 0] < 1e-3 * Pb[1, 1]


def test_kernel_sustained_rate_is_gauss_markov_density():
    """A sustained rate w for many leak times tau: density 2 sigma^2 w^2 tau per coupled axis
    (the white-noise equivalent of a first-order Gauss-Markov error of std sigma w)."""
    s, w, tau = 0.5e-3, 0.05, 5.0
    c_w = np.full((3, 3), s ** 2)
    np.fill_diagonal(c_w, 0.0)
    z = np.zeros((3, 3))
    c = ConsiderNoise(c_w, z, np.zeros(3), z, tau)
    P = np.zeros((15, 15))
    P1, P2 = _run([(0.0, 0.0, w), (0.0, 0.0, w)], 40.0, np.zeros(9), P, c)
    growth = (np.trace(P2) - np.trace(P1)) / 40.0
    assert growth == pytest.approx(2 * 2 * s ** 2 * w ** 2 * tau, rel=0.03)
