"""Every factor the graph builds, checked against central-difference Jacobians, and the noise
mappings checked against Monte Carlo / independent formulas."""

import gtsam
import numpy as np
import pytest

from graph_numdiff import check_factor
from slamnav import frames, geo
from slamnav.config.graph import GraphConfig
from slamnav.imu_belief import graph_belief
from slamnav.graph import factors as fb
from slamnav.graph.imu import bias_to_gtsam, imu_factor, make_params, preintegrate
from slamnav.graph.keys import B, L, V, X
from slamnav.graph import landmark_factors
from slamnav.graph.landmark_factors import bearing_range_measurement
from slamnav.graph.output import nav_covariance
from slamnav.graph.tangent import TangentFrame
from slamnav.imu_presets import preset
from slamnav.mapping import geometry as geom

ARM = np.array([0.5, 0.2, -0.4])


def _pose(rng):
    return gtsam.Pose3(gtsam.Rot3(frames.so3_exp(rng.normal(0, 0.5, 3))), rng.normal(0, 10, 3))


def test_gnss_position_factor_jacobian_and_value():
    rng = np.random.default_rng(2)
    pose = _pose(rng)
    v = gtsam.Values()
    v.insert(X(0), pose)
    z = pose.translation() + pose.rotation().matrix() @ ARM
    f = fb.gnss_position_factor(0, z, np.diag([1.0, 2.0, 3.0]), ARM, "none", 1.0)
    np.testing.assert_allclose(f.unwhitenedError(v), 0.0, atol=1e-12)
    check_factor(f, v)


def test_lever_arm_velocity_matches_time_derivative():
    rng = np.random.default_rng(3)
    R0 = frames.so3_exp(rng.normal(0, 1, 3))
    w = rng.normal(0, 0.5, 3)
    h = 1e-6
    num = (R0 @ frames.so3_exp(w * h) @ ARM - R0 @ frames.so3_exp(-w * h) @ ARM) / (2 * h)
    np.testing.assert_allclose(fb.lever_arm_velocity_n0(R0, w, ARM), num, atol=1e-8)


def test_velocity_and_priors_jacobians():
    rng = np.random.default_rng(4)
    v = gtsam.Values()
    pose = _pose(rng)
    v.insert(X(0), pose)
    v.insert(V(0), rng.normal(0, 5, 3))
    v.insert(B(0), bias_to_gtsam(rng.normal(0, 1e-3, 3), rng.normal(0, 1e-2, 3)))
    C = np.array([[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 0.5]])
    check_factor(fb.gnss_velocity_factor(0, np.ones(3), C, np.zeros(3), "none", 1.0), v)
    pp = fb.pose_prior_factor(0, _pose(rng), np.diag([1e-3, 1e-3, 0.1]), np.eye(3))
    check_factor(pp, v)
    check_factor(fb.bias_prior_factor(0, bias_to_gtsam(np.zeros(3), np.zeros(3)), 0.01, 1e-4), v)


def test_pose_prior_covariance_is_in_nav_frame():
    """A yaw-only (nav down-axis) perturbation of the prior mean costs by the yaw sigma."""
    R = frames.euler_to_dcm(np.array([0.4, -0.3, 1.0]))
    pose = gtsam.Pose3(gtsam.Rot3(R), np.zeros(3))
    f = fb.pose_prior_factor(0, pose, np.diag([0.01**2, 0.01**2, 0.5**2]), np.eye(3))
    for axis, sig in ((2, 0.5), (0, 0.01)):
        d = np.zeros(3)
        d[axis] = 1e-3
        v = gtsam.Values()
        v.insert(X(0), gtsam.Pose3(gtsam.Rot3(frames.so3_exp(d) @ R), np.zeros(3)))
        assert 2 * f.error(v) == pytest.approx((1e-3 / sig) ** 2, rel=1e-4)


@pytest.mark.parametrize("kernel", ["huber", "cauchy"])
def test_kernel_weight_and_loss_match_gtsam(kernel):
    k = 2.0
    est = (gtsam.noiseModel.mEstimator.Huber.Create(k) if kernel == "huber"
           else gtsam.noiseModel.mEstimator.Cauchy.Create(k))
    d = np.array([0.1, 1.0, 2.5, 10.0, 100.0])
    np.testing.assert_allclose(fb.kernel_weight(kernel, k, d), [est.weight(x) for x in d], rtol=1e-12)
    # the robust model applies the kernel to the Mahalanobis norm of the whole residual
    C = np.diag([1.0, 4.0, 9.0])
    v = gtsam.Values()
    v.insert(X(0), gtsam.Pose3())
    z = np.array([3.0, -4.0, 6.0])
    f = fb.gnss_position_factor(0, z, C, np.zeros(3), kernel, k)
    dist = fb.mahalanobis(-z, C)
    assert f.error(v) == pytest.approx(est.loss(float(dist)), rel=1e-9)


def test_combined_imu_factor_with_earth_model_jacobians():
    fr = TangentFrame(np.array([0.8, 0.15, 300.0]))
    rng = np.random.default_rng(5)
    p = make_params(graph_belief(preset("tactical"), GraphConfig()),
                    fr.gravity_n0(np.array([1000.0, 2000.0, -50.0])),
                    fr.omega_ie_n0, 1e-3)
    n = 25
    pim = preintegrate(p, bias_to_gtsam(np.zeros(3), np.zeros(3)),
                       rng.normal([0, 0, -9.8], 0.5, (n, 3)), rng.normal(0, 0.1, (n, 3)),
                       np.full(n, 0.01))
    f = imu_factor(0, 1, pim)
    v = gtsam.Values()
    for k in (0, 1):
        v.insert(X(k), _pose(rng))
        v.insert(V(k), rng.normal(0, 10, 3))
        v.insert(B(k), bias_to_gtsam(rng.normal(0, 1e-3, 3), rng.normal(0, 1e-2, 3)))
    check_factor(f, v, rtol=2e-3, atol=2e-5, h=1e-5)
    np.testing.assert_allclose(p.n_gravity, fr.gravity_n0(np.array([1000.0, 2000.0, -50.0])))


def test_tangent_frame_gravity_turns_with_distance():
    fr = TangentFrame(np.array([np.radians(45.0), 0.1, 0.0]))
    g0 = fr.gravity_n0(np.zeros(3))
    g1 = fr.gravity_n0(np.array([6400.0, 0.0, 0.0]))
    ang = np.arccos(g0 @ g1 / np.linalg.norm(g0) / np.linalg.norm(g1))
    # 6.4 km along the meridian turns the vertical by 6400 / (R_M) rad
    r_m, _ = geo.radii(np.radians(45.0))
    assert ang == pytest.approx(6400.0 / r_m, rel=2e-3)
    lla = np.array([[0.8, 0.2, 100.0], [-0.3, 2.0, 5000.0]])
    np.testing.assert_allclose(fr.to_lla(fr.from_lla(lla)), lla, atol=1e-9)


def test_bearing_range_factor_noise_mapping_is_whitening():
    """Monte Carlo: the factor's whitened error of noisy sensor measurements has unit covariance."""
    rng = np.random.default_rng(6)
    R_bs = frames.euler_to_dcm(np.array([0.1, -0.6, 0.3]))
    arm = np.array([0.3, -0.1, 0.2])
    pose = _pose(rng)
    lm = pose.transformFrom(np.array([40.0, 10.0, 20.0]))
    p_b_true = pose.transformTo(lm)
    z_true = geom.point_s_to_rb(R_bs.T @ (p_b_true - arm))
    sig = np.array([0.5, 0.01, 0.02])
    v = gtsam.Values()
    v.insert(X(0), pose)
    v.insert(L(0), lm)
    W = []
    for _ in range(3000):
        z = z_true + rng.normal(0, 1, 3) * sig
        p_b, C = geom.rb_to_body(z, sig, R_bs, arm)
        u3, r, cov = bearing_range_measurement(p_b, C)
        f = gtsam.BearingRangeFactor3D(X(0), L(0), u3, r, gtsam.noiseModel.Gaussian.Covariance(cov))
        W.append(f.whitenedError(v))
    W = np.array(W)
    np.testing.assert_allclose(np.cov(W.T), np.eye(3), atol=0.12)
    # Jacobians at the noise-free measurement (gtsam's Unit3 chart derivative is exact there)
    p_b, C = geom.rb_to_body(z_true, sig, R_bs, arm)
    u3, r, cov = bearing_range_measurement(p_b, C)
    f = gtsam.BearingRangeFactor3D(X(0), L(0), u3, r, gtsam.noiseModel.Gaussian.Covariance(cov))
    np.testing.assert_allclose(f.unwhitenedError(v), 0.0, atol=1e-9)
    check_factor(f, v, rtol=1e-3)


def test_projection_factor_with_mounting():
    rng = np.random.default_rng(7)
    R_bs = frames.R_body_from_axes("rdf")  # camera x right, y down, z forward
    arm = np.array([0.2, 0.0, 0.1])
    pose = _pose(rng)
    p_b = np.array([30.0, 2.0, 5.0])
    lm = pose.transformFrom(p_b)
    uv = geom.project_pixel(R_bs.T @ (p_b - arm), 800.0, 810.0, 320.0, 240.0)
    f = gtsam.GenericProjectionFactorCal3_S2(uv, gtsam.noiseModel.Isotropic.Sigma(2, 1.0), X(0), L(0),
                                             gtsam.Cal3_S2(800.0, 810.0, 0.0, 320.0, 240.0), False,
                                             False, gtsam.Pose3(gtsam.Rot3(R_bs), arm))
    v = gtsam.Values()
    v.insert(X(0), pose)
    v.insert(L(0), lm)
    np.testing.assert_allclose(f.unwhitenedError(v), 0.0, atol=1e-9)
    v2 = gtsam.Values()
    v2.insert(X(0), pose)
    v2.insert(L(0), lm + np.array([0.5, -0.3, 0.2]))
    check_factor(f, v2, rtol=1e-3)


def test_nav_covariance_conversion_monte_carlo():
    """gtsam tangent covariance -> [dp_n, dv_n, dtheta_n] in local NED, against sampling."""
    rng = np.random.default_rng(8)
    fr = TangentFrame(np.array([0.7, 0.3, 100.0]))
    pose = gtsam.Pose3(gtsam.Rot3(frames.euler_to_dcm(np.array([0.2, 0.1, 2.0]))),
                       np.array([3000.0, -2000.0, -100.0]))
    vel = np.array([30.0, 5.0, 1.0])
    A = rng.normal(0, 1, (9, 9)) * np.r_[np.full(3, 1e-3), np.full(3, 0.5), np.full(3, 0.1)][:, None]
    cov = A @ A.T
    nav = nav_covariance(fr, pose.rotation().matrix()[None], pose.translation()[None], cov[None])[0]
    lla0 = fr.to_lla(pose.translation())
    R_nn0 = fr.R_n0n(lla0).T
    E = []
    for d in rng.multivariate_normal(np.zeros(9), cov, 4000):
        ps = pose.retract(d[:6])
        vs = vel + d[6:]
        dp = geo.lla_diff_to_ned(fr.to_lla(ps.translation()), lla0)
        dth = frames.attitude_error_n(R_nn0 @ ps.rotation().matrix(), R_nn0 @ pose.rotation().matrix())
        E.append(np.r_[dp, R_nn0 @ (vs - vel), dth])
    E = np.array(E)
    sd = np.sqrt(np.diag(nav))
    np.testing.assert_allclose(np.cov(E.T) / np.outer(sd, sd), nav / np.outer(sd, sd), atol=0.08)


def test_batched_bearing_range_measurements_match_one_by_one():
    """The vectorised measurement mapping of the landmark builder equals the first-order map
    written out point by point (gtsam's own Unit3 basis, J = [B^T / r; p^T / r])."""
    rng = np.random.default_rng(11)
    p_b = rng.normal(0.0, 50.0, (40, 3))
    A = rng.normal(0.0, 0.3, (40, 3, 3))
    C = A @ np.swapaxes(A, 1, 2) + 0.01 * np.eye(3)
    u3s, r, cov = landmark_factors.bearing_range_measurements(p_b, C)
    for n in range(40):
        rn = np.linalg.norm(p_b[n])
        Bm = gtsam.Unit3(p_b[n]).basis()
        J = np.vstack([Bm.T / rn, p_b[n][None, :] / rn])
        np.testing.assert_allclose(cov[n], J @ C[n] @ J.T, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(u3s[n].point3(), p_b[n] / rn, atol=1e-15)
        assert r[n] == rn
