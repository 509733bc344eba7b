"""Run an estimator on a flight log and write its output folder (INTERFACES.md "Run outputs").

``run_log_to_dir`` is the one place that turns a :class:`RunResult` into files: trajectory.csv,
map.csv/map.ply, metrics.json (when the log has truth), run.json (written last: its presence means
the folder is complete) and optionally run.rrd. Every file is written atomically.

run.json's ``timings_s`` splits the wall time of a run into phases: ``import`` (for the first
run of a process, from the process's start to the estimator's modules being loaded,
interpreter start-up included; for later runs of a long-lived worker, the estimator's own
imports), ``load`` (reading the log), ``estimate`` (the estimator) and ``write`` (every output
file but run.json itself). ``import`` and ``load`` are null when the caller passed a loaded log.
"""

from __future__ import annotations

import json
import logging
import math
import os
import platform
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .config import SlamnavConfig
from .configtools import to_dict
from .errors import LogFormatError, SlamnavError
from .estimator import RunResult, get_estimator
from .io.atomic import write_text_atomic
from .io.native import is_native_log, read_flightlog
from .io.trajectory_csv import write_trajectory_csv
from .progress import NULL_PROGRESS, Progress
from .types import FlightLog, Trajectory

log_ = logging.getLogger(__name__)

RUN_JSON = "run.json"
_RUNS_IN_PROCESS: list[str] = []  # run_path_to_dir calls so far (the first one pays the imports)


@dataclass(frozen=True, eq=False)
class RunSummary:
    result: RunResult
    out_dir: Path
    metrics: dict | None
    wall_s: float
    files: tuple[Path, ...]


def load_log(path: str | Path) -> FlightLog:
    """A native log (``.h5`` written by simulate/import) or a dataset manifest (``.toml``)."""
    p = Path(path)
    if not p.exists():
        raise LogFormatError("file not found", path=p)
    if p.is_dir():
        cand = p / "flight.h5"
        if cand.exists():
            return read_flightlog(cand)
        raise LogFormatError("is a folder without flight.h5 (give a log file or a manifest)", path=p)
    if is_native_log(p):
        return read_flightlog(p)
    if p.suffix.lower() == ".toml":
        from .io.manifest import load_manifest
        return load_manifest(p)
    raise LogFormatError("neither a slamnav native log (.h5) nor a dataset manifest (.toml)", path=p)


def resolve_log_path(path: str | Path) -> Path:
    p = Path(path)
    if p.is_dir() and (p / "flight.h5").exists():
        p = p / "flight.h5"
    return p.resolve()


def resample(tr: Trajectory, rate_hz: float) -> Trajectory:
    """Decimate a trajectory to about ``rate_hz`` (nearest samples; never sparser than asked)."""
    if rate_hz <= 0 or len(tr) < 2:
        return tr
    step = 1.0 / rate_hz
    grid = np.arange(tr.t[0], tr.t[-1] + 1e-9, step)
    idx = np.unique(np.clip(np.searchsorted(tr.t, grid), 0, len(tr) - 1))
    idx = np.union1d(idx, [len(tr) - 1])
    return tr.select(idx)


def process_age_s() -> float | None:
    """Seconds since this process started (Linux ``/proc``; ``None`` elsewhere)."""
    try:
        stat = Path("/proc/self/stat").read_text()
        start_ticks = int(stat.rsplit(")", 1)[1].split()[19])  # field 22: starttime
        return time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def _peak_rss_mb() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024.0 if sys.platform != "darwin" else r / 1024.0 / 1024.0


def _latency_stats(lat) -> dict | None:
    if lat is None or len(lat) == 0:
        return None
    lat = np.asarray(lat, float)
    return {"count": int(lat.size), "median_s": float(np.median(lat)),
            "p95_s": float(np.percentile(lat, 95)), "max_s": float(np.max(lat))}


def _jsonable(v):
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def write_json(path: Path, data: dict) -> None:
    write_text_atomic(path, json.dumps(_jsonable(data), indent=2, sort_keys=False) + "\n")


def run_log_to_dir(log: FlightLog, estimator: str, out_dir: str | Path, config: SlamnavConfig, *,
                   log_path: str | Path | None = None, progress: Progress = NULL_PROGRESS,
                   rerun_path: str | Path | None = None,
                   timings_s: dict | None = None) -> RunSummary:
    """Run ``estimator`` on ``log`` (without its truth) and write the output folder.
    ``timings_s`` may carry the ``import`` and ``load`` phases the caller measured."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stale = out / RUN_JSON
    if stale.exists():
        stale.unlink()  # the folder is incomplete until the new run.json is written
    est = get_estimator(estimator)
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    result = est.run(log.without_truth(), config, progress)
    wall = time.perf_counter() - t_start
    cpu = time.process_time() - cpu_start
    t_write = time.perf_counter()
    files: list[Path] = []

    tr = resample(result.trajectory, config.output.rate_hz)
    files.append(write_trajectory_csv(tr, out / "trajectory.csv", log.meta.time_ref_s))
    origin = result.trajectory.lla[0]
    if result.landmark_map is not None and len(result.landmark_map):
        from .mapping.export import write_map_csv, write_map_ply
        files.append(write_map_csv(result.landmark_map, out / "map.csv"))
        files.append(write_map_ply(result.landmark_map, out / "map.ply", origin))
    metrics = None
    if log.truth is not None:
        from .eval.metrics import run_metrics
        metrics = run_metrics(log, result)
        metrics_path = out / "metrics.json"
        write_json(metrics_path, metrics)
        files.append(metrics_path)
    if rerun_path is not None or config.output.rerun:
        from .viz.recording import write_recording
        rr_path = Path(rerun_path) if rerun_path is not None else out / "run.rrd"
        write_recording(rr_path, log, {estimator: result})
        files.append(rr_path)

    d = result.diagnostics
    timings = {"import": None, "load": None, **(timings_s or {}), "estimate": wall,
               "write": time.perf_counter() - t_write}
    run = {
        "estimator": estimator,
        "slamnav_version": __version__,
        "log": str(Path(log_path).resolve()) if log_path is not None else None,
        "flight": log.meta.name,
        "time_system": log.meta.time_system,
        "time_ref_s": log.meta.time_ref_s,
        "t_span_s": list(log.t_span),
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "timings_s": timings,
        "imu_samples": len(log.imu),
        "imu_samples_per_wall_s": len(log.imu) / wall if wall > 0 else None,
        "realtime_factor": log.duration_s / wall if wall > 0 else None,
        "peak_memory_mb": _peak_rss_mb(),
        "trajectory_rows": len(tr),
        "output_note": result.output_note,
        "update_latency": _latency_stats(d.latencies_s),
        "counters": dict(d.counters),
        "values": dict(d.values),
        "events": [[t, s] for t, s in d.events[:1000]],
        "standstills": [list(iv) for iv in d.standstills],
        "warnings": list(d.warnings),
        "extra_trajectories": sorted(result.extra_trajectories),
        "config": to_dict(config),
        "host": {"python": platform.python_version(), "machine": platform.machine()},
    }
    write_json(out / RUN_JSON, run)
    files.append(out / RUN_JSON)
    log_.info("%s on %s: %.2f s wall, outputs in %s", estimator, log.meta.name, wall, out)
    return RunSummary(result=result, out_dir=out, metrics=metrics, wall_s=wall, files=tuple(files))


def outputs_complete(out_dir: str | Path) -> bool:
    """True when ``out_dir`` holds a finished run (run.json is written last)."""
    p = Path(out_dir) / RUN_JSON
    if not p.is_file():
        return False
    try:
        json.loads(p.read_text())
    except (OSError, ValueError):
        return False
    return (Path(out_dir) / "trajectory.csv").is_file()


def run_path_to_dir(log_path: str | Path, estimator: str, out_dir: str | Path,
                    config: SlamnavConfig, *, progress: Progress = NULL_PROGRESS,
                    rerun_path: str | Path | None = None) -> RunSummary:
    """``load_log`` + ``run_log_to_dir`` (what ``slamnav run`` and the batch workers do)."""
    t0 = time.perf_counter()
    get_estimator(estimator)  # the estimator's modules: the end of the import phase
    t_import = time.perf_counter() - t0
    if not _RUNS_IN_PROCESS:
        t_import = process_age_s() or t_import
    _RUNS_IN_PROCESS.append(estimator)
    t0 = time.perf_counter()
    lp = resolve_log_path(log_path)
    log = load_log(lp)
    timings = {"import": t_import, "load": time.perf_counter() - t0}
    return run_log_to_dir(log, estimator, out_dir, config, log_path=lp, progress=progress,
                          rerun_path=rerun_path, timings_s=timings)


__all__ = ["RunSummary", "load_log", "run_log_to_dir", "run_path_to_dir", "outputs_complete",
           "resample", "write_json", "SlamnavError"]
