"""Zero-velocity and zero-motion factors at the keyframes inside detected standstills.

The standstills are those of :func:`slamnav.ins.standstill.detect_standstills` (the same
detection the EKF uses) that a GNSS speed confirms: a factor is never refused afterwards, as
the EKF's gated updates are, and a vibration-free (filtered) IMU looks still in uniform motion. At every keyframe inside one the velocity (in the Earth-fixed tangent
frame n0) is zero: a ``PriorFactorVector`` on ``V(k)`` of 1-sigma ``zero_velocity_sigma_mps``;
between consecutive keyframes inside the same standstill the body does not move against the
Earth: a ``BetweenFactorPose3`` with the identity, rotation 1-sigma ``zero_rotation_sigma_dph``
times the interval combined with the gyro's angle random walk over it, ``ARW sqrt(dt)`` (no
tighter than the IMU factor can resolve: tighter ones leave iSAM2's QR indeterminate), and
position 1-sigma ``zero_velocity_sigma_mps`` times the interval. With the
IMU factor between the same keyframes this makes the gyro bias observable as the EKF's ZARU
does (its rate is the Earth rate, which the preintegration removes).
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from ..ins.standstill import StillThresholds, detect_standstills, gnss_confirmed
from ..types import FlightLog
from ..units import DPH_TO_RPS
from .keys import V, X



def standstill_factors(log: FlightLog, kf_t: np.ndarray, v_sigma_mps: float,
                       rot_sigma_dph: float):
    """``(factors_per_keyframe: dict k -> list, standstills, counters)``."""
    imu = log.imu
    th = StillThresholds()
    found = detect_standstills(imu.t, imu.gyro, imu.accel, log.meta.imu_noise, log.gnss, th)
    # unlike the EKF's gated updates a factor is never refused: only confirmed standstills
    stills = tuple(s for s in found if gnss_confirmed(s, log.gnss, th.max_speed_mps))
    out: dict[int, list] = {}
    n_v = n_m = 0
    zero_v = gtsam.noiseModel.Isotropic.Sigma(3, v_sigma_mps)
    arw = log.meta.imu_noise.gyro_arw
    for s in stills:
        ks = np.flatnonzero((kf_t >= s.t_start) & (kf_t <= s.t_end))
        for i, k in enumerate(ks):
            out.setdefault(int(k), []).append(gtsam.PriorFactorVector(V(int(k)), np.zeros(3), zero_v))
            n_v += 1
            if i == 0:
                continue
            dt = float(kf_t[k] - kf_t[ks[i - 1]])
            sig = np.r_[np.full(3, math.hypot(rot_sigma_dph * DPH_TO_RPS * dt, arw * math.sqrt(dt))),
                        np.full(3, max(v_sigma_mps * dt, 1e-6))]
            out[int(k)].append(gtsam.BetweenFactorPose3(X(int(ks[i - 1])), X(int(k)), gtsam.Pose3(),
                                                        gtsam.noiseModel.Diagonal.Sigmas(sig)))
            n_m += 1
    counters = {"standstills": len(found), "standstills_confirmed": len(stills),
                "zero_velocity_factors": n_v,
                "zero_motion_factors": n_m}
    return out, stills, counters
