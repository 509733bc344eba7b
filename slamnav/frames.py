"""The one module that owns frame conventions and rotation algebra.

Conventions (see ``docs/conventions.md``):

- ``R_ab`` maps coordinates from frame b to frame a: ``x_a = R_ab @ x_b``.
- Navigation frames: NED (boundary and the default internal frame), ENU (local tangent frame,
  e.g. rerun / maps), NUE (the paper's geographic trihedron: x North, y Up, z East).
- Body frames: FRD (boundary: x forward, y right, z down), FLU (x forward, y left, z up; ROS and
  the KITTI IMU), FUR (the paper's body axes: x longitudinal, y normal/up, z lateral/right).
- Quaternions are scalar-first ``[w, x, y, z]``, Hamilton product, ``q_nb`` rotates body to nav.
- Euler angles are aerospace Z-Y-X (yaw, pitch, roll) of the body relative to NED; functions here
  take and return radians in the order ``(roll, pitch, yaw)``.
- Attitude error: ``R_nb_est = Exp(dtheta_n) @ R_nb_true`` (a small rotation vector in the nav
  frame, left-multiplied; "computed minus true").

All functions are vectorised over leading axes.
"""

from __future__ import annotations

import numpy as np

# ---------------------------------------------------------------- fixed axis permutations
#: ENU <- NED
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_NED_ENU = R_ENU_NED.T
#: paper NUE (x North, y Up, z East) <- NED
R_NUE_NED = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
R_NED_NUE = R_NUE_NED.T
#: FLU <- FRD
R_FLU_FRD = np.diag([1.0, -1.0, -1.0])
R_FRD_FLU = R_FLU_FRD.T
#: paper body FUR (x longitudinal, y normal/up, z lateral/right) <- FRD
R_FUR_FRD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
R_FRD_FUR = R_FUR_FRD.T

#: named axis conventions of a sensor, as the rotation body(FRD) <- sensor
_AXIS_VECTORS = {
    "f": (1, 0, 0), "b": (-1, 0, 0),
    "r": (0, 1, 0), "l": (0, -1, 0),
    "d": (0, 0, 1), "u": (0, 0, -1),
}


def R_body_from_axes(axes: str) -> np.ndarray:
    """``R_body_sensor`` (body FRD <- sensor) for a sensor whose x, y, z axes point as ``axes``
    says, e.g. ``"flu"`` (x forward, y left, z up), ``"rfu"``, ``"frd"`` (identity)."""
    a = axes.strip().lower()
    if len(a) != 3 or any(c not in _AXIS_VECTORS for c in a):
        raise ValueError(f"axes must be three letters from f/b/r/l/u/d, got {axes!r}")
    R = np.array([_AXIS_VECTORS[c] for c in a], dtype=float).T
    if not np.isclose(np.linalg.det(R), 1.0):
        raise ValueError(f"axes {axes!r} do not form a right-handed frame")
    return R


def ned_to_enu(v_n):
    return np.asarray(v_n, float) @ R_ENU_NED.T


def enu_to_ned(v_enu):
    return np.asarray(v_enu, float) @ R_NED_ENU.T


def ned_to_nue(v_n):
    return np.asarray(v_n, float) @ R_NUE_NED.T


def nue_to_ned(v_nue):
    return np.asarray(v_nue, float) @ R_NED_NUE.T


def frd_to_flu(v_b):
    return np.asarray(v_b, float) @ R_FLU_FRD.T


def flu_to_frd(v_flu):
    return np.asarray(v_flu, float) @ R_FRD_FLU.T


def frd_to_fur(v_b):
    return np.asarray(v_b, float) @ R_FUR_FRD.T


def fur_to_frd(v_fur):
    return np.asarray(v_fur, float) @ R_FRD_FUR.T


def R_nb_to_enu_flu(R_nb):
    """Body-FRD-to-NED rotation -> body-FLU-to-ENU rotation (the GTSAM/ROS habit)."""
    return R_ENU_NED @ np.asarray(R_nb, float) @ R_FRD_FLU


def R_enu_flu_to_nb(R_enu_flu):
    return R_NED_ENU @ np.asarray(R_enu_flu, float) @ R_FLU_FRD


# ---------------------------------------------------------------- SO(3) algebra
def skew(v):
    """Skew-symmetric matrix ``[v]x`` with ``skew(a) @ b == cross(a, b)``."""
    v = np.asarray(v, float)
    z = np.zeros(v.shape[:-1])
    return np.stack([
        np.stack([z, -v[..., 2], v[..., 1]], -1),
        np.stack([v[..., 2], z, -v[..., 0]], -1),
        np.stack([-v[..., 1], v[..., 0], z], -1),
    ], -2)


def so3_exp(phi):
    """Rotation matrix of a rotation vector (Rodrigues), stable near zero."""
    phi = np.asarray(phi, float)
    th2 = np.sum(phi * phi, axis=-1)[..., None, None]
    th = np.sqrt(th2)
    small = th2 < 1e-12
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    K = skew(phi)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a * K + b * (K @ K)


def so3_log(R):
    """Rotation vector of a rotation matrix (via the quaternion: stable everywhere)."""
    return quat_to_rotvec(dcm_to_quat(R))


# ---------------------------------------------------------------- quaternions [w, x, y, z]
def quat_normalize(q):
    q = np.asarray(q, float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_mul(p, q):
    """Hamilton product ``p ⊗ q``."""
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ], -1)


def quat_conj(q):
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_dcm(q):
    """Rotation matrix of a unit quaternion (``q_nb`` -> ``R_nb``)."""
    q = quat_normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def dcm_to_quat(R):
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method, vectorised)."""
    R = np.asarray(R, float)
    shape = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    tr = np.trace(R, axis1=1, axis2=2)
    cand = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], -1)
    k = np.argmax(cand, axis=-1)
    q = np.empty((R.shape[0], 4))
    for i in range(4):
        m = k == i
        if not np.any(m):
            continue
        Rm = R[m]
        if i == 0:
            s = 2.0 * np.sqrt(1.0 + tr[m])
            q[m] = np.stack([0.25 * s, (Rm[:, 2, 1] - Rm[:, 1, 2]) / s,
                             (Rm[:, 0, 2] - Rm[:, 2, 0]) / s, (Rm[:, 1, 0] - Rm[:, 0, 1]) / s], -1)
        elif i == 1:
            s = 2.0 * np.sqrt(1.0 + Rm[:, 0, 0] - Rm[:, 1, 1] - Rm[:, 2, 2])
            q[m] = np.stack([(Rm[:, 2, 1] - Rm[:, 1, 2]) / s, 0.25 * s,
                             (Rm[:, 0, 1] + Rm[:, 1, 0]) / s, (Rm[:, 0, 2] + Rm[:, 2, 0]) / s], -1)
        elif i == 2:
            s = 2.0 * np.sqrt(1.0 + Rm[:, 1, 1] - Rm[:, 0, 0] - Rm[:, 2, 2])
            q[m] = np.stack([(Rm[:, 0, 2] - Rm[:, 2, 0]) / s, (Rm[:, 0, 1] + Rm[:, 1, 0]) / s,
                             0.25 * s, (Rm[:, 1, 2] + Rm[:, 2, 1]) / s], -1)
        else:
            s = 2.0 * np.sqrt(1.0 + Rm[:, 2, 2] - Rm[:, 0, 0] - Rm[:, 1, 1])
            q[m] = np.stack([(Rm[:, 1, 0] - Rm[:, 0, 1]) / s, (Rm[:, 0, 2] + Rm[:, 2, 0]) / s,
                             (Rm[:, 1, 2] + Rm[:, 2, 1]) / s, 0.25 * s], -1)
    q = quat_normalize(q)
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(shape + (4,))


def rotvec_to_quat(phi):
    phi = np.asarray(phi, float)
    th = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * th
    small = th < 1e-8
    k = np.where(small, 0.5 - th * th / 48.0, np.sin(half) / np.where(small, 1.0, th))
    return np.concatenate([np.cos(half), k * phi], axis=-1)


def quat_to_rotvec(q):
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    small = s < 1e-12
    k = np.where(small, 2.0 / np.maximum(q[..., :1], 1e-300), ang / np.where(small, 1.0, s))
    return k * v


# ---------------------------------------------------------------- Euler angles (Z-Y-X)
def euler_to_dcm(rpy):
    """``R_nb`` from aerospace (roll, pitch, yaw) in radians: ``R_nb = Rz(yaw) Ry(pitch) Rx(roll)``."""
    rpy = np.asarray(rpy, float)
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
        np.stack([-sp, cp * sr, cp * cr], -1),
    ], -2)


def dcm_to_euler(R):
    """(roll, pitch, yaw) in radians from ``R_nb``; yaw in (-pi, pi]."""
    R = np.asarray(R, float)
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)


def euler_to_quat(rpy):
    return dcm_to_quat(euler_to_dcm(rpy))


def quat_to_euler(q):
    return dcm_to_euler(quat_to_dcm(q))


def wrap_pi(a):
    """Wrap angles to (-pi, pi]."""
    a = np.asarray(a, float)
    return np.pi - (np.pi - a) % (2.0 * np.pi)


def yaw_deg_0_360(yaw_rad):
    """Heading for the boundary: degrees clockwise from true north in [0, 360)."""
    return np.mod(np.degrees(yaw_rad), 360.0)


def attitude_error_n(R_nb_est, R_nb_true):
    """Small-angle attitude error in the nav frame: ``R_est = Exp(dtheta) R_true``."""
    return so3_log(np.asarray(R_nb_est, float) @ np.swapaxes(np.asarray(R_nb_true, float), -1, -2))


def euler_sigma(rpy, cov_theta_n):
    """1-sigma (rad) of (roll, pitch, yaw) from the (..., 3, 3) covariance of the attitude error
    ``dtheta_n`` at the attitude ``rpy`` (radians), first order.

    ``dtheta_n = M d(roll, pitch, yaw)`` with the columns of ``M`` = ``Rz Ry x``, ``Rz y``, ``z``;
    ``M^-1`` is written in closed form (cos(pitch) held at >= 1e-3 near the vertical). The
    variance is ``diag(M^-1 C M^-T)``: the per-axis terms plus the cross terms of ``C``'s
    off-diagonal (exactly zero for a diagonal ``C``)."""
    rpy = np.asarray(rpy, float)
    C = np.asarray(cov_theta_n, float)
    lead = rpy.shape[:-1]
    p, y = rpy.reshape(-1, 3)[:, 1], rpy.reshape(-1, 3)[:, 2]
    C = C.reshape(-1, 3, 3)
    cp = np.where(np.abs(np.cos(p)) < 1e-3, 1e-3, np.cos(p))
    Minv = np.zeros((p.shape[0], 3, 3))
    cy, sy, sp = np.cos(y), np.sin(y), np.sin(p)
    Minv[:, 0, 0], Minv[:, 0, 1] = cy / cp, sy / cp
    Minv[:, 1, 0], Minv[:, 1, 1] = -sy, cy
    Minv[:, 2, 0], Minv[:, 2, 1], Minv[:, 2, 2] = cy * sp / cp, sy * sp / cp, 1.0
    var_diag = np.ascontiguousarray(np.diagonal(C, axis1=-2, axis2=-1))
    var = np.einsum("nij,nj->ni", Minv ** 2, var_diag)
    upper = np.triu(0.5 * (C + np.swapaxes(C, -1, -2)), 1)
    var = var + 2.0 * np.einsum("nij,nik,njk->ni", Minv, Minv, upper)
    return np.sqrt(np.maximum(var, 0.0)).reshape(lead + (3,))
