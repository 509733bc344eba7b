"""The KITTI evaluation protocol of gtsam's ``IMUKittiExampleGPS``, on the files of the gtsam
wheel read through ``slamnav/io/readers/kitti.py`` (``scripts/kitti_gtsam.py``, docs/graph.md).

Fix selection (file row ``i``, row 0 being a garbage start sample):

- ``example``: exactly the information the example uses -- the fixes with ``i % skip == 0``
  (sigma sqrt(0.07) m per axis) and fix 1 with sigma 1 m (the example's start-up position
  prior); held out: every other fix from row 1 on (422 for skip 10);
- ``offset1``: the fixes with ``i % skip == 1`` (an older selection, docs/graph.md).

Score: 3D RMS of the estimate (interpolated at the fix times) against the held-out fixes.

The case is the files ``slamnav run`` reads (:func:`write_example_files`, :func:`write_example_config`),
and :func:`load_case` loads them through the manifest loader, so the script's figure and the
CLI's (:func:`score_run` on its trajectory.csv) are one (docs/graph.md, KITTI).
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

from .. import geo
from ..config import SlamnavConfig
from ..configtools import dumps_toml, read_text
from ..errors import LogFormatError
from ..imu_presets import NOISE_KEYS, OPTIONAL_KEYS
from ..io.atomic import write_text_atomic
from ..io.manifest import load_manifest
from ..io.readers.kitti import DEFAULT_SIGMA_M, SIGMA_HEADER, read_kitti_gnss
from ..io.readers.text import iter_data_lines
from ..io.trajectory_csv import read_trajectory_csv
from ..types import FlightLog, ImuNoiseSpec

START_SIGMA_M = 1.0  #: the example's start-up position prior at fix 1 (precision 1)
SELECTIONS = ("example", "offset1")
#: the example's start-up bias prior (sigma_init_b), separate from the metadata's random walk
EXAMPLE_PRIOR_BIAS_SIGMA = {"prior_accel_bias_sigma": 0.1, "prior_gyro_bias_sigma": 5.0e-5}
#: the car's configuration (docs/graph.md, "The car's non-holonomic constraint"): the constraint
#: with a 1-sigma that covers what this log's IMU shows of it -- the unconstrained batch, at the
#: given fixes only (within 1 s of one, where its velocity and attitude are best known), has
#: 0.39 m/s RMS lateral and 0.14 m/s vertical velocity in the IMU's axes, so 0.1 m/s (a car
#: with its IMU on the rear axle) contradicts the data and 0.5 m/s does not
CAR_GRAPH = {"nhc": True, "nhc_sigma_mps": 0.5}


@dataclasses.dataclass(frozen=True)
class KittiCase:
    log: FlightLog
    t_held: np.ndarray  #: held-out fix times (s after the log's reference)
    lla_held: np.ndarray  #: held-out fixes (rad, rad, m)
    rows_held: np.ndarray  #: their row indices in the GPS file
    t_ref_file: float  #: the files' time of the log's t = 0


@dataclasses.dataclass(frozen=True)
class ExampleFiles:
    """The example's case as the files ``slamnav run`` reads (:func:`write_example_files`)."""

    manifest: Path  #: the KITTI manifest: the wheel's IMU file, the given fixes, the noise
    gps_given: Path  #: the given fixes (KITTI GPS layout with a per-fix sigma column)
    gps_held_out: Path  #: the held-out fixes (KITTI GPS layout), for :func:`score_run`
    rows_held: np.ndarray  #: their row indices in the wheel's GPS file


def used_rows(n_rows: int, skip: int, selection: str) -> np.ndarray:
    """Boolean mask over the GPS file rows of the fixes given to the estimator (row 0 never)."""
    i = np.arange(n_rows)
    if selection == "example":
        m = (i % skip == 0) | (i == 1)
    elif selection == "offset1":
        m = i % skip == 1
    else:
        raise ValueError(f"selection must be one of {SELECTIONS}, got {selection!r}")
    m[0] = False
    return m


def imu_noise(n_gps_steps: int, imu_period_s: float) -> ImuNoiseSpec:
    """White noise and bias random walk from ``KittiEquivBiasedImu_metadata.txt`` as the shipped
    example uses them. Its bias between-factor over GPS step ``s`` (1 s) has the sigma
    ``sqrt(N_s) * bias_sigma`` with ``N_s`` the CUMULATIVE IMU sample count (the counter is not
    reset per step in the wheel's copy), i.e. a random walk whose density grows along the run. We
    take the constant density that accumulates the same total bias variance over the run:
    ``sqrt(rate * (n + 1) / 2) * bias_sigma`` (an ImuNoiseSpec random walk reaches its
    bias_sigma in one hour, hence the factor 60)."""
    k = math.sqrt((n_gps_steps + 1) / (2.0 * imu_period_s))
    rw_a, rw_g = 1.67e-4 * k, 2.91e-6 * k
    return ImuNoiseSpec(gyro_arw=1.75e-4, accel_vrw=0.01, gyro_bias_sigma=rw_g * 60.0,
                        accel_bias_sigma=rw_a * 60.0, bias_corr_time_s=math.inf)


#: the IMU period the example's metadata states (its noise densities are per sample of it), s
EXAMPLE_IMU_PERIOD_S = 0.0100395199348279


def _gps_rows(gps_path: Path) -> tuple[str, list[str]]:
    """The header and the data rows (text, in the reader's row order) of a KITTI GPS file."""
    lines = read_text(gps_path).splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip())
    rows = [s for _n, s in iter_data_lines(lines[start + 1:])]
    if len(rows) != len(read_kitti_gnss(gps_path)):
        raise LogFormatError("expected the wheel's KITTI GPS file: a header line, then rows in "
                             "time order", path=gps_path)
    return lines[start].strip(), rows


def _example_manifest(imu_path: Path, gps_given: Path, n_gps_rows: int) -> dict:
    """The manifest (as a dict) of the example's case: the IMU noise of :func:`imu_noise` in the
    manifest's units, no GNSS velocity, a car (``[vehicle]``; its constraint only with
    :data:`CAR_GRAPH`)."""
    b = imu_noise(n_gps_rows - 1, EXAMPLE_IMU_PERIOD_S).to_boundary_units()
    noise = {k: b[k] for k in NOISE_KEYS if k not in OPTIONAL_KEYS}
    return {"name": "kitti-gtsam-example",
            "imu": {"path": str(Path(imu_path).resolve()), "format": "kitti-gtsam", "noise": noise},
            "gnss": {"path": gps_given.name, "format": "kitti-gtsam", "use_velocity": False},
            "vehicle": {"kind": "car"}}


def write_example_files(out_dir: str | Path, imu_path: str | Path, gps_path: str | Path,
                        skip: int = 10, selection: str = "example") -> ExampleFiles:
    """Write the example's case into ``out_dir`` for ``slamnav run``: the given fixes of
    :func:`used_rows` (row 1 with the 1 m of :data:`START_SIGMA_M`, the others with the reader's
    sqrt(0.07) m) as a KITTI GPS file with a sigma column, the held-out ones (from row 1 on) as a
    plain one, and the manifest ``kitti_example.toml`` naming the wheel's IMU file."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    header, rows = _gps_rows(Path(gps_path))
    used = used_rows(len(rows), skip, selection)
    held = ~used
    held[0] = False
    given = [f"{rows[i]},{START_SIGMA_M if i == 1 else DEFAULT_SIGMA_M!r}" for i in np.flatnonzero(used)]
    f = ExampleFiles(out / "kitti_example.toml", out / "gps_given.txt", out / "gps_held_out.txt",
                     np.flatnonzero(held))
    write_text_atomic(f.gps_given, "\n".join([SIGMA_HEADER, *given]) + "\n")
    write_text_atomic(f.gps_held_out, "\n".join([header, *(rows[i] for i in f.rows_held)]) + "\n")
    write_text_atomic(f.manifest, dumps_toml(_example_manifest(Path(imu_path), f.gps_given, len(rows))))
    return f


def held_out_fixes(f: ExampleFiles) -> tuple[np.ndarray, np.ndarray]:
    """(t on the files' clock, lla) of the held-out fixes, read through the KITTI reader."""
    gs = read_kitti_gnss(f.gps_held_out)
    return gs.t0_s + gs.t, gs.lla


def load_case(imu_path: str | Path, gps_path: str | Path, skip: int = 10,
              selection: str = "example", work_dir: str | Path | None = None) -> KittiCase:
    """The example's case loaded as ``slamnav run`` loads it: the files of
    :func:`write_example_files` (in ``work_dir``, else a temporary folder) read through the
    manifest loader. The log is a car's (``[vehicle] kind = "car"``, the OXTS unit in the car's
    axes): the graph adds the non-holonomic constraint only when its configuration asks for it
    (:data:`CAR_GRAPH`). The graph starts at the first given fix (row 1)."""
    with tempfile.TemporaryDirectory() as tmp:
        f = write_example_files(work_dir or tmp, imu_path, gps_path, skip, selection)
        lg = load_manifest(f.manifest)
        t_held, lla_held = held_out_fixes(f)
    ref = lg.meta.time_ref_s
    return KittiCase(lg, t_held - ref, lla_held, f.rows_held, ref)


def score_run(run_dir: str | Path, f: ExampleFiles, name: str = "trajectory.csv") -> tuple[float, int]:
    """:func:`held_out_rms` of a finished ``slamnav run`` (its ``name`` CSV, on the files' clock)."""
    tr = read_trajectory_csv(Path(run_dir) / name)
    t_held, lla_held = held_out_fixes(f)
    return held_out_rms(tr.t, tr.lla, t_held, lla_held)


def held_out_rms(t, lla, t_held, lla_held) -> tuple[float, int]:
    """3D RMS (m) of a trajectory (t, lla) interpolated at the held-out fixes inside its span."""
    m = (t_held >= t[0]) & (t_held <= t[-1])
    est = np.stack([np.interp(t_held[m], t, lla[:, i]) for i in range(3)], -1)
    e = geo.lla_diff_to_ned(est, lla_held[m])
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))), int(m.sum())


def example_config(base: SlamnavConfig | None = None, overrides: dict | None = None,
                   car: bool = True) -> SlamnavConfig:
    """``base`` (the defaults) with the example's start-up bias prior (sigma_init_b: accel
    0.1 m/s^2, gyro 5e-5 rad/s), the car's configuration :data:`CAR_GRAPH` when ``car`` and the
    ``[graph]`` ``overrides``."""
    cfg = base or SlamnavConfig()
    g = {**EXAMPLE_PRIOR_BIAS_SIGMA, **(CAR_GRAPH if car else {}), **(overrides or {})}
    return dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, **g))


def write_example_config(path: str | Path, overrides: dict | None = None, car: bool = True) -> Path:
    """The ``[graph]`` section of :func:`example_config` as a ``--config`` file for ``slamnav
    run``. Returns the path."""
    g = {**EXAMPLE_PRIOR_BIAS_SIGMA, **(CAR_GRAPH if car else {}), **(overrides or {})}
    write_text_atomic(path, dumps_toml({"graph": g}))
    return Path(path)
