"""``DIR/live.csv``: the trajectory layout (:mod:`slamnav.io.trajectory_csv`) appended in
complete rows while the run goes on, flushed at least once a second; at the end the same rows
become ``trajectory.csv`` (written atomically). Rows are decimated like ``slamnav run`` does
(``output.rate_hz``; 0 = every IMU sample)."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import pyarrow as pa

from ..frames import euler_sigma, quat_to_euler
from ..io.atomic import atomic_path
from ..io.csv_table import csv_bytes
from ..io.trajectory_csv import trajectory_table
from ..types import Trajectory
from .ekf_live import Row

FLUSH_INTERVAL_S = 1.0


def rows_trajectory(rows: Sequence[Row], sig_cols: dict[str, slice], label: str) -> Trajectory:
    """Rows as a Trajectory; ``sig_cols``: where the bias sigmas sit in ``Row.sig``."""
    nav = np.array([r.nav for r in rows])
    sig = np.array([r.sig for r in rows])
    par = np.array([r.par for r in rows])
    cov = np.zeros((len(rows), 3, 3))
    cov[:, [0, 1, 2], [0, 1, 2]] = sig[:, 6:9] ** 2
    q = nav[:, 6:10]
    bg, ba = sig_cols.get("gyro_bias"), sig_cols.get("accel_bias")
    return Trajectory(np.array([r.t for r in rows]), nav[:, 0:3], nav[:, 3:6], q, sig[:, 0:3],
                      sig[:, 3:6], euler_sigma(quat_to_euler(q), cov), par[:, 0:3], par[:, 6:9],
                      None if bg is None else sig[:, bg], None if ba is None else sig[:, ba],
                      label=label)


class LiveCsv:
    def __init__(self, path: Path, sig_cols: dict[str, slice], rate_hz: float, label: str):
        self.path, self.sig_cols, self.label = Path(path), sig_cols, label
        self.step = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        self._rows: list[Row] = []
        self._header = False
        self._last: Row | None = None  # the newest row, kept for the end (offline keeps it too)
        self._last_written = False
        self._grid0: float | None = None
        self._gi = 0
        self._flushed = time.monotonic()
        self.n_rows = 0
        self.time_ref_s = 0.0  #: added to t in the file (the file sources' GPS seconds)

    def add(self, rows: Sequence[Row]) -> None:
        for r in rows:
            self._last, self._last_written = r, self._take(r.t)
            if self._last_written:
                self._rows.append(r)

    def _take(self, t: float) -> bool:
        """The grid of ``np.arange(t0, t_end, step)``: a row is kept at the first row at or
        after each grid time."""
        if self.step == 0.0:
            return True
        if self._grid0 is None:
            self._grid0, self._delta = t, (t + self.step) - t
        if t < self._grid0 + self._gi * self._delta:
            return False
        while self._grid0 + self._gi * self._delta <= t:
            self._gi += 1
        return True

    def flush_if_due(self) -> Trajectory | None:
        if time.monotonic() - self._flushed >= FLUSH_INTERVAL_S:
            return self.flush()
        return None

    def flush(self) -> Trajectory | None:
        """Append the rows held; returns them (None: there were none)."""
        self._flushed = time.monotonic()
        if not self._rows:
            return None
        tr = rows_trajectory(self._rows, self.sig_cols, self.label)
        cols, data = trajectory_table(tr, self.time_ref_s)
        body = bytes(csv_bytes(_table(cols, data)))
        if not self._header:
            body = (",".join(cols) + "\n").encode() + body
            self._header = True
        os.write(self._fd, body)  # one write of whole lines (O_APPEND)
        self.n_rows += len(self._rows)
        self._rows = []
        return tr

    def close(self) -> Trajectory | None:
        """Write what is left (and the last row, as ``slamnav run`` keeps it) and close;
        returns the rows of that last write."""
        if self._last is not None and not self._last_written:
            self._rows.append(self._last)
            self._last_written = True
        tr = self.flush()
        os.close(self._fd)
        return tr

    def copy_to(self, dest: Path) -> None:
        """The rows written so far, as ``dest`` (atomically)."""
        with atomic_path(dest) as tmp:
            shutil.copyfile(self.path, tmp)


def _table(cols, data) -> pa.Table:
    return pa.table({c: np.ascontiguousarray(data[:, j]) for j, c in enumerate(cols)})
