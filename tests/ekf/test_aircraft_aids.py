"""Aircraft-sensor aiding of the EKF: every Jacobian against numerical differentiation, the
optional state blocks, the counted rejections, and what baro + mag + airspeed do to a GNSS
denial of the gnss_denied survey (shortened)."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from ekf_simkit import layout_of
from slamnav import geo
from slamnav.config.aircraft import AircraftConfig
from slamnav.config import SlamnavConfig
from slamnav.ekf.aircraft_models import (airspeed_zhr, baro_zhr, heading_zhr, sideslip_zhr,
                                         tilt_compensated_heading)
from slamnav.ekf.aircraft_states import with_aircraft_blocks
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.frames import euler_to_dcm, quat_to_dcm, quat_to_euler, rotvec_to_quat
from slamnav.imu_presets import preset
from slamnav.resources import shipped_path
from slamnav.sensor_selection import without_sensors
from slamnav.types import BaroSamples

EPS = 1e-6
N, IB, IW = 28, 25, 26
R_TRUE = euler_to_dcm(np.array([0.2, -0.15, 2.4]))
V_N = np.array([18.0, -9.0, 1.5])
W_NE = np.array([3.0, -2.0])


def _rot(i, e):
    d = np.zeros(3)
    d[i] = e
    return quat_to_dcm(rotvec_to_quat(d)) @ R_TRUE  # R_est = Exp(dtheta) R_true


def _numeric(f, H, cols, perturb):
    z0 = f(*perturb(None, 0.0))
    for c in cols:
        num = (f(*perturb(c, EPS)) - z0) / EPS
        np.testing.assert_allclose(num, H[:, c], atol=2e-5, err_msg=f"state {c}")


def test_baro_jacobian():
    z0, H, _ = baro_zhr(500.0, 12.0, 511.0, 0.5, N, IB)
    # dp_D = +e: the estimate is e below the truth; x_b = +e: the offset estimate e too small
    f = lambda h, b: baro_zhr(h, b, 511.0, 0.5, N, IB)[0]
    _numeric(f, H, [2, IB], lambda c, e: (500.0 - (e if c == 2 else 0.0),
                                           12.0 - (e if c == IB else 0.0)))
    assert np.count_nonzero(H) == 2 and z0[0] == pytest.approx(1.0)


def test_heading_jacobian_and_tilt_compensation():
    B_n = np.array([0.21, 0.015, 0.43])
    m_b = R_TRUE.T @ B_n
    decl = math.atan2(B_n[1], B_n[0])
    psi = tilt_compensated_heading(R_TRUE, m_b, decl)
    assert psi == pytest.approx(quat_to_euler_yaw(R_TRUE), abs=1e-12)
    _, H, _ = heading_zhr(R_TRUE, psi, 0.01, N)
    f = lambda R: heading_zhr(R, psi, 0.01, N)[0]
    _numeric(f, H, [6, 7, 8], lambda c, e: (R_TRUE if c is None else _rot(c - 6, e),))
    assert not H[:, :6].any() and not H[:, 9:].any()


def quat_to_euler_yaw(R):
    return math.atan2(R[1, 0], R[0, 0])


def _air_perturb(c, e):
    v, w, R = V_N.copy(), W_NE.copy(), R_TRUE
    if c is not None and 3 <= c < 6:
        v[c - 3] += e  # v_est = v_true + dv
    elif c is not None and 6 <= c < 9:
        R = _rot(c - 6, e)
    elif c is not None:
        w[c - IW] -= e  # x_w = w_true - w_est
    return v, w, R


def test_airspeed_jacobian():
    _, H, _ = airspeed_zhr(V_N, W_NE, 20.0, 0.3, N, IW)
    f = lambda v, w, R: airspeed_zhr(v, w, 20.0, 0.3, N, IW)[0]
    _numeric(f, H, [3, 4, 5, IW, IW + 1], _air_perturb)
    assert airspeed_zhr(V_N, W_NE, 0.0, 0.3, N, IW)[0][0] == pytest.approx(
        np.linalg.norm(V_N - np.r_[W_NE, 0.0]))


def test_sideslip_jacobian():
    _, H, _ = sideslip_zhr(V_N, W_NE, R_TRUE, 0.5, N, IW)
    f = lambda v, w, R: sideslip_zhr(v, w, R, 0.5, N, IW)[0]
    _numeric(f, H, [3, 4, 5, 6, 7, 8, IW, IW + 1], _air_perturb)
    # an air velocity along body x has no sideslip
    a = R_TRUE @ np.array([20.0, 0.0, 0.0])
    assert sideslip_zhr(a + np.r_[W_NE, 0.0], W_NE, R_TRUE, 0.5, N, IW)[0][0] == pytest.approx(
        0.0, abs=1e-12)


def test_aircraft_blocks_are_optional_and_drive_no_navigation_error():
    base = layout_of(EkfConfig(), preset("industrial-mems"))
    assert base.n == 25 and with_aircraft_blocks(base, (), AircraftConfig()) is base
    lay = with_aircraft_blocks(base, ("wind", "baro_bias"), AircraftConfig())
    assert lay.n == 28 and lay.names()[-2:] == ("baro_bias", "wind") and lay.n_par == 21
    assert lay.slice("baro_bias") == slice(25, 26) and lay.slice("wind") == slice(26, 28)
    assert lay.sigma0[25] == 100.0 and lay.qc[26] == pytest.approx(0.05 ** 2)


@lru_cache(maxsize=1)
def _denied_log():
    """gnss_denied shortened: 60 s of GNSS, then 60 s denied."""
    from slamnav.sim import loads_scenario, simulate
    txt = shipped_path("gnss_denied.toml").read_text().replace(
        "outages = [[200.0, 380.05]]", "outages = [[60.0, 120.0]]")
    return simulate(loads_scenario(txt), seed=1, duration_s=120.0)


def _denial_errors(log, res):
    tr, truth = res.trajectory, log.truth
    k = np.searchsorted(truth.t, tr.t)
    m = (tr.t >= 60.0) & (tr.t <= 120.0)
    ref = truth.lla[k][m][0]
    d = geo.lla_to_ned(tr.lla[m], ref) - geo.lla_to_ned(truth.lla[k][m], ref)
    dyaw = np.remainder(quat_to_euler(tr.q_nb[m])[:, 2] - quat_to_euler(truth.q_nb[k][m])[:, 2]
                        + np.pi, 2 * np.pi) - np.pi
    dv = tr.vel_n[m] - truth.vel_n[k][m]
    return (np.hypot(dv[:, 0], dv[:, 1]).max(), np.abs(d[:, 2]).max(),
            np.degrees(np.abs(dyaw).max()))


def test_aircraft_sensors_hold_the_denial():
    log = _denied_log()
    ekf = make_estimator("ekf")
    full = ekf.run(log.without_truth(), SlamnavConfig())
    bare = ekf.run(without_sensors(log, ("baro", "mag", "airspeed")).without_truth(),
                   SlamnavConfig())
    h_f, v_f, y_f = _denial_errors(log, full)
    h_b, v_b, y_b = _denial_errors(log, bare)
    c = full.diagnostics.counters
    assert c["baro_used"] > 250 and c["mag_used"] > 200 and c["airspeed_used"] > 250
    assert full.diagnostics.values["n_states"] == 28.0
    assert bare.diagnostics.values["n_states"] == 25.0 and "baro_used" not in bare.diagnostics.counters
    # baro holds the height: error and sigma bounded, while the free INS's vertical sigma grows
    sd_f = full.trajectory.pos_sigma_n[-1, 2]
    sd_b = bare.trajectory.pos_sigma_n[-1, 2]
    assert v_f < 1.0 and sd_f < 1.0 and sd_f < sd_b / 3, (v_f, v_b, sd_f, sd_b)
    assert y_f < 1.0, (y_f, y_b)
    # airspeed + wind + heading bound the horizontal velocity error (gusts, 0.5 % pitot scale)
    assert h_f < 0.5, (h_f, h_b)


def test_baro_spikes_are_rejected_and_counted():
    log = _denied_log()
    b = log.baro
    h = b.height_m.copy()
    spikes = np.arange(400, 2400, 200)  # 10 samples, 10 s apart, 80 m off
    h[spikes] += 80.0
    cfg = SlamnavConfig()
    cfg = type(cfg)(output=cfg.output, ekf=cfg.ekf, graph=cfg.graph,
                    aircraft=AircraftConfig(baro_interval_s=1.0 / 25.0))  # fuse every sample
    res = make_estimator("ekf").run(log.replace(baro=BaroSamples(b.t, h, b.sigma_m)).without_truth(),
                                    cfg)
    c = res.diagnostics.counters
    assert c["baro_rejected"] == spikes.size and c["baro_used"] > 2500
