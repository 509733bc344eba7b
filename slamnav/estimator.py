"""The one interface every estimator implements, the one result type, and the registry.

An estimator is a class with ``name`` and ``run(log, config, progress) -> RunResult``. It gets
the log *without truth* (``FlightLog.without_truth``) and must not print or exit. Implementations
are imported lazily by name so that ``slamnav --help`` never imports gtsam.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Protocol

import numpy as np

from .config import SlamnavConfig
from .errors import UnknownEstimatorError
from .progress import Progress
from .types import FlightLog, LandmarkMap, Trajectory


@dataclass(frozen=True, eq=False)
class TimeSeries:
    """A named diagnostic series (innovations, NIS, residuals, gating decisions, kernel
    weights...) for plots and rerun: ``values`` has one row per ``t``; ``columns`` names them."""

    t: np.ndarray
    values: np.ndarray  #: (N,) or (N, k)
    columns: tuple[str, ...] = ()
    unit: str = ""


@dataclass(frozen=True, eq=False)
class RunDiagnostics:
    """What an estimator reports besides its solution. ``counters`` go to run.json (e.g.
    ``gnss_rejected``, ``imu_nonfinite_dropped``); ``latencies_s`` are per-update wall times of
    incremental estimators; ``series`` feed plots and rerun; ``events`` are (t, text) notes
    (e.g. "eps-mode engaged"); ``warnings`` are one-line notes of conditions that did not stop
    the run but make its result doubtful (run.json ``warnings``, merged with what the run logged
    at WARNING level, see :mod:`slamnav.runwarnings`)."""

    counters: Mapping[str, int] = field(default_factory=dict)
    values: Mapping[str, float | str] = field(default_factory=dict)
    latencies_s: np.ndarray | None = None
    series: Mapping[str, TimeSeries] = field(default_factory=dict)
    events: tuple[tuple[float, str], ...] = ()
    #: (t_start, t_end) s of every standstill the estimator detected (run.json ``standstills``)
    standstills: tuple[tuple[float, float], ...] = ()
    warnings: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "counters", MappingProxyType(dict(self.counters)))
        object.__setattr__(self, "values", MappingProxyType(dict(self.values)))
        object.__setattr__(self, "series", MappingProxyType(dict(self.series)))
        object.__setattr__(self, "events", tuple(self.events))
        object.__setattr__(self, "standstills", tuple((float(a), float(b))
                                                      for a, b in self.standstills))
        object.__setattr__(self, "warnings", tuple(self.warnings))


@dataclass(frozen=True, eq=False)
class RunResult:
    """What every estimator returns.

    ``trajectory`` is the estimator's own answer (for ``isam2`` the causal, online estimates);
    ``extra_trajectories`` holds others (e.g. ``"smoothed"`` for iSAM2's final solution, ``"forward"``
    for ekf-rts's filter pass)."""

    estimator: str
    trajectory: Trajectory
    landmark_map: LandmarkMap | None = None
    extra_trajectories: Mapping[str, Trajectory] = field(default_factory=dict)
    diagnostics: RunDiagnostics = field(default_factory=RunDiagnostics)
    output_note: str = ""  #: e.g. how trajectory.csv epochs were produced (IMU rate, interpolation)

    def __post_init__(self):
        object.__setattr__(self, "extra_trajectories", MappingProxyType(dict(self.extra_trajectories)))


class Estimator(Protocol):
    name: str

    def run(self, log: FlightLog, config: SlamnavConfig, progress: Progress) -> RunResult: ...


#: estimator name -> "module:factory"; the factory takes the name and returns an Estimator
REGISTRY: Mapping[str, str] = MappingProxyType({
    "ekf": "slamnav.ekf.estimator:make_estimator",
    "ekf-rts": "slamnav.ekf.estimator:make_estimator",
    "batch": "slamnav.graph.estimator:make_estimator",
    "isam2": "slamnav.graph.estimator:make_estimator",
    "fixed-lag": "slamnav.graph.estimator:make_estimator",
})

ESTIMATOR_NAMES = tuple(REGISTRY)


def get_estimator(name: str) -> Estimator:
    """Instantiate a registered estimator by name (imports its package on demand)."""
    if name not in REGISTRY:
        raise UnknownEstimatorError(
            f"unknown estimator {name!r}; choose one of: {', '.join(REGISTRY)}")
    mod_name, factory = REGISTRY[name].split(":")
    return getattr(importlib.import_module(mod_name), factory)(name)
