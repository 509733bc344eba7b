"""The RTS backward pass over a closed-loop (error-state, reset-after-feedback) forward filter
equals the batch least-squares solution on a linear-Gaussian system."""

from __future__ import annotations

import numpy as np

from slamnav.ekf.rts import rts_backward


def _system(rng, n=4, m=2, E=40):
    dt = 0.5
    Phi = np.eye(n)
    Phi[0, 1] = Phi[2, 3] = dt
    Phi[1, 3] = 0.1 * dt
    Q = np.diag(rng.uniform(0.01, 0.1, n))
    H = rng.normal(size=(m, n))
    R = np.diag(rng.uniform(0.05, 0.3, m))
    P0 = np.diag(rng.uniform(0.5, 2.0, n))
    x = rng.multivariate_normal(np.zeros(n), P0)
    xs, zs = [], []
    for i in range(E):
        if i:
            x = Phi @ x + rng.multivariate_normal(np.zeros(n), Q)
        xs.append(x)
        zs.append(H @ x + rng.multivariate_normal(np.zeros(m), R) if i % 3 != 2 else None)
    return Phi, Q, H, R, P0, np.array(xs), zs


def _closed_loop_forward(Phi, Q, H, R, P0, zs):
    """The forward pass as the EKF runs it: a nominal state X propagated by Phi, the error
    state e = X - x (mean 0 after each feedback), z = H X - z_meas, X+ = X- - dx."""
    n = P0.shape[0]
    E = len(zs)
    X = np.zeros(n)  # prior mean 0
    P = P0.copy()
    out = dict(P_minus=np.empty((E, n, n)), P_plus=np.empty((E, n, n)), Phi=np.empty((E, n, n)),
               dx=np.zeros((E, n)), X_plus=np.empty((E, n)))
    for i, z in enumerate(zs):
        if i:
            X = Phi @ X
            P = Phi @ P @ Phi.T + Q
        out["Phi"][i] = Phi if i else np.eye(n)
        out["P_minus"][i] = P
        if z is not None:
            S = H @ P @ H.T + R
            K = P @ H.T @ np.linalg.inv(S)
            dx = K @ (H @ X - z)
            X = X - dx
            IKH = np.eye(n) - K @ H
            P = IKH @ P @ IKH.T + K @ R @ K.T
            out["dx"][i] = dx
        out["P_plus"][i] = P
        out["X_plus"][i] = X
    return out


def _batch(Phi, Q, H, R, P0, zs):
    """argmin |x0|^2_P0 + sum |x_{i+1} - Phi x_i|^2_Q + sum |z_i - H x_i|^2_R (dense)."""
    n = P0.shape[0]
    E = len(zs)
    rows, rhs = [], []

    def block(i, M):
        r = np.zeros((M.shape[0], E * n))
        r[:, i * n:(i + 1) * n] = M
        return r

    L0 = np.linalg.cholesky(np.linalg.inv(P0)).T
    rows.append(block(0, L0))
    rhs.append(np.zeros(n))
    Lq = np.linalg.cholesky(np.linalg.inv(Q)).T
    Lr = np.linalg.cholesky(np.linalg.inv(R)).T
    for i in range(1, E):
        rows.append(block(i, Lq) - block(i - 1, Lq @ Phi))
        rhs.append(np.zeros(n))
    for i, z in enumerate(zs):
        if z is not None:
            rows.append(block(i, Lr @ H))
            rhs.append(Lr @ z)
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    x = np.linalg.lstsq(A, b, rcond=None)[0].reshape(E, n)
    cov = np.linalg.inv(A.T @ A)
    return x, np.array([cov[i * n:(i + 1) * n, i * n:(i + 1) * n] for i in range(E)])


def test_rts_over_the_closed_loop_filter_equals_batch_least_squares():
    rng = np.random.default_rng(11)
    Phi, Q, H, R, P0, x_true, zs = _system(rng)
    f = _closed_loop_forward(Phi, Q, H, R, P0, zs)
    e_s, e_m, P_s = rts_backward(f["P_plus"], f["P_minus"], f["Phi"], f["dx"])
    x_rts = f["X_plus"] - e_s
    x_ls, cov_ls = _batch(Phi, Q, H, R, P0, zs)
    np.testing.assert_allclose(x_rts, x_ls, atol=1e-9)
    np.testing.assert_allclose(P_s, cov_ls, atol=1e-9)
    # the end-of-segment errors: relative to the predicted nominal X-_{i+1} = Phi X+_i
    for i in range(1, len(zs)):
        np.testing.assert_allclose(Phi @ f["X_plus"][i - 1] - e_m[i], x_ls[i], atol=1e-9)
    # and the smoother is better than the filter against the truth, here
    assert np.mean((x_rts - x_true) ** 2) < np.mean((f["X_plus"] - x_true) ** 2)
