"""Navigation error time series of an estimate against the truth.

Error = estimate − truth at the estimate's epochs (truth interpolated, :mod:`.align`):

- ``dp_n``: position error in local NED metres (first order, radii at the true position);
- ``dlla``: the paper's terms Δφ, Δλ (rad) and Δh (m);
- ``dv_n``: NED velocity error (m/s); ``dv_nue`` the paper's ΔV_x, ΔV_y, ΔV_z (north, up, east);
- ``dtheta_n``: attitude error rotation vector (rad) with ``R_est = Exp(dtheta_n) R_true``;
- ``deuler``: roll, pitch, yaw differences (rad, wrapped to (-pi, pi]);
- the estimate's own 1-sigmas at those epochs (``None`` where it has none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..frames import attitude_error_n, ned_to_nue, quat_to_dcm, quat_to_euler, wrap_pi
from ..geo import lla_diff_to_ned, ned_offset_to_lla
from ..types import Trajectory
from .align import interpolate_trajectory, match_truth


@dataclass(frozen=True, eq=False)
class NavErrors:
    t: np.ndarray  #: (N,) s relative to the log's time_ref_s
    dp_n: np.ndarray  #: (N, 3) m, NED
    dlla: np.ndarray  #: (N, 3) Δφ rad, Δλ rad, Δh m
    dv_n: np.ndarray  #: (N, 3) m/s, NED
    dtheta_n: np.ndarray  #: (N, 3) rad, nav-frame rotation vector
    deuler: np.ndarray  #: (N, 3) rad (roll, pitch, yaw)
    pos_sigma_n: np.ndarray | None = None  #: (N, 3) m
    vel_sigma_n: np.ndarray | None = None  #: (N, 3) m/s
    att_sigma: np.ndarray | None = None  #: (N, 3) rad (roll, pitch, yaw)
    index: np.ndarray | None = None  #: (N,) rows of the estimate these errors belong to
    label: str = ""

    @property
    def dv_nue(self) -> np.ndarray:
        """Velocity error in the paper's geographic trihedron (x North, y Up, z East)."""
        return ned_to_nue(self.dv_n)

    @property
    def horizontal_m(self) -> np.ndarray:
        return np.hypot(self.dp_n[:, 0], self.dp_n[:, 1])

    def __len__(self) -> int:
        return int(self.t.size)


def nav_errors(est: Trajectory, truth: Trajectory) -> NavErrors:
    """Errors of ``est`` against ``truth`` at the estimate epochs inside the truth's span."""
    idx, tr = match_truth(est, truth)
    return nav_errors_matched(est, idx, tr)


def nav_errors_matched(est: Trajectory, idx: np.ndarray, tr: Trajectory) -> NavErrors:
    """Errors of the estimate rows ``idx`` against the truth ``tr`` already at their epochs."""
    lla = est.lla[idx]
    dp_n = lla_diff_to_ned(lla, tr.lla)
    dlla = np.column_stack([lla[:, 0] - tr.lla[:, 0],
                            wrap_pi(lla[:, 1] - tr.lla[:, 1]),
                            lla[:, 2] - tr.lla[:, 2]])
    q_est = est.q_nb[idx]
    dtheta = attitude_error_n(quat_to_dcm(q_est), quat_to_dcm(tr.q_nb))
    deuler = wrap_pi(quat_to_euler(q_est) - quat_to_euler(tr.q_nb))

    def rows(a):
        return None if a is None else a[idx]

    return NavErrors(t=est.t[idx], dp_n=dp_n, dlla=dlla, dv_n=est.vel_n[idx] - tr.vel_n,
                     dtheta_n=dtheta, deuler=deuler, pos_sigma_n=rows(est.pos_sigma_n),
                     vel_sigma_n=rows(est.vel_sigma_n), att_sigma=rows(est.att_sigma),
                     index=idx, label=est.label)


def rms(x: np.ndarray, axis=0) -> np.ndarray | float:
    """Root mean square (NaN for an empty input)."""
    x = np.asarray(x, float)
    if x.size == 0:
        return float("nan")
    return np.sqrt(np.mean(x * x, axis=axis))


def errors_at_cov_epochs(est: Trajectory, truth: Trajectory) -> np.ndarray:
    """(E, 9) estimate-minus-truth ``[dp_n, dv_n, dtheta_n]`` at the covariance epochs
    ``est.cov_t`` (each an estimate epoch and a truth epoch: a simulated run's)."""
    k = np.searchsorted(truth.t, est.cov_t)
    ktr = np.searchsorted(est.t, est.cov_t)
    return np.concatenate([
        lla_diff_to_ned(est.lla[ktr], truth.lla[k]),
        est.vel_n[ktr] - truth.vel_n[k],
        attitude_error_n(est.R_nb[ktr], truth.R_nb[k])], axis=1)


def antenna_errors(tr: Trajectory, t_ref: np.ndarray, lla_ref: np.ndarray,
                   lever_arm_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, NED errors) of the estimated antenna (``lever_arm_b`` from the IMU, body FRD) at
    the reference epochs inside ``tr`` against the reference positions ``lla_ref``."""
    m = (t_ref >= tr.t[0]) & (t_ref <= tr.t[-1])
    t = t_ref[m]
    if t.size == 0:
        return t, np.zeros((0, 3))
    est = interpolate_trajectory(tr, t)
    arm_n = np.einsum("kij,j->ki", est.R_nb, lever_arm_b)
    return t, lla_diff_to_ned(ned_offset_to_lla(est.lla, arm_n), lla_ref[m])
