"""Every frame conversion both ways; rotation algebra against independent constructions."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from slamnav import frames as fr

vec = st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3).map(np.array)
angles = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1)).map(np.array)


@given(vec)
def test_nav_frame_permutations_round_trip(v):
    np.testing.assert_allclose(fr.enu_to_ned(fr.ned_to_enu(v)), v)
    np.testing.assert_allclose(fr.nue_to_ned(fr.ned_to_nue(v)), v)
    np.testing.assert_allclose(fr.flu_to_frd(fr.frd_to_flu(v)), v)
    np.testing.assert_allclose(fr.fur_to_frd(fr.frd_to_fur(v)), v)


def test_axis_permutations_meaning():
    north, east, down = np.eye(3)
    np.testing.assert_array_equal(fr.ned_to_enu(north), [0, 1, 0])
    np.testing.assert_array_equal(fr.ned_to_enu(down), [0, 0, -1])
    np.testing.assert_array_equal(fr.ned_to_nue(down), [0, -1, 0])  # paper y is Up
    np.testing.assert_array_equal(fr.ned_to_nue(east), [0, 0, 1])  # paper z is East
    fwd, right, dn = np.eye(3)
    np.testing.assert_array_equal(fr.frd_to_flu(right), [0, -1, 0])
    np.testing.assert_array_equal(fr.frd_to_fur(dn), [0, -1, 0])  # paper body y is "normal" (up)
    for R in (fr.R_ENU_NED, fr.R_NUE_NED, fr.R_FLU_FRD, fr.R_FUR_FRD):
        assert np.linalg.det(R) == pytest.approx(1.0)


def test_R_body_from_axes():
    np.testing.assert_array_equal(fr.R_body_from_axes("frd"), np.eye(3))
    np.testing.assert_array_equal(fr.R_body_from_axes("flu"), fr.R_FRD_FLU)
    R = fr.R_body_from_axes("rfu")  # sensor x points right, y forward, z up
    np.testing.assert_array_equal(R @ [1, 0, 0], [0, 1, 0])
    np.testing.assert_array_equal(R @ [0, 1, 0], [1, 0, 0])
    with pytest.raises(ValueError):
        fr.R_body_from_axes("ffd")
    with pytest.raises(ValueError):
        fr.R_body_from_axes("fru")  # left-handed


def test_euler_matches_elementary_rotations():
    r, p, y = 0.3, -0.2, 1.1
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(fr.euler_to_dcm([r, p, y]), Rz @ Ry @ Rx, atol=1e-15)
    # yaw 90 deg: the nose (body x) points east
    np.testing.assert_allclose(fr.euler_to_dcm([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # pitch up: the nose points up (negative down)
    assert (fr.euler_to_dcm([0, 0.2, 0]) @ [1, 0, 0])[2] < 0
    # right wing down: body y (right) gets a positive down component
    assert (fr.euler_to_dcm([0.2, 0, 0]) @ [0, 1, 0])[2] > 0


@settings(max_examples=80)
@given(angles)
def test_euler_dcm_quat_round_trips(rpy):
    R = fr.euler_to_dcm(rpy)
    np.testing.assert_allclose(fr.dcm_to_euler(R), rpy, atol=1e-9)
    q = fr.dcm_to_quat(R)
    np.testing.assert_allclose(fr.quat_to_dcm(q), R, atol=1e-12)
    np.testing.assert_allclose(fr.quat_to_euler(fr.euler_to_quat(rpy)), rpy, atol=1e-9)


@settings(max_examples=80)
@given(vec.map(lambda v: v / 400.0))
def test_exp_log_and_quat_rotvec(phi):
    R = fr.so3_exp(phi)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    if np.linalg.norm(phi) < np.pi - 1e-3:
        np.testing.assert_allclose(fr.so3_log(R), phi, atol=1e-9)
        np.testing.assert_allclose(fr.quat_to_rotvec(fr.rotvec_to_quat(phi)), phi, atol=1e-9)
    np.testing.assert_allclose(fr.quat_to_dcm(fr.rotvec_to_quat(phi)), R, atol=1e-12)


def test_quat_mul_composes_like_matrices():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(2, 3))
    qa, qb = fr.rotvec_to_quat(a), fr.rotvec_to_quat(b)
    np.testing.assert_allclose(fr.quat_to_dcm(fr.quat_mul(qa, qb)),
                               fr.so3_exp(a) @ fr.so3_exp(b), atol=1e-12)
    np.testing.assert_allclose(fr.quat_mul(qa, fr.quat_conj(qa)), [1, 0, 0, 0], atol=1e-15)


def test_skew_is_cross_product():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(2, 3))
    np.testing.assert_allclose(fr.skew(a) @ b, np.cross(a, b))


def test_dcm_to_quat_all_branches():
    # rotations of ~180 deg about each axis exercise every branch of Shepperd's method
    for axis in np.eye(3):
        R = fr.so3_exp(axis * (np.pi - 1e-3))
        np.testing.assert_allclose(fr.quat_to_dcm(fr.dcm_to_quat(R)), R, atol=1e-12)
    Rs = fr.so3_exp(np.random.default_rng(3).normal(size=(50, 3)))
    np.testing.assert_allclose(fr.quat_to_dcm(fr.dcm_to_quat(Rs)), Rs, atol=1e-12)


def test_attitude_error_sign_convention():
    R_true = fr.euler_to_dcm([0.1, 0.2, 0.3])
    d = np.array([1e-3, -2e-3, 5e-4])
    R_est = fr.so3_exp(d) @ R_true
    np.testing.assert_allclose(fr.attitude_error_n(R_est, R_true), d, atol=1e-12)


def test_gtsam_style_enu_flu_round_trip():
    R_nb = fr.euler_to_dcm([0.1, -0.3, 2.0])
    R2 = fr.R_nb_to_enu_flu(R_nb)
    np.testing.assert_allclose(fr.R_enu_flu_to_nb(R2), R_nb, atol=1e-15)
    v_b = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(R2 @ fr.frd_to_flu(v_b), fr.ned_to_enu(R_nb @ v_b), atol=1e-14)


def test_yaw_boundary_and_wrap():
    assert fr.yaw_deg_0_360(-np.pi / 2) == pytest.approx(270.0)
    assert fr.wrap_pi(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert fr.wrap_pi(np.pi) == pytest.approx(np.pi)


def test_euler_sigma_matches_numerical_jacobian():
    """sigma of (roll, pitch, yaw) = sqrt(diag(J C J^T)), J = d(rpy)/d(dtheta_n) by central
    differences of R_nb <- Exp(dtheta_n) R_nb (full covariance, correlations included)."""
    rng = np.random.default_rng(7)
    n, h = 200, 1e-6
    rpy = np.c_[rng.uniform(-3.0, 3.0, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-3.0, 3.0, n)]
    R_nb = fr.euler_to_dcm(rpy)
    A = rng.normal(size=(n, 3, 3)) * 1e-2
    C = A @ np.swapaxes(A, -1, -2)
    J = np.empty((n, 3, 3))
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        up, down = fr.dcm_to_euler(fr.so3_exp(d) @ R_nb), fr.dcm_to_euler(fr.so3_exp(-d) @ R_nb)
        J[:, :, i] = fr.wrap_pi(up - down) / (2 * h)
    expect = np.sqrt(np.diagonal(J @ C @ np.swapaxes(J, -1, -2), axis1=-2, axis2=-1))
    np.testing.assert_allclose(fr.euler_sigma(rpy, C), expect, rtol=1e-7)
    # leading axes are kept
    assert fr.euler_sigma(rpy[:4].reshape(2, 2, 3), C[:4].reshape(2, 2, 3, 3)).shape == (2, 2, 3)
