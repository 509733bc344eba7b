"""The autopilot's own estimate (``FlightLog.onboard``: PX4 EKF2, ArduPilot EKF3) against a run.

- :func:`vs_onboard`: slamnav minus onboard over time (position NED m, velocity m/s, attitude),
  the :class:`~.errors.NavErrors` of the run with the onboard estimate as the reference;
- :func:`vs_onboard_metrics`: its RMS and maxima as ``vs_onboard/...`` keys;
- :func:`onboard_truth_metrics`: where the log has a ground truth, the onboard estimate scored
  against it exactly as a run is (:func:`.metrics.run_metrics`), so both sit in one table.
"""

from __future__ import annotations

import numpy as np

from ..errors import SlamnavError
from ..types import FlightLog, Trajectory
from .errors import NavErrors, nav_errors, rms

#: the column label of the onboard estimate in comparison tables
ONBOARD_LABEL = "onboard (autopilot)"
PREFIX = "vs_onboard/"


def vs_onboard(est: Trajectory, onboard: Trajectory) -> NavErrors | None:
    """``est`` minus ``onboard`` at the epochs of ``est`` inside the onboard span (None when
    they do not overlap)."""
    try:
        err = nav_errors(est, onboard)
    except SlamnavError:
        return None
    return err if len(err) else None


def vs_onboard_metrics(err: NavErrors | None, *, height: bool = True) -> dict[str, float | int]:
    """RMS / max of slamnav minus onboard; ``height=False`` leaves the vertical out (an onboard
    estimate on an unknown vertical datum)."""
    if err is None:
        return {}
    d = {
        "n_epochs": len(err),
        "pos_h_rms_m": float(rms(err.horizontal_m)),
        "pos_h_max_m": float(np.max(err.horizontal_m)),
        "pos_v_rms_m": float(rms(err.dp_n[:, 2])),
        "pos_v_max_m": float(np.max(np.abs(err.dp_n[:, 2]))),
        "vel_rms_mps": float(rms(np.linalg.norm(err.dv_n, axis=1))),
        "att_rms_deg": float(np.degrees(rms(np.linalg.norm(err.dtheta_n, axis=1)))),
        "yaw_rms_deg": float(np.degrees(rms(err.deuler[:, 2]))),
        "yaw_max_deg": float(np.degrees(np.max(np.abs(err.deuler[:, 2])))),
    }
    if not height:
        d = {k: v for k, v in d.items() if not k.startswith("pos_v")}
    return {PREFIX + k: v for k, v in d.items()}


def onboard_truth_metrics(log: FlightLog) -> dict | None:
    """The onboard estimate scored against the log's truth (None without either)."""
    if log.onboard is None or log.truth is None:
        return None
    from ..estimator import RunResult
    from .metrics import run_metrics

    try:
        return run_metrics(log, RunResult(estimator="onboard", trajectory=log.onboard))
    except SlamnavError:
        return None
