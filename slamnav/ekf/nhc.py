"""Non-holonomic constraint of a ground vehicle: no lateral and no vertical velocity.

A car's wheels neither slip sideways nor leave the road, so in the vehicle frame (x forward,
y right, z down) the velocity is ``(v, 0, 0)``. The IMU sits in the vehicle with the mounting
rotation ``R_vb`` (IMU body FRD -> vehicle, from the manifest's ``[vehicle] mounting_rpy_deg``),
so the pseudo-measurement is ``z = S R_vb R_nb^T v_n`` (``S`` picks y and z; measured 0), with
the error state (``v_est = v + dv_n``, ``R_est = Exp(dtheta_n) R_true``)::

    H_vel = S R_vb R_nb^T          H_att = S R_vb R_nb^T [v_n x]

The lever arm between the IMU and the vehicle's rear axle (where the constraint holds
exactly) is not modelled: its rotation-induced velocity and skidding are in the noise
``ekf.nhc_sigma_mps``. Applied every ``ekf.nhc_interval_s`` outside standstills, gated.
"""

from __future__ import annotations

import numpy as np

from ..chi2 import chi2_ppf
from ..frames import skew
from ..ins._kernels import quat_to_dcm_s
from ..config.ekf import EkfConfig
from ..types import VehicleSpec
from .states import StateLayout

def nhc_zhr(v_n, R_nb, R_vb, n: int, sigma_mps: float):
    """``(z (2,), H (2, n), Rdiag (2,))`` of the constraint (module docstring)."""
    A = np.asarray(R_vb, float) @ np.asarray(R_nb, float).T
    v_n = np.asarray(v_n, float)
    H = np.zeros((2, n))
    H[:, 3:6] = A[1:3]
    H[:, 6:9] = (A @ skew(v_n))[1:3]
    return (A @ v_n)[1:3], H, np.full(2, sigma_mps ** 2)


def nhc_schedule(t, k0: int, standstills, step_s: float) -> np.ndarray:
    """IMU indices of the constraint's epochs: every ``step_s`` from ``k0``, outside standstills."""
    times = np.arange(float(t[k0]) + step_s, float(t[-1]), step_s)
    for s in standstills:
        times = times[(times < s.t_start) | (times > s.t_end)]
    return np.unique(np.searchsorted(t, times, side="right") - 1)


class NhcUpdater:
    def __init__(self, t, k0: int, standstills, vehicle: VehicleSpec, cfg: EkfConfig,
                 layout: StateLayout):
        self.k = nhc_schedule(t, k0, standstills, cfg.nhc_interval_s)
        self.R_vb = vehicle.R_vb
        self.cfg, self.layout = cfg, layout
        self.thr = float(chi2_ppf(cfg.gate_probability, 2)) if cfg.gate_probability > 0 else -1.0
        self._R = np.empty((3, 3))

    def update(self, b: int, nav, par, P, dx_ep, counters) -> None:
        from .standstill_updates import gated_update
        quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], self._R)
        z, H, Rd = nhc_zhr(nav[3:6], self._R, self.R_vb, P.shape[0], self.cfg.nhc_sigma_mps)
        gated_update(z, H, Rd, nav, par, P, dx_ep, counters, "nhc", self.thr, self.layout)
