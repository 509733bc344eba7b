"""Numba-compiled scalar kernels of the strapdown mechanization (the hot loop).

Everything here works on plain float64 arrays and scalars, one IMU sample at a time, without
allocating inside the loop. The public, documented API is :mod:`slamnav.ins.mechanization`;
this module is its engine and is also called by the EKF's propagation kernel.

State layout used by the kernels (one flat float64 vector ``nav`` of 10):
``[lat_rad, lon_rad, h_m, v_N, v_E, v_D, q_w, q_x, q_y, q_z]`` with ``q`` = q_nb (body FRD ->
NED, scalar first).

Instrument-error parameters ``par`` (18, body FRD, "measured minus true"), the mechanization
removes them from every sample:

- ``par[0:3]``  gyro bias b_g, rad/s
- ``par[3:6]``  gyro scale-factor error s_g (unitless)
- ``par[6:9]``  accelerometer bias b_a, m/s^2
- ``par[9:12]`` accelerometer scale-factor error s_a (unitless)
- ``par[12:15]`` accelerometer misalignment of the paper (delta_yx, delta_yz, delta_zx), defined
  in the paper's FUR body axes, rad; in FRD they add ``(0, dzx*f_x, dyx*f_x - dyz*f_y)``
- ``par[15:18]`` g-dependent gyro drift d (rad/s per g): ``d_i * f_i / g0`` on gyro axis i

Measurement model assumed: ``w_meas = (1 + s_g) w + b_g + d * f / g0``,
``f_meas = (1 + s_a) f + b_a + M(f)``; corrections invert it to first order.
"""

from __future__ import annotations

import math

import numpy as np

from ._blas import preload_cython_blas

preload_cython_blas()  # before numba loads its BLAS: no scipy.linalg import (see _blas)

from numba import njit

from ..geo import A, E2, F, GAMMA_E, K_SOMIGLIANA, M_GRAV, OMEGA_E
from ..types import G0_STD

N_NAV = 10
N_PAR = 18


@njit(cache=True, fastmath=False)
def radii_s(lat):
    s = math.sin(lat)
    w2 = 1.0 - E2 * s * s
    w = math.sqrt(w2)
    r_n = A / w
    r_m = A * (1.0 - E2) / (w2 * w)
    return r_m, r_n


@njit(cache=True)
def skew_into(out, r0, c0, v, sign):
    """Write ``sign * [v]x`` (``[v]x u = v x u``, :func:`slamnav.frames.skew`) into the
    off-diagonal entries of the 3x3 block of ``out`` at row ``r0``, column ``c0``; ``sign`` is
    +1.0 or -1.0 (exact: a product by one only flips the sign), the diagonal is left as it is."""
    out[r0, c0 + 1] = -sign * v[2]
    out[r0, c0 + 2] = sign * v[1]
    out[r0 + 1, c0] = sign * v[2]
    out[r0 + 1, c0 + 2] = -sign * v[0]
    out[r0 + 2, c0] = -sign * v[1]
    out[r0 + 2, c0 + 1] = sign * v[0]


@njit(cache=True)
def gravity_s(lat, h):
    s2 = math.sin(lat) ** 2
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / math.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_GRAV - 2.0 * F * s2) * h + 3.0 / (A * A) * h * h)


@njit(cache=True)
def quat_to_dcm_s(qw, qx, qy, qz, R):
    R[0, 0] = 1 - 2 * (qy * qy + qz * qz)
    R[0, 1] = 2 * (qx * qy - qw * qz)
    R[0, 2] = 2 * (qx * qz + qw * qy)
    R[1, 0] = 2 * (qx * qy + qw * qz)
    R[1, 1] = 1 - 2 * (qx * qx + qz * qz)
    R[1, 2] = 2 * (qy * qz - qw * qx)
    R[2, 0] = 2 * (qx * qz - qw * qy)
    R[2, 1] = 2 * (qy * qz + qw * qx)
    R[2, 2] = 1 - 2 * (qx * qx + qy * qy)


@njit(cache=True)
def rotvec_quat_s(x, y, z):
    th2 = x * x + y * y + z * z
    if th2 < 1e-16:
        k = 0.5 - th2 / 48.0
        w = 1.0 - th2 / 8.0
    else:
        th = math.sqrt(th2)
        k = math.sin(0.5 * th) / th
        w = math.cos(0.5 * th)
    return w, k * x, k * y, k * z


@njit(cache=True)
def qmul_s(aw, ax, ay, az, bw, bx, by, bz):
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True)
def correct_increment(dth, dvel, dt, par, out):
    """Remove the instrument errors ``par`` from one pair of increments; ``out[0:3]`` corrected
    angle increment (rad), ``out[3:6]`` corrected velocity increment (m/s), body FRD."""
    fx = dvel[0] / dt
    fy = dvel[1] / dt
    for i in range(3):
        fi = dvel[i] / dt
        out[i] = (dth[i] - par[i] * dt - par[15 + i] * fi / G0_STD * dt) / (1.0 + par[3 + i])
    m1 = par[14] * fx
    m2 = par[12] * fx - par[13] * fy
    out[3] = (dvel[0] - par[6] * dt) / (1.0 + par[9])
    out[4] = (dvel[1] - par[7] * dt - m1 * dt) / (1.0 + par[10])
    out[5] = (dvel[2] - par[8] * dt - m2 * dt) / (1.0 + par[11])


@njit(cache=True)
def mech_step(nav, dth, dvel, pdth, pdvel, dt, R):
    """Advance ``nav`` in place by one pair of corrected increments (body FRD).

    ``pdth``/``pdvel`` are the previous sample's corrected increments (two-sample coning and
    sculling corrections; zeros after a gap). ``R`` (3x3) is scratch and holds the DCM R_nb of
    the *end* attitude on return."""
    lat, lon, h = nav[0], nav[1], nav[2]
    vn, ve, vd = nav[3], nav[4], nav[5]
    r_m, r_n = radii_s(lat)
    rmh = r_m + h
    rnh = r_n + h
    slat = math.sin(lat)
    clat = math.cos(lat)
    tlat = slat / clat
    # Earth rate and transport rate at the start of the interval (NED)
    wie0 = OMEGA_E * clat
    wie2 = -OMEGA_E * slat
    wen0 = ve / rnh
    wen1 = -vn / rmh
    wen2 = -ve * tlat / rnh
    win0 = (wie0 + wen0) * dt
    win1 = wen1 * dt
    win2 = (wie2 + wen2) * dt
    # ---- velocity: rotation + sculling compensation in the body frame
    ax, ay, az = dth[0], dth[1], dth[2]
    bx, by, bz = dvel[0], dvel[1], dvel[2]
    rx = 0.5 * (ay * bz - az * by)
    ry = 0.5 * (az * bx - ax * bz)
    rz = 0.5 * (ax * by - ay * bx)
    sx = ((pdth[1] * bz - pdth[2] * by) + (pdvel[1] * az - pdvel[2] * ay)) / 12.0
    sy = ((pdth[2] * bx - pdth[0] * bz) + (pdvel[2] * ax - pdvel[0] * az)) / 12.0
    sz = ((pdth[0] * by - pdth[1] * bx) + (pdvel[0] * ay - pdvel[1] * ax)) / 12.0
    ux = bx + rx + sx
    uy = by + ry + sy
    uz = bz + rz + sz
    quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], R)
    fn0 = R[0, 0] * ux + R[0, 1] * uy + R[0, 2] * uz
    fn1 = R[1, 0] * ux + R[1, 1] * uy + R[1, 2] * uz
    fn2 = R[2, 0] * ux + R[2, 1] * uy + R[2, 2] * uz
    # navigation-frame rotation over the interval: (I - 0.5 [zeta x]) fn
    z0, z1, z2 = win0, win1, win2
    dvn0 = fn0 - 0.5 * (z1 * fn2 - z2 * fn1)
    dvn1 = fn1 - 0.5 * (z2 * fn0 - z0 * fn2)
    dvn2 = fn2 - 0.5 * (z0 * fn1 - z1 * fn0)
    g = gravity_s(lat, h)
    # Coriolis + transport: (2 w_ie + w_en) x v
    c0 = 2.0 * wie0 + wen0
    c1 = wen1
    c2 = 2.0 * wie2 + wen2
    cor0 = c1 * vd - c2 * ve
    cor1 = c2 * vn - c0 * vd
    cor2 = c0 * ve - c1 * vn
    nvn = vn + dvn0 - cor0 * dt
    nve = ve + dvn1 - cor1 * dt
    nvd = vd + dvn2 + (g - cor2) * dt
    # ---- position: trapezoidal velocity
    h_new = h - 0.5 * (vd + nvd) * dt
    hm = 0.5 * (h + h_new)
    lat_new = lat + 0.5 * (vn + nvn) / (r_m + hm) * dt
    latm = 0.5 * (lat + lat_new)
    r_m2, r_n2 = radii_s(latm)
    lon_new = lon + 0.5 * (ve + nve) / ((r_n2 + hm) * math.cos(latm)) * dt
    # ---- attitude: body rotation with coning correction, nav rotation at mid-interval
    px = ax + (pdth[1] * az - pdth[2] * ay) / 12.0
    py = ay + (pdth[2] * ax - pdth[0] * az) / 12.0
    pz = az + (pdth[0] * ay - pdth[1] * ax) / 12.0
    bw_, bx_, by_, bz_ = rotvec_quat_s(px, py, pz)
    vnm = 0.5 * (vn + nvn)
    vem = 0.5 * (ve + nve)
    slm = math.sin(latm)
    clm = math.cos(latm)
    rnhm = r_n2 + hm
    rmhm = r_m2 + hm
    zn0 = (OMEGA_E * clm + vem / rnhm) * dt
    zn1 = (-vnm / rmhm) * dt
    zn2 = (-OMEGA_E * slm - vem * slm / clm / rnhm) * dt
    nw, nx, ny, nz = rotvec_quat_s(-zn0, -zn1, -zn2)
    qw, qx, qy, qz = qmul_s(nav[6], nav[7], nav[8], nav[9], bw_, bx_, by_, bz_)
    qw, qx, qy, qz = qmul_s(nw, nx, ny, nz, qw, qx, qy, qz)
    nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if qw < 0:
        nq = -nq
    nav[0] = lat_new
    nav[1] = lon_new
    nav[2] = h_new
    nav[3] = nvn
    nav[4] = nve
    nav[5] = nvd
    nav[6] = qw / nq
    nav[7] = qx / nq
    nav[8] = qy / nq
    nav[9] = qz / nq
    quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], R)


@njit(cache=True)
def mechanize_run(nav0, par, dth, dvel, dt, out):
    """Integrate all samples from ``nav0`` with fixed instrument errors ``par``.

    ``dth``/``dvel`` (N, 3) raw increments over (t_{k-1}, t_k], ``dt`` (N,). ``out`` (N, 10)
    receives the state after each sample. Returns nothing."""
    nav = nav0.copy()
    R = np.empty((3, 3))
    c = np.zeros(6)
    p = np.zeros(6)  # no previous sample: no coning/sculling terms for the first one
    for k in range(dth.shape[0]):
        if dt[k] <= 0.0:
            out[k, :] = nav
            continue
        correct_increment(dth[k], dvel[k], dt[k], par, c)
        mech_step(nav, c[0:3], c[3:6], p[0:3], p[3:6], dt[k], R)
        p[:] = c
        out[k, :] = nav
