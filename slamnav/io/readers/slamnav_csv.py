"""The slamnav trajectory CSV (``trajectory.csv`` of a run folder) as a truth source.

Time system: the ``t`` column is on the log's clock (GPS seconds for real logs); it is made
relative to the log's ``time_ref_s``. Units and columns: see :mod:`slamnav.io.trajectory_csv`.
"""

from __future__ import annotations

from pathlib import Path

from ...types import Trajectory
from ..trajectory_csv import read_trajectory_csv


def read_slamnav_truth(path: str | Path, time_ref_s: float) -> Trajectory:
    """A truth file; velocity and attitude may be ``nan`` where the reference lacks them (an
    RTK-only truth): those are not scored (:attr:`Trajectory.partial`)."""
    return read_trajectory_csv(path, time_ref_s=time_ref_s, label="truth", partial=True)
