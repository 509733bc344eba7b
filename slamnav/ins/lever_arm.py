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
    return np.asarray(R_nb, float) @ cross3(omega_nb_b, lever_arm_b)


def cross3(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors: the products and differences ``np.cross`` makes (the same
    float64 values), without its axis handling (~20 us a call; the graph calls it per fix)."""
    a0, a1, a2 = np.asarray(a, float).tolist()
    b0, b1, b2 = np.asarray(b, float).tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
