"""The files of a finished run folder, read and written in one place (``RunDir``), and the JSON
files of slamnav with one NaN policy (``write_json``).

The folder (docs/evaluation.md): ``trajectory.csv``, ``run.json`` (written last: its
presence means the folder is complete), ``metrics.json`` when the log has truth, ``map.csv`` /
``map.ply`` when the estimator mapped. Its life cycle (staging, the swap) is
:mod:`slamnav.io.run_dir`.

NaN policy: JSON has no NaN or infinity; every non-finite number is written as ``null`` (and a
reader gets None back). numpy scalars are written as the Python numbers they hold, tuples as
lists. ``json.dumps(..., allow_nan=False)`` guarantees no ``NaN`` token ever reaches a file.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from ..errors import LogFormatError, SlamnavError
from .atomic import write_text_atomic
from .run_dir import RUN_JSON

TRAJECTORY_CSV = "trajectory.csv"
METRICS_JSON = "metrics.json"
MAP_CSV = "map.csv"


def jsonable(v):
    """``v`` with every non-finite float as None, numpy scalars as Python numbers, tuples as
    lists (the one NaN policy)."""
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    return v


def dumps_json(data) -> str:
    return json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"


def write_json(path: str | Path, data) -> None:
    """``data`` as indented JSON at ``path``, atomically, NaN as null."""
    write_text_atomic(Path(path), dumps_json(data))


def read_json(path: str | Path) -> dict:
    """The JSON object at ``path``; a file that is not one is a LogFormatError naming it."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise LogFormatError("not a UTF-8 JSON file", path=p) from None
    except ValueError as e:
        raise LogFormatError(f"not valid JSON ({e})", path=p) from None
    if not isinstance(data, dict):
        raise LogFormatError("not a JSON object", path=p)
    return data


@dataclasses.dataclass(frozen=True)
class RunDir:
    """A run folder written by ``slamnav run`` (or ``batch``/``montecarlo`` per estimator)."""

    path: Path

    def __post_init__(self):
        object.__setattr__(self, "path", Path(self.path))

    @property
    def run_json_path(self) -> Path:
        return self.path / RUN_JSON

    @property
    def trajectory_path(self) -> Path:
        return self.path / TRAJECTORY_CSV

    @property
    def metrics_path(self) -> Path:
        return self.path / METRICS_JSON

    @property
    def map_csv_path(self) -> Path:
        return self.path / MAP_CSV

    def is_complete(self) -> bool:
        """run.json (written last) is a valid JSON object and trajectory.csv is there."""
        try:
            self.run()
        except (OSError, SlamnavError):
            return False
        return self.trajectory_path.is_file()

    def run(self) -> dict:
        """run.json; a folder without it is not a finished run (SlamnavError)."""
        if not self.run_json_path.is_file():
            raise SlamnavError(f"{self.path}: not a finished run folder (no {RUN_JSON})")
        return read_json(self.run_json_path)

    def metrics(self) -> dict | None:
        """metrics.json, or None when the run has none (a log without truth)."""
        return read_json(self.metrics_path) if self.metrics_path.is_file() else None

    def time_ref_s(self) -> float:
        """run.json ``time_ref_s``: what to add to the trajectory's t for the log's clock."""
        return float(self.run().get("time_ref_s") or 0.0)

    def log_path(self) -> Path:
        """The log (native file or manifest) run.json names, resolved against the folder."""
        lp = self.run().get("log")
        if not lp:
            raise SlamnavError(f"{self.path}: run.json names no log; cannot find the truth")
        p = Path(lp)
        return p if p.is_absolute() else (self.path / p).resolve()

    def write_run(self, record: dict) -> None:
        write_json(self.run_json_path, record)

    def write_metrics(self, metrics: dict) -> None:
        write_json(self.metrics_path, metrics)
