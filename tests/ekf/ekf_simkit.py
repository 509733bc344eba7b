"""Simulated flights and truth helpers for the EKF tests (cached: the simulator is deterministic)."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from slamnav import frames
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.states import StateLayout, build_layout
from slamnav.imu_belief import ekf_belief
from slamnav.resources import shipped_path
from slamnav.types import ImuNoiseSpec


def layout_of(cfg: EkfConfig, noise: ImuNoiseSpec) -> StateLayout:
    """The EKF's state layout for the noise spec ``noise`` as the estimator resolves it."""
    return build_layout(cfg, ekf_belief(noise, cfg))


@lru_cache(maxsize=8)
def paper_log(seed: int = 1, duration_s: float | None = None, perfect: bool = False,
              gnss_sigma_scale: float = 1.0):
    """The paper_uav flight; ``perfect``: error-free IMU; GNSS sigmas scaled."""
    from slamnav.sim import loads_scenario, simulate
    txt = shipped_path("paper_uav.toml").read_text()
    if perfect:
        txt = txt.replace('grade = "tactical"', 'grade = "perfect"\nbelief = "navigation"')
    if gnss_sigma_scale != 1.0:
        s = gnss_sigma_scale
        txt = txt.replace("pos_sigma_m = [1.5, 1.5, 3.0]", f"pos_sigma_m = [{1.5 * s}, {1.5 * s}, {3.0 * s}]")
        txt = txt.replace("vel_sigma_mps = [0.05, 0.05, 0.1]",
                          f"vel_sigma_mps = [{0.05 * s}, {0.05 * s}, {0.1 * s}]")
    return simulate(loads_scenario(txt), seed=seed, duration_s=duration_s)


def truth_init_config(log, att_sigma_deg=(0.05, 0.05, 0.05), **ekf) -> SlamnavConfig:
    """A configuration whose initial state is the truth at the first sample (tests only)."""
    tr = log.truth
    rpy = np.degrees(frames.quat_to_euler(tr.q_nb[0]))
    return SlamnavConfig(ekf=EkfConfig(
        init_mode="config",
        init_lla_deg=(math.degrees(tr.lla[0, 0]), math.degrees(tr.lla[0, 1]), float(tr.lla[0, 2])),
        init_vel_n=tuple(float(v) for v in tr.vel_n[0]), init_rpy_deg=tuple(float(a) for a in rpy),
        init_att_sigma_deg=att_sigma_deg, init_pos_sigma_m=0.5, init_vel_sigma_mps=0.05, **ekf))


def nav_errors(traj, truth):
    """(dp_n m, dv_n m/s, dtheta_n rad) of ``traj`` against ``truth`` at traj's epochs."""
    from slamnav import geo
    k = np.searchsorted(truth.t, traj.t)
    return (geo.lla_diff_to_ned(traj.lla, truth.lla[k]), traj.vel_n - truth.vel_n[k],
            frames.attitude_error_n(traj.R_nb, truth.R_nb[k]))
