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
