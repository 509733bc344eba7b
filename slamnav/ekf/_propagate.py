"""Compiled time update of the filter: mechanization at the IMU rate, covariance at a lower rate.

Over each block of ``n_cov`` IMU samples the kernel integrates the error-model Jacobian: it
accumulates ``int R dt``, ``int R_ia w_a dt``, ``int R_ia f_a dt`` and the misalignment
products, so the block's mean F holds the exact time average of every term that is linear in
the attitude and the IMU signals; the navigation part of F is evaluated at the block's end state
with the block-mean specific force. Then
``Phi = I + F T + (F T)^2 / 2 + (F T)^3 / 6`` (third order: the position <- gyro-drift
coupling is a triple integral),
``Qd`` the third-order series of Van Loan's integral, and ``P <- Phi P Phi^T + Qd``;
``Phi_seg`` accumulates the
product of the block transitions since the last stored epoch (for the RTS pass).

The kernel reads as its steps, inlined into it by numba (``inline="always"``: compiled as
one function, as before the split: ~3.5 s less first compile than separate ones): per sample
:func:`_mechanize` and :func:`_accumulate` (the block integrals, a tuple made by
:func:`_new_block`); per block :func:`_consider_noise`, :func:`_cov_step` (itself
:func:`_noise_density`, :func:`_error_jacobian`, :func:`_discretize`) and :func:`_store_sigmas`.
Grouped arguments are tuples: the block integrals ``blk`` (``SR, SRw, SRf, M1, M2, M3, sig,
SRW3, SRF3``), the error model ``model`` (``par_index, decay, qc, cons_code``) and the
consider-noise ``consider`` (``c_w, c_gf, c_ae, c_af, tau_c``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..ins._kernels import correct_increment, mech_step
from ..ins.error_model import nav_F_ned_kernel
from ..types import G0_STD


@njit(cache=True, inline="always")
def _new_block():
    """Zeroed block integrals ``(SR, SRw, SRf, M1, M2, M3, sig, SRW3, SRF3)``: ``int R dt``,
    ``int R[:, a] w_a dt``, ``int R[:, a] f_a dt``, the misalignment products, the consider
    signals (9) and, for the Schmidt states, ``int R[i, a] w_j dt`` and ``int R[i, a] f_j dt``."""
    return (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.zeros(3),
            np.zeros(3), np.zeros(9), np.zeros((3, 3, 3)), np.zeros((3, 3, 3)))


@njit(cache=True, inline="always")
def _clear_block(blk, have_c):
    """Zero the block integrals in place (the Schmidt ones only when there are such states)."""
    SR, SRw, SRf, M1, M2, M3, sig, SRW3, SRF3 = blk
    SR[:, :] = 0.0
    SRw[:, :] = 0.0
    SRf[:, :] = 0.0
    M1[:] = 0.0
    M2[:] = 0.0
    M3[:] = 0.0
    sig[:] = 0.0
    if have_c:
        SRW3[:, :, :] = 0.0
        SRF3[:, :, :] = 0.0


@njit(cache=True, inline="always")
def _mechanize(nav, par, pc, last_wf, dth_k, dvel_k, d, gap_dt, c, R):
    """One sample of the strapdown mechanization: ``c`` (6) receives the corrected increments,
    ``R`` the attitude after the sample; an interval longer than ``gap_dt`` resets the
    coning/sculling memory ``pc`` first."""
    if d > gap_dt:
        for i in range(6):
            pc[i] = 0.0
    correct_increment(dth_k, dvel_k, d, par, c)
    mech_step(nav, c[0:3], c[3:6], pc[0:3], pc[3:6], d, R)
    for i in range(6):
        pc[i] = c[i]
        last_wf[i] = c[i] / d


@njit(cache=True, inline="always")
def _accumulate(blk, R, c, d, have_c):
    """Add one sample (attitude ``R``, corrected increments ``c`` over ``d`` s) to the block
    integrals."""
    SR, SRw, SRf, M1, M2, M3, sig, SRW3, SRF3 = blk
    w0, w1, w2 = c[0] / d, c[1] / d, c[2] / d
    f0, f1, f2 = c[3] / d, c[4] / d, c[5] / d
    for i in range(3):
        SR[i, 0] += R[i, 0] * d
        SR[i, 1] += R[i, 1] * d
        SR[i, 2] += R[i, 2] * d
        SRw[i, 0] += R[i, 0] * w0 * d
        SRw[i, 1] += R[i, 1] * w1 * d
        SRw[i, 2] += R[i, 2] * w2 * d
        SRf[i, 0] += R[i, 0] * f0 * d
        SRf[i, 1] += R[i, 1] * f1 * d
        SRf[i, 2] += R[i, 2] * f2 * d
        M1[i] += R[i, 2] * f0 * d
        M2[i] += R[i, 2] * f1 * d
        M3[i] += R[i, 1] * f0 * d
    if have_c:
        for i in range(3):
            for a in range(3):
                rd = R[i, a] * d
                SRW3[i, a, 0] += rd * w0
                SRW3[i, a, 1] += rd * w1
                SRW3[i, a, 2] += rd * w2
                SRF3[i, a, 0] += rd * f0
                SRF3[i, a, 1] += rd * f1
                SRF3[i, a, 2] += rd * f2
    sig[0] += w0 * d
    sig[1] += w1 * d
    sig[2] += w2 * d
    sig[3] += f0 * d
    sig[4] += f1 * d
    sig[5] += (f2 + G0_STD) * d
    sig[6] += f1 * f2 * d
    sig[7] += f2 * f0 * d
    sig[8] += f0 * f1 * d


@njit(cache=True, inline="always")
def _consider_noise(cons, sig, T, consider):
    """The leaky integrals ``cons`` (9, in place) moved by the block's signal integrals ``sig``
    over ``T`` s; returns the body attitude and velocity variance densities (3 each) they inject
    (see :func:`propagate`)."""
    c_w, c_gf, c_ae, c_af, tau_c = consider
    inc = np.empty(9)
    qb = np.empty(3)
    qv = np.empty(3)
    dec = np.exp(-T / tau_c)
    for m in range(9):
        sd = cons[m] * dec
        cons[m] = sd + sig[m]
        inc[m] = max(cons[m] * cons[m] - sd * sd, 0.0) / T
    for i in range(3):
        qg = c_ae[i] * inc[6 + i]
        qa = 0.0
        for j in range(3):
            qg += c_w[i, j] * inc[j] + c_gf[i, j] * inc[3 + j]
            qa += c_af[i, j] * inc[3 + j]
        qb[i] = qg
        qv[i] = qa
    return qb, qv


@njit(cache=True, inline="always")
def _noise_density(n, n_est, T, SR, qc, q_att_b, q_vel_b):
    """The continuous noise: the diagonal ``qc`` plus body-axis velocity and attitude blocks
    (the consider-noise) rotated to NED with the block-mean attitude."""
    Qc = np.zeros((n, n))
    for i in range(n_est):
        Qc[i, i] = qc[i]
    for i in range(3):
        for j in range(3):
            acc = 0.0
            acv = 0.0
            for a in range(3):
                acc += SR[i, a] * SR[j, a] * q_att_b[a]
                acv += SR[i, a] * SR[j, a] * q_vel_b[a]
            Qc[6 + i, 6 + j] += acc / (T * T)
            Qc[3 + i, 3 + j] += acv / (T * T)
    return Qc


@njit(cache=True, inline="always")
def _parameter_columns(F, T, blk, par_index, decay):
    """The columns of the estimated sensor parameters (block means of the attitude-weighted
    signals) and their decay on the diagonal."""
    SR, SRw, SRf, M1, M2, M3 = blk[0], blk[1], blk[2], blk[3], blk[4], blk[5]
    for s in range(par_index.size):
        col = 9 + s
        j = par_index[s]
        kind = j // 3
        a = j % 3
        for i in range(3):
            if kind == 0:
                F[6 + i, col] = SR[i, a] / T
            elif kind == 1:
                F[6 + i, col] = SRw[i, a] / T
            elif kind == 5:
                F[6 + i, col] = SRf[i, a] / (T * G0_STD)
            elif kind == 2:
                F[3 + i, col] = SR[i, a] / T
            elif kind == 3:
                F[3 + i, col] = SRf[i, a] / T
            elif kind == 4:
                if a == 0:
                    F[3 + i, col] = M1[i] / T
                elif a == 1:
                    F[3 + i, col] = -M2[i] / T
                else:
                    F[3 + i, col] = M3[i] / T
        F[col, col] = -decay[col]


@njit(cache=True, inline="always")
def _consider_columns(F, T, SR, SRW3, SRF3, n_est, cons_code):
    """The columns of the Schmidt consider states (random constants): error on sensor axis a
    per signal j."""
    for s in range(cons_code.size):
        col = n_est + s
        code = cons_code[s]
        typ = code // 9
        a = (code // 3) % 3
        j = code % 3
        for i in range(3):
            if typ == 0:
                F[6 + i, col] = SRW3[i, a, j] / T
            else:
                v = SRF3[i, a, j]
                if j == 2:  # load df = f - (0, 0, -g0)
                    v += G0_STD * SR[i, a]
                if typ == 1:
                    F[6 + i, col] = v / (T * G0_STD)
                else:
                    F[3 + i, col] = v / T


@njit(cache=True, inline="always")
def _error_jacobian(nav, n, T, blk, model):
    """The block's mean error-model Jacobian F (n, n): the navigation part at the block's end
    state with the block-mean specific force, the sensor parameters', the consider states'."""
    par_index, decay, cons_code = model[0], model[1], model[3]
    SRf = blk[2]
    F = np.zeros((n, n))
    Fn = np.empty((9, 9))
    fn0 = (SRf[0, 0] + SRf[0, 1] + SRf[0, 2]) / T
    fn1 = (SRf[1, 0] + SRf[1, 1] + SRf[1, 2]) / T
    fn2 = (SRf[2, 0] + SRf[2, 1] + SRf[2, 2]) / T
    nav_F_ned_kernel(nav[0], nav[2], nav[3], nav[4], nav[5], fn0, fn1, fn2, Fn)
    for i in range(9):
        for j in range(9):
            F[i, j] = Fn[i, j]
    _parameter_columns(F, T, blk, par_index, decay)
    _consider_columns(F, T, blk[0], blk[7], blk[8], n - cons_code.size, cons_code)
    return F


@njit(cache=True, inline="always")
def _discretize(F, Qc, T):
    """``Phi = I + A + A^2/2 + A^3/6`` (``A = F T``) and ``Qd``, Van Loan's integral
    ``int_0^T e^{Fs} Qc e^{F's} ds / T`` to third order (Taylor series)."""
    n = F.shape[0]
    A = F * T
    A2 = A @ A
    Phi = A + 0.5 * A2 + (A2 @ A) / 6.0
    for i in range(n):
        Phi[i, i] += 1.0
    AQ = A @ Qc
    A2Q = A2 @ Qc
    AQAt = AQ @ A.T
    Qd = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            Qd[i, j] = (Qc[i, j] + 0.5 * (AQ[i, j] + AQ[j, i])
                        + (A2Q[i, j] + A2Q[j, i] + 2.0 * AQAt[i, j]) / 6.0)
    return Phi, Qd


@njit(cache=True)
def _cov_step(nav, P, Phi_seg, T, blk, model, q_att_b, q_vel_b):
    """``P <- Phi P Phi^T + T Qd`` over a block of ``T`` s (symmetrised), ``Phi_seg <- Phi Phi_seg``."""
    n = P.shape[0]
    Qc = _noise_density(n, n - model[3].size, T, blk[0], model[2], q_att_b, q_vel_b)
    Phi, Qd = _discretize(_error_jacobian(nav, n, T, blk, model), Qc, T)
    Pn = Phi @ P @ Phi.T + T * Qd
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.5 * (Pn[i, j] + Pn[j, i])
    Ps = Phi @ Phi_seg
    for i in range(n):  # element copy: a slice assignment compiles numba's shape-error text
        for j in range(n):
            Phi_seg[i, j] = Ps[i, j]


@njit(cache=True, inline="always")
def _store_sigmas(out_sig, k_from, k_to, P, sig_idx):
    """Rows ``k_from .. k_to-1`` of ``out_sig`` receive the 1-sigmas of the states ``sig_idx``."""
    for kk in range(k_from, k_to):
        for i in range(out_sig.shape[1]):
            out_sig[kk, i] = np.sqrt(max(P[sig_idx[i], sig_idx[i]], 0.0))


@njit(cache=True)
def propagate(nav, par, P, Phi_seg, pc, dth, dvel, dt, k0, k1, n_cov, gap_dt, par_index, decay,
              qc, sig_idx, out_nav, out_sig, last_wf, cons, c_w, c_gf, c_ae, c_af, tau_c,
              cons_code):
    """Advance samples ``k0 .. k1-1`` (their intervals end at those samples).

    ``nav`` (10), ``par`` (18, or more: parameters from index 18 on, the aircraft-sensor states
    of :mod:`slamnav.ekf.aircraft_states`, drive no navigation error), ``P`` (n,n), ``Phi_seg`` (n,n), ``pc`` (6, previous corrected
    increments) are updated in place. ``out_nav[k]`` receives the state after sample k and
    ``out_sig[k]`` the 1-sigmas of the states ``sig_idx`` after the block that contains k.
    ``last_wf`` (6) receives the last corrected rate and specific force (body FRD).
    Intervals longer than ``gap_dt`` reset the coning/sculling memory.

    Consider-noise of the unmodelled instrument errors (see :mod:`slamnav.ekf.consider`): the
    signals (body FRD) rate ``w``, load ``df = f - (0, 0, -g0)`` and products
    ``p = (f_y f_z, f_z f_x, f_x f_y)`` are integrated with the leak ``tau_c`` (s) into
    ``cons`` (9, in place); over a covariance step each leaky integral ``S`` moves from
    ``S_d`` (decayed) to ``S_d + Delta`` and the step injects ``inc = max(0, S^2 - S_d^2)``:
    body gyro axis i gets the attitude variance ``sum_j c_w[i, j] inc_w_j + c_gf[i, j]
    inc_df_j + c_ae[i] inc_p_i``, accelerometer axis i the velocity variance
    ``sum_j c_af[i, j] inc_df_j`` (the ``c`` are variances of the random constants). Returns
    the number of covariance steps done.

    Schmidt consider states (``cons_code``, :func:`slamnav.ekf.consider.build_consider_states`)
    are the last ``cons_code.size`` rows/columns of ``P``: their columns of F hold the block
    means of ``R_nb[:, a] w_j`` (gyro misalignment), ``R_nb[:, a] df_j / g0`` (g-dependent drift)
    in the attitude rows and ``R_nb[:, a] df_j`` (accelerometer misalignment) in the velocity
    rows; their rows are zero (random constants, no noise)."""
    model = (par_index, decay, qc, cons_code)
    consider = (c_w, c_gf, c_ae, c_af, tau_c)
    blk = _new_block()
    have_c = cons_code.size > 0
    R = np.empty((3, 3))
    c = np.empty(6)
    T = 0.0
    cnt = 0
    kb = k0
    nsteps = 0
    for k in range(k0, k1):
        d = dt[k]
        if d > 0.0:
            _mechanize(nav, par, pc, last_wf, dth[k], dvel[k], d, gap_dt, c, R)
            _accumulate(blk, R, c, d, have_c)
            T += d
            cnt += 1
        for i in range(10):
            out_nav[k, i] = nav[i]
        if (cnt >= n_cov or k == k1 - 1) and T > 0.0:
            q_att_b, q_vel_b = _consider_noise(cons, blk[6], T, consider)
            _cov_step(nav, P, Phi_seg, T, blk, model, q_att_b, q_vel_b)
            nsteps += 1
            _store_sigmas(out_sig, kb, k + 1, P, sig_idx)
            kb = k + 1
            _clear_block(blk, have_c)
            T = 0.0
            cnt = 0
        elif k == k1 - 1:
            _store_sigmas(out_sig, kb, k + 1, P, sig_idx)
    return nsteps
