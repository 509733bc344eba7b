"""The causal output between keyframes for a live run, one interval at a time.

The same strapdown integration in ``n0`` as :func:`slamnav.graph.output.fill_imu_rate` without
blending (Earth rate, Coriolis, the interval's normal gravity, from the keyframe estimate with
its biases), arranged for one interval: the piece rotations ``exp(w dt)``, ``exp(-Omega dt)``
of a whole interval in one vectorised call, then only 3x3 products per piece. ``fill_imu_rate``
vectorises across intervals instead (a whole log's), which for one interval costs ~1.5 ms per
piece (its per-step calls on one row); this ~45 us (measured in process on the shared machine).
Equal to it to rounding (tests/live/test_live_graph.py: the live rows against the offline causal
trajectory, 1e-12 rad).
"""

from __future__ import annotations

import numpy as np

from .. import frames
from .tangent import TangentFrame


def integrate_interval(frame: TangentFrame, R_n0b: np.ndarray, p_n0: np.ndarray, v_n0: np.ndarray,
                       bg: np.ndarray, ba: np.ndarray, dt: np.ndarray, gyro: np.ndarray,
                       accel: np.ndarray):
    """(R, p, v) at the start of each piece (``dt``, held ``gyro``/``accel``, body FRD) of an
    interval starting at the given keyframe state, the first row being that state."""
    Om = frame.omega_ie_n0
    g = frame.gravity_n0(p_n0)
    cor = 2.0 * frames.skew(Om)
    Ew = frames.so3_exp((gyro - bg) * dt[:, None])
    Eo = frames.so3_exp(-Om[None, :] * dt[:, None])
    f = accel - ba
    n = dt.size
    oR, op, ov = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
    R, p, v = R_n0b, p_n0, v_n0
    for m in range(n):
        oR[m], op[m], ov[m] = R, p, v
        a = R @ f[m] + g - cor @ v
        p = p + v * dt[m] + 0.5 * a * dt[m] * dt[m]
        v = v + a * dt[m]
        R = Eo[m] @ R @ Ew[m]
    return oR, op, ov


def local_nav(frame: TangentFrame, R_n0b: np.ndarray, p_n0: np.ndarray, v_n0: np.ndarray):
    """(lla, v_n, q_nb) of n0 states (local NED, as the trajectory outputs)."""
    lla = frame.to_lla(p_n0)
    R_nn0 = np.swapaxes(frame.R_n0n(lla), -1, -2)
    return lla, np.einsum("nij,nj->ni", R_nn0, v_n0), frames.dcm_to_quat(R_nn0 @ R_n0b)
