"""The compiled scalar twins of slamnav/ins/_kernels.py against the readable geodesy (slamnav.geo)
and rotation (slamnav.frames) functions they duplicate for numba, on random inputs."""

import math

import numpy as np
import pytest

from slamnav import frames, geo
from slamnav.ins import _kernels as k


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(7)
    lat = rng.uniform(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, 20)
    h = rng.uniform(-400.0, 20000.0, 20)
    q = frames.quat_normalize(rng.normal(size=(20, 4)))
    phi = rng.normal(size=(20, 3)) * np.logspace(-10, 0.5, 20)[:, None]
    return lat, h, q, phi


def test_radii_and_gravity(samples):
    lat, h, _, _ = samples
    for la, hh in zip(lat, h):
        r_m, r_n = k.radii_s(la)
        assert (r_m, r_n) == pytest.approx(tuple(map(float, geo.radii(la))), rel=1e-14)
        assert k.gravity_s(la, hh) == pytest.approx(float(geo.normal_gravity(la, hh)), rel=1e-14)


def test_quaternion_to_dcm_rotvec_and_product(samples):
    _, _, q, phi = samples
    R = np.empty((3, 3))
    for qi, pi, qj in zip(q, phi, np.roll(q, 1, axis=0)):
        k.quat_to_dcm_s(*qi, R)
        np.testing.assert_allclose(R, frames.quat_to_dcm(qi), rtol=0, atol=1e-15)
        np.testing.assert_allclose(k.rotvec_quat_s(*pi), frames.rotvec_to_quat(pi), rtol=0, atol=1e-15)
        np.testing.assert_allclose(k.qmul_s(*qi, *qj), frames.quat_mul(qi, qj), rtol=0, atol=1e-15)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_skew_into_is_the_cross_product_matrix(sign):
    rng = np.random.default_rng(11)
    v, u = rng.normal(size=3), rng.normal(size=3)
    out = np.full((5, 7), 9.0)
    np.fill_diagonal(out[1:4, 2:5], 0.0)
    k.skew_into(out, 1, 2, v, sign)
    np.testing.assert_allclose(out[1:4, 2:5] @ u, sign * np.cross(v, u), rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(out[1:4, 2:5], sign * frames.skew(v))
    assert (np.delete(np.delete(out, range(1, 4), 0), range(2, 5), 1) == 9.0).all()
