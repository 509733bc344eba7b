"""Small dense linear algebra for the compiled measurement update, in plain loops.

``np.linalg.solve`` inside a numba kernel costs ~20-40 s of compilation per argument layout
(numba builds LAPACK wrappers and their error-message formatting), most of the first run's
compile pause; these loops compile in ~1 s. The innovation covariance ``S = H P H^T + R`` is
symmetric positive definite (``R`` > 0), so a Cholesky factor ``S = L L^T`` solves it stably.
Checked against ``numpy.linalg`` in ``tests/ekf/test_linalg.py``.
"""

from __future__ import annotations

import math

import numpy as np

from ..ins._blas import preload_cython_blas

preload_cython_blas()  # before numba loads its BLAS: no scipy.linalg import (see _blas)

from numba import njit


@njit(cache=True)
def cholesky(S):
    """Lower-triangular ``L`` with ``L L^T = S`` (``S`` symmetric positive definite)."""
    m = S.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            raise ValueError("innovation covariance is not positive definite")
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


@njit(cache=True)
def _forward(L, b, y):
    for i in range(b.size):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]


@njit(cache=True)
def _backward(L, y, x):
    m = y.size
    for i in range(m - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, m):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def quad_form_inv(L, z):
    """``z^T S^-1 z`` from the factor ``L`` of ``S`` (``|L^-1 z|^2``)."""
    y = np.empty(z.size)
    _forward(L, z, y)
    q = 0.0
    for i in range(z.size):
        q += y[i] * y[i]
    return q


@njit(cache=True)
def right_solve(B, L):
    """``B S^-1`` (rows of ``B``, shape (n, m)) from the factor ``L`` of the symmetric ``S``."""
    n, m = B.shape
    X = np.empty((n, m))
    y = np.empty(m)
    x = np.empty(m)
    for r in range(n):
        _forward(L, B[r], y)
        _backward(L, y, x)
        for j in range(m):
            X[r, j] = x[j]
    return X
