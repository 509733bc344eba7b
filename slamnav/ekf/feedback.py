"""Closed-loop feedback of the EKF: the estimated errors leave the navigation state and enter
the instrument-error parameters (one function, used by the filter and the standstill updates)."""

from __future__ import annotations

import numpy as np

from .. import geo
from ..frames import quat_mul, rotvec_to_quat


def apply_correction(nav: np.ndarray, par: np.ndarray, dx: np.ndarray, par_index: np.ndarray):
    """Closed-loop feedback: remove the estimated errors from the navigation state ``nav`` (10)
    and add the estimated instrument errors to ``par`` (18), in place."""
    nav[0:3] = geo.ned_offset_to_lla(nav[0:3], -dx[0:3])
    nav[3:6] -= dx[3:6]
    q = quat_mul(rotvec_to_quat(-dx[6:9]), nav[6:10])
    nav[6:10] = q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)
    par[par_index] += dx[9:]
