"""Scoring of the real-data regression (``scripts/real_data_regression.py``): an estimate's antenna
track against GNSS epochs, all of them or those withheld from it; its scenarios (GNSS outages
cut from the log); and the manifest of the KITTI files of the gtsam wheel."""

from __future__ import annotations

import numpy as np

from ..types import FlightLog, Trajectory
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



#: outage windows (s after the log's time_ref): 15, 30 and 15 s inside the walk's fixed stretch
WALK_OUTAGES = ((17.0, 32.0), (38.0, 68.0), (74.0, 89.0))
#: KITTI (s after the first GPS stamp): 20, 30, 15, 25, 30 s
KITTI_OUTAGES = ((60.0, 80.0), (140.0, 170.0), (230.0, 245.0), (320.0, 345.0), (400.0, 430.0))


def regression_scenarios(name: str, lg: FlightLog) -> list[tuple[str, FlightLog, np.ndarray | None, list]]:
    """``(scenario, log given to the estimators, withheld-reference mask or None, outages)`` of
    dataset ``name`` ("walk": reference = the RTK-fixed epochs; "kitti": every fix): ``full``,
    ``outages`` (the fixes inside the windows above cut) and, for KITTI, ``sparse10``."""
    g = lg.gnss
    ref = (g.quality == 1) if name == "walk" else np.ones(len(g), bool)
    res: list = [("full", lg, None, [])]
    t0 = g.t[0] if name == "kitti" else 0.0
    outs = [(t0 + a, t0 + b) for a, b in (WALK_OUTAGES if name == "walk" else KITTI_OUTAGES)]
    cut = np.zeros(len(g), bool)
    for a, b in outs:
        cut |= (g.t > a) & (g.t < b)
    res.append(("outages", lg.replace(gnss=g.select(~cut)), cut[ref], outs))
    if name == "kitti":
        keep = (np.arange(len(g)) % 10) == 0
        res.append(("sparse10", lg.replace(gnss=g.select(keep)), ~keep[ref], []))
    return res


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
