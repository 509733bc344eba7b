"""Ablations of a scenario's simulated IMU: its ``[imu.errors]`` magnitudes overridden (the
``--truth KEY=VALUE`` of ``scripts/ekf_montecarlo.py`` and ``scripts/reproduce_paper.py``)."""

from __future__ import annotations

import dataclasses
import math

from ..types import ImuNoiseSpec
from .scenario import Scenario


def with_imu_errors(sc: Scenario, overrides: dict) -> Scenario:
    """``sc`` with the ``[imu.errors]`` fields ``overrides`` replaced (unchanged when empty)."""
    if not overrides:
        return sc
    errors = dataclasses.replace(sc.imu.errors, **overrides)
    return dataclasses.replace(sc, imu=dataclasses.replace(sc.imu, errors=errors))


def legacy_belief(noise: ImuNoiseSpec) -> ImuNoiseSpec:
    """The noise spec the simulator's belief gave before the turn-on / misalignment fields: the
    turn-on sigma as the single Gauss-Markov bias sigma, no turn-on part, misalignments unknown
    (the EKF's defaults). An ablation of what the filter is told, not of the flight."""
    return dataclasses.replace(
        noise, gyro_bias_sigma=noise.gyro_bias_turn_on_sigma or noise.gyro_bias_sigma,
        accel_bias_sigma=noise.accel_bias_turn_on_sigma or noise.accel_bias_sigma,
        gyro_bias_turn_on_sigma=0.0, accel_bias_turn_on_sigma=0.0,
        gyro_misalign_sigma=math.nan, accel_misalign_sigma=math.nan)
