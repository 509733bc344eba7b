"""Aircraft-sensor factors of the graph: the heading and airspeed Jacobians against numerical
differentiation of the gtsam factors themselves, the barometric factor's conversion, and a
short GNSS denial smoothed with and without the sensors."""

from __future__ import annotations

import dataclasses

import gtsam
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.eval.denial import denial_maxima
from slamnav.frames import euler_to_dcm, quat_to_euler
from slamnav.graph.air_window import AirWindow, ImuTrack, window_cov
from slamnav.graph.aircraft_errors import heading_error
from slamnav.graph.estimator import make_estimator
from slamnav.graph.keyframes import split_imu
from slamnav.graph.tangent import TangentFrame
from slamnav.sensor_selection import without_sensors

from aircraft_kit import short_denial as _short_denial

R_N0N = TangentFrame(np.radians([47.4, 8.5, 0.0]) * np.array([1, 1, 0]) + [0, 0, 600.0]).R_n0n(
    np.array([np.radians(47.41), np.radians(8.52), 650.0]))
POSE = gtsam.Pose3(gtsam.Rot3(R_N0N @ euler_to_dcm(np.array([0.1, -0.05, 1.2]))),
                   np.array([10.0, -20.0, -30.0]))
VEL = np.array([15.0, 12.0, -1.0])
WIND = np.array([3.0, -4.0])


def _numeric_jacobians(factor, values, keys):
    """Central differences of the factor's unwhitened error in each variable's tangent space."""
    out = []
    for key in keys:
        val = values.atPose3(key) if key == keys[0] else values.atVector(key)
        dim = 6 if isinstance(val, gtsam.Pose3) else val.size
        J = np.zeros((factor.dim(), dim))
        for i in range(dim):
            d = np.zeros(dim)
            d[i] = 1e-6
            vp, vm = gtsam.Values(values), gtsam.Values(values)
            if isinstance(val, gtsam.Pose3):
                vp.update(key, val.retract(d))
                vm.update(key, val.retract(-d))
            else:
                vp.update(key, val + d)
                vm.update(key, val - d)
            J[:, i] = (factor.unwhitenedError(vp) - factor.unwhitenedError(vm)) / 2e-6
        out.append(J)
    return out


def test_heading_jacobian_and_zero_at_truth():
    B_n = np.array([0.21, 0.013, 0.43])
    R_nb = R_N0N.T @ POSE.rotation().matrix()
    m_b = R_nb.T @ B_n
    decl = np.arctan2(B_n[1], B_n[0])
    assert heading_error(POSE.rotation().matrix(), R_N0N, m_b, decl)[0][0] == pytest.approx(0.0, abs=1e-12)
    # a yaw error of 2 deg in the pose is a heading error of 2 deg
    yawed = R_N0N @ euler_to_dcm(np.array([0, 0, np.radians(2.0)])) @ R_nb
    assert heading_error(yawed, R_N0N, m_b, decl)[0][0] == pytest.approx(np.radians(2.0), abs=1e-9)


def _window(kind, rows, n=7, seed=3):
    """A window of ``n`` samples with random IMU increments (rotations up to 0.3 rad)."""
    rng = np.random.default_rng(seed)
    dR = Rotation.from_rotvec(rng.normal(0, 0.15, (n, 3))).as_matrix()
    dv, dt = rng.normal(0, 2.0, (n, 3)), np.sort(rng.uniform(0, 1.2, n))
    if kind == "mag":
        z, keys = rng.normal(0, 0.3, (n, 3)) + [0.2, 0.0, 0.4], (1,)
    else:
        z, keys = rng.uniform(18, 24, n), (1, 2, 3)
    sigma = rng.uniform(0.3, 1.0, (n, rows))
    return AirWindow(kind, keys, np.arange(n), dR, dv, dt, z, sigma, R_N0N,
                     np.array([0.0, 0.0, 9.81]), 0.04, 0.7)


@pytest.mark.parametrize("kind, rows", [("mag", 1), ("airspeed", 1), ("airspeed", 2)])
def test_window_factor_jacobians(kind, rows):
    """The stacked factor's Jacobians against central differences of the gtsam factor."""
    w = _window(kind, rows)
    f = w.factor()
    v = gtsam.Values()
    v.insert(1, POSE)
    if kind == "airspeed":
        v.insert(2, VEL)
        v.insert(3, WIND)
    nums = _numeric_jacobians(f, v, list(w.keys))
    H = f.linearize(v)
    A, _ = H.jacobian()  # whitened: compare through the noise model's square-root information
    Rsq = f.noiseModel().R()
    np.testing.assert_allclose(A, Rsq @ np.hstack(nums), atol=1e-5 * np.abs(A).max())
    assert f.dim() == rows * w.dt.size


def test_window_factor_rows_are_the_samples_predicted_from_the_anchor():
    """Each row is the single-sample error at the attitude / velocity predicted from the anchor."""
    w = _window("airspeed", 2, n=4)
    v = gtsam.Values()
    v.insert(1, POSE)
    v.insert(2, VEL)
    v.insert(3, WIND)
    e = w.factor().unwhitenedError(v)
    R_a = POSE.rotation().matrix()
    for i in range(4):
        R_i = R_a @ w.dR[i]
        v_i = VEL + w.g_n0 * w.dt[i] + R_a @ w.dv[i]
        a = v_i - R_N0N[:, :2] @ WIND
        assert e[i] == pytest.approx(np.linalg.norm(a) - w.z[i], abs=1e-9)
        assert e[4 + i] == pytest.approx((R_i.T @ a)[1], abs=1e-9)


def test_window_covariance_bounds_the_information():
    """f = 0.7: however many samples, a window carries at most the information of one sample
    of sigma 0.7 s (the common part)."""
    s = np.full(400, 1.0)
    info = np.ones(400) @ np.linalg.solve(window_cov(s, 0.7), np.ones(400))
    assert 1.0 / info == pytest.approx(0.49 + 0.51 / 400, rel=1e-9)


def test_imu_increments_of_a_constant_turn_match_the_closed_form():
    """Constant yaw rate w and forward specific force a (200 Hz): dR = Rz(w t),
    dv = a/w (sin wt, 1 - cos wt, 0), from an anchor inside the track to times between samples."""
    t = np.arange(0.0, 3.0 + 1e-9, 0.005)
    w, acc = 0.5, 2.0
    seg = split_imu(t, np.array([0.0, 1.0, 2.0, 3.0]))
    gyro, accel = np.tile([0.0, 0.0, w], (t.size, 1)), np.tile([acc, 0.0, 0.0], (t.size, 1))
    tr = ImuTrack.from_segments(seg, gyro, accel)
    t_a, ts = 0.7, np.array([0.7, 1.0023, 1.5, 2.9917])
    dR, dv, dt = tr.increments(t_a, ts)
    h = ts - t_a
    np.testing.assert_allclose(dR, Rotation.from_rotvec(np.outer(h, [0, 0, w])).as_matrix(), atol=1e-12)
    ref = acc / w * np.column_stack([np.sin(w * h), 1 - np.cos(w * h), 0 * h])
    np.testing.assert_allclose(dv, ref, atol=acc * w * 0.005 * h.max())  # zero-order hold
    np.testing.assert_allclose(dt, h)


def test_barometric_factor_holds_height_plus_offset():
    """gtsam's BarometricFactor with the converted pressure is zero where the n0 height plus
    the curvature and the offset give the baro reading (module docstring)."""
    conv = gtsam.BarometricFactor()
    h0, c_k, b = 600.0, 0.35, 17.0
    z = -42.0  # 42 m above the origin plane
    h_baro = h0 - z + c_k + b
    f = gtsam.BarometricFactor(1, 2, conv.baroOut(h0 + c_k - h_baro), gtsam.noiseModel.Unit.Create(1))
    v = gtsam.Values()
    v.insert(1, gtsam.Pose3(gtsam.Rot3(), np.array([0.0, 0.0, z])))
    v.insert(2, -b)
    assert f.unwhitenedError(v)[0] == pytest.approx(0.0, abs=1e-8)
    v.update(2, -b + 0.5)
    assert f.unwhitenedError(v)[0] == pytest.approx(0.5, abs=1e-8)


@pytest.mark.parametrize("lag_s", [5.0, 1.0])
def test_fixed_lag_takes_the_aircraft_factors(lag_s):
    """The default lag, and a lag shorter than a window plus a keyframe interval: the windows
    shrink so that their anchor is still in the smoother when they come."""
    log = _short_denial()
    cfg = SlamnavConfig()
    cfg = dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, fixed_lag_s=lag_s))
    res = make_estimator("fixed-lag").run(log.without_truth(), cfg)
    c = res.diagnostics.counters
    assert c["baro_factors"] > 250 and c["mag_samples"] >= 25 * 119
    # windows of at least min(1 s, (lag - keyframe_dt) / 2), from keyframe to keyframe (every
    # 0.4 s with GNSS, every 0.25 s in the denial): 1.2 s then 1 s (50 + 60 windows), or for
    # 0.375 s: 0.4 s then 0.5 s (150 + 120)
    assert c["mag_factors"] == pytest.approx(110 if lag_s == 5.0 else 270, rel=0.03)
    m = denial_maxima(res.trajectory, log.truth, 60.0, 120.0)
    assert m.vertical_m < 1.0


def test_batch_with_aircraft_sensors_over_a_short_denial():
    log = _short_denial()

    def errors(res):
        tr, truth = res.trajectory, log.truth
        k = np.clip(np.searchsorted(truth.t, tr.t - 1e-9), 0, truth.t.size - 1)
        m = (tr.t >= 60.0) & (tr.t <= 120.0)
        ref = truth.lla[k][m][0]
        d = geo.lla_to_ned(tr.lla[m], ref) - geo.lla_to_ned(truth.lla[k][m], ref)
        dy = np.remainder(quat_to_euler(tr.q_nb[m])[:, 2] - quat_to_euler(truth.q_nb[k][m])[:, 2]
                          + np.pi, 2 * np.pi) - np.pi
        return np.abs(d[:, 2]).max(), np.degrees(np.abs(dy).max())

    est = make_estimator("batch")
    full = est.run(log.without_truth(), SlamnavConfig())
    bare = est.run(without_sensors(log, ("baro", "mag", "airspeed")).without_truth(), SlamnavConfig())
    c = full.diagnostics.counters
    assert c["baro_factors"] > 250 and c["mag_factors"] > 100 and c["airspeed_factors"] > 100
    # every sample of the 25 Hz magnetometer and the 20 Hz pitot (the pitot from 8 m/s)
    assert c["mag_samples"] >= 25 * 119 and c["airspeed_samples"] >= 20 * 119
    assert "baro_factors" not in bare.diagnostics.counters
    v_f, y_f = errors(full)
    v_b, y_b = errors(bare)
    assert v_f < 1.0 and y_f < 0.7 * y_b, (v_f, v_b, y_f, y_b)
