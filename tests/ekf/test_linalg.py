"""The loop Cholesky kernels of the measurement update against numpy.linalg."""

import numpy as np
import pytest

from slamnav.ekf._linalg import cholesky, quad_form_inv, right_solve


def _spd(rng, m, cond):
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    return (Q * np.geomspace(1.0, cond, m)) @ Q.T


@pytest.mark.parametrize("m", [1, 3, 6])
@pytest.mark.parametrize("cond", [1.0, 1e4, 1e9])
def test_against_numpy(m, cond):
    rng = np.random.default_rng(m)
    S = _spd(rng, m, cond)
    S = 0.5 * (S + S.T)
    L = cholesky(S)
    assert np.array_equal(L, np.tril(L))
    np.testing.assert_allclose(L @ L.T, S, rtol=0, atol=1e-14 * np.abs(S).max())
    if cond <= 1e4:
        np.testing.assert_allclose(L, np.linalg.cholesky(S), rtol=1e-10)
    z = rng.normal(size=m)
    assert quad_form_inv(L, z) == pytest.approx(z @ np.linalg.solve(S, z), rel=1e-12 * cond)
    B = rng.normal(size=(25, m))
    np.testing.assert_allclose(right_solve(B, L), np.linalg.solve(S, B.T).T,
                               rtol=1e-12 * cond, atol=1e-12 * cond)


def test_not_positive_definite_is_refused():
    with pytest.raises(ValueError, match="positive definite"):
        cholesky(np.array([[1.0, 2.0], [2.0, 1.0]]))
