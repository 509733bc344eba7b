"""The GNSS antenna's lever arm ``l_b`` (body FRD, m, from the IMU): where the antenna is and how
fast it moves relative to the IMU, in the navigation frame. One model for the EKF's measurement
(``slamnav/ekf/measurements.py``; its compiled twin ``ekf/_update.py`` is cross-tested against
it) and the graph's GNSS factors (``slamnav/graph/factors.py``)."""

from __future__ import annotations

import numpy as np


def antenna_offset_n(R_nb: np.ndarray, lever_arm_b: np.ndarray) -> np.ndarray:
    """Antenna minus IMU position, navigation frame: ``R_nb l_b`` (m)."""
    return np.asarray(R_nb, float) @ np.asarray(lever_arm_b, float)


def antenna_velocity_offset_n(R_nb: np.ndarray, omega_nb_b: np.ndarray,
                              lever_arm_b: np.ndarray) -> np.ndarray:
    """Antenna minus IMU velocity, navigation frame: ``R_nb (omega_nb_b x l_b)`` (m/s), with
    ``omega_nb_b`` the body rate relative to the navigation frame (rad/s, FRD)."""
    return np.asarray(R_nb, float) @ np.cross(np.asarray(omega_nb_b, float),
                                              np.asarray(lever_arm_b, float))
