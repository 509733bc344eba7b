"""Scoring of the real-data regression (``scripts/real_data_regression.py``): an estimate's antenna
track against GNSS epochs, all of them or those withheld from it; and the manifest of the KITTI
files of the gtsam wheel."""

from __future__ import annotations

import numpy as np

from ..types import Trajectory
from .errors import antenna_errors

KITTI_MANIFEST = """# the KITTI files of the gtsam wheel (written by scripts/real_data_regression.py and the tests)
name = "kitti_gtsam"

[imu]
path = "{imu}"
format = "kitti-gtsam"   # FLU axes, fixed by the format
# KittiEquivBiasedImu_metadata.txt: accel 0.01 m/s^2/sqrt(Hz), gyro 1.75e-4 rad/s/sqrt(Hz),
# bias random walks 1.67e-4 m/s^2/sqrt(s) and 2.91e-6 rad/s/sqrt(s), as boundary units
# (a random walk = an 'instability' reached after 1 h with a huge correlation time)
noise = {{ gyro_arw_deg_per_sqrt_h = 0.6016, accel_vrw_mps_per_sqrt_h = 0.6, gyro_bias_sigma_deg_per_h = 36.0, accel_bias_sigma_mg = 1.02, bias_corr_time_s = inf }}

[gnss]
path = "{gps}"
format = "kitti-gtsam"
# no geodetic origin in the file: the default (Karlsruhe); sigma as gtsam's example
use_velocity = false

[vehicle]
kind = "car"             # the OXTS unit sits in the car's axes: the EKF's non-holonomic constraint
mounting_rpy_deg = [0.0, 0.0, 0.0]
"""



def horizontal_rms(e: np.ndarray) -> float:
    """RMS of the horizontal (north, east) error of rows ``e`` (n, 3), m; NaN when empty."""
    return float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))) if len(e) else float("nan")


def score(tr: Trajectory, ref_t, ref_lla, lever, withheld: np.ndarray | None,
          outages) -> dict:
    """The antenna track of ``tr`` against the reference fixes ``(ref_t, ref_lla)``: their count
    and horizontal / vertical RMSE; with ``withheld`` (a mask of the fixes the estimator did not
    see) the same at those and, per outage ``(start_s, end_s)``, the maximum and end horizontal
    error; ``_series``: (t, horizontal error) for plots."""
    t, e = antenna_errors(tr, ref_t, ref_lla, lever)
    out = {"ref_epochs": int(t.size), "h_rmse_all_m": horizontal_rms(e),
           "v_rmse_all_m": float(np.sqrt(np.mean(e[:, 2] ** 2))) if len(e) else float("nan")}
    if withheld is not None:
        tw, ew = antenna_errors(tr, ref_t[withheld], ref_lla[withheld], lever)
        out["withheld_epochs"] = int(tw.size)
        out["h_rmse_withheld_m"] = horizontal_rms(ew)
        out["e3d_rmse_withheld_m"] = float(np.sqrt(np.mean(np.sum(ew ** 2, 1)))) if len(ew) else float("nan")
        per = []
        for a, b in outages:
            k = (tw > a) & (tw < b)
            if k.any():
                h = np.hypot(ew[k, 0], ew[k, 1])
                per.append({"start_s": a, "dur_s": b - a, "max_h_m": float(h.max()),
                            "end_h_m": float(h[-1])})
        out["outages"] = per
        if per:
            mx = np.array([p["max_h_m"] for p in per])
            out["outage_max_h_rms_m"] = float(np.sqrt(np.mean(mx ** 2)))
            out["outage_max_h_max_m"] = float(mx.max())
    out["_series"] = (t, np.hypot(e[:, 0], e[:, 1]))
    return out
