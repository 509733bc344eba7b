"""Run an estimator on a flight log and write its output folder (docs/architecture.md).

``run_log_to_dir`` is the one place that turns a :class:`RunResult` into files: trajectory.csv,
``trajectory_<name>.csv`` per extra trajectory (iSAM2's ``smoothed``, ekf-rts's ``forward``),
map.csv/map.ply, metrics.json (when the log has truth), run.json (written last: its presence
means the folder is complete; its ``warnings`` list every condition that did not stop the run)
and optionally run.rrd. The folder's life cycle (checked before the work, staged in a temporary
sibling, swapped in at the end) is :mod:`slamnav.io.run_dir`.

run.json's ``timings_s`` splits the wall time of a run into phases: ``import`` (for the first
run of a process, from the process's start to the estimator's modules being loaded,
interpreter start-up included; for later runs of a long-lived worker, the estimator's own
imports), ``load`` (reading the log), ``estimate`` (the estimator) and ``write`` (every output
file but run.json itself). ``import`` and ``load`` are null when the caller passed a loaded log.
``peak_memory_mb_by_phase`` has the same keys: the process's peak resident memory (``ru_maxrss``)
at the end of each phase.
"""

from __future__ import annotations

import logging
import os
import platform
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from . import __version__
from .config import SlamnavConfig
from .configtools import to_dict
from .errors import OutputError, SlamnavError
from .estimator import RunResult, get_estimator
from .memory import release_freed_memory
from .eval.time_tags import residual_step_warning
from .io.logs import input_summary, load_log
from .io.run_files import RunDir, write_json
from .io.run_dir import (RUN_JSON, RunFolder, commit_run_folder, discard_run_folder,
                         extra_trajectory_file, open_run_folder, output_errors)
from .io.trajectory_csv import write_trajectory_csv
from .progress import NULL_PROGRESS, Progress
from .runwarnings import collect_warnings, merge_warnings
from .sensor_selection import check_sensor_names, without_sensors
from .types import FlightLog, Trajectory

log_ = logging.getLogger(__name__)
_RUNS_IN_PROCESS: list[str] = []  # run_path_to_dir calls so far (the first one pays the imports)


@dataclass(frozen=True, eq=False)
class RunSummary:
    result: RunResult
    out_dir: Path
    metrics: dict | None
    wall_s: float
    files: tuple[Path, ...]
    warnings: tuple[str, ...] = ()  #: run.json ``warnings``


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


def run_log_to_dir(log: FlightLog, estimator: str, out_dir: str | Path, config: SlamnavConfig, *,
                   log_path: str | Path | None = None, progress: Progress = NULL_PROGRESS,
                   rerun_path: str | Path | None = None, folder: RunFolder | None = None,
                   load_warnings: Sequence[str] = (), timings_s: dict | None = None,
                   ignore_sensors: Sequence[str] = (), peaks_mb: dict | None = None) -> RunSummary:
    """Run ``estimator`` on ``log`` (without its truth and the streams ``ignore_sensors``,
    :mod:`slamnav.sensor_selection`) and write the output folder.

    The folder is checked and staged first (:mod:`slamnav.io.run_dir`; ``folder`` when the caller
    already opened it) and swapped in only when the whole run is written: a failed or
    interrupted run leaves a previous finished run in ``out_dir`` untouched. ``load_warnings``
    are the warnings of loading the log, put first in run.json ``warnings``; ``timings_s`` may
    carry the ``import`` and ``load`` phases the caller measured, ``peaks_mb`` the peak resident
    memory at their ends."""
    if rerun_path is None and config.output.rerun:
        rerun_path = Path(out_dir) / "run.rrd"
    rf = folder if folder is not None else open_run_folder(out_dir, rerun_path)
    try:
        with collect_warnings() as logged:
            est = get_estimator(estimator)
            t_start, cpu_start = time.perf_counter(), time.process_time()
            seen = without_sensors(log, ignore_sensors).without_truth()
            result = est.run(seen, config, progress)
            release_freed_memory()  # the estimator's graphs and trees: before the outputs
            wall, cpu = time.perf_counter() - t_start, time.process_time() - cpu_start
            peak_estimate = _peak_rss_mb()
            _check_time_tags(log, result)
            t_write = time.perf_counter()
            with output_errors(rf.out):
                files, metrics, rec_error = _write_outputs(rf, log, estimator, result, config)
        timings = {"import": None, "load": None, **(timings_s or {}), "estimate": wall,
                   "write": time.perf_counter() - t_write}
        warnings = merge_warnings(load_warnings, logged, result.diagnostics.warnings,
                                  [str(rec_error)] if rec_error else [])
        run = _run_record(log, estimator, result, config, log_path, (wall, cpu, timings), files,
                          warnings)
        run["ignored_sensors"] = list(check_sensor_names(ignore_sensors))
        run["peak_memory_mb_by_phase"] = {"import": None, "load": None, **(peaks_mb or {}),
                                          "estimate": peak_estimate, "write": _peak_rss_mb()}
        with output_errors(rf.out):
            write_json(rf.staging / RUN_JSON, run)
        commit_run_folder(rf)
    except BaseException:
        discard_run_folder(rf)
        raise
    files = [rf.out / f for f in files] + [rf.out / RUN_JSON]
    log_.info("%s on %s: %.2f s wall, outputs in %s", estimator, log.meta.name, wall, rf.out)
    if rec_error is not None:
        raise OutputError(f"the run is complete in {rf.out}, but the recording was not written: "
                          f"{rec_error}")
    if rf.recording is not None:
        files.append(rf.recording)
    return RunSummary(result=result, out_dir=rf.out, metrics=metrics, wall_s=wall,
                      files=tuple(files), warnings=tuple(warnings))


def _check_time_tags(log: FlightLog, result: RunResult) -> None:
    """Warn (logged, so into run.json) when the fixes' apparent latency against the estimate
    steps (slamnav/eval/time_tags.py) -- unless the estimator already reported the tags or
    estimated the latency itself."""
    d = result.diagnostics
    if "gnss_latency_s" in d.values or any(w.startswith("GNSS time tags") for w in d.warnings):
        return
    if result.trajectory.partial or log.gnss is None:
        return
    w = residual_step_warning(result.trajectory, log.gnss, log.meta.lever_arm_b)
    if w:
        log_.warning("%s", w)


def _write_outputs(rf: RunFolder, log: FlightLog, estimator: str, result: RunResult,
                   config: SlamnavConfig) -> tuple[list[str], dict | None, Exception | None]:
    """Every file but run.json into the staging folder (names relative to it), the metrics, and
    the error of a recording outside the run folder that could not be written."""
    st = rf.staging
    tr = resample(result.trajectory, config.output.rate_hz)
    write_trajectory_csv(tr, st / "trajectory.csv", log.meta.time_ref_s)
    files = ["trajectory.csv"]
    for name, extra in sorted(result.extra_trajectories.items()):
        files.append(extra_trajectory_file(name))
        write_trajectory_csv(resample(extra, config.output.rate_hz), st / files[-1],
                             log.meta.time_ref_s)
    if result.landmark_map is not None and len(result.landmark_map):
        from .mapping.export import write_map_csv, write_map_ply
        write_map_csv(result.landmark_map, st / "map.csv")
        write_map_ply(result.landmark_map, st / "map.ply", result.trajectory.lla[0])
        files += ["map.csv", "map.ply"]
    metrics = None
    if log.truth is not None:
        from .eval.metrics import run_metrics
        metrics = run_metrics(log, result)
        write_json(st / "metrics.json", metrics)
        files.append("metrics.json")
    rec_error = None
    if rf.recording is not None:
        from .viz.recording import write_recording
        try:
            write_recording(rf.recording_target, log, {estimator: result})
        except (OSError, SlamnavError) as e:
            if not rf.recording_is_external:
                raise
            rec_error = e if isinstance(e, OutputError) else OutputError(
                f"cannot write: {getattr(e, 'strerror', None) or e}", path=rf.recording)
            log_.warning("%s", rec_error)
    return files, metrics, rec_error


def _run_record(log: FlightLog, estimator: str, result: RunResult, config: SlamnavConfig,
                log_path, times: tuple[float, float, dict], files: list[str],
                warnings: list[str]) -> dict:
    """The content of run.json; ``times`` = (wall s, CPU s, phase timings)."""
    d = result.diagnostics
    wall, cpu, timings = times
    n_rows = len(resample(result.trajectory, config.output.rate_hz))
    return {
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
        "inputs": input_summary(log),
        "imu_samples_per_wall_s": len(log.imu) / wall if wall > 0 else None,
        "realtime_factor": log.duration_s / wall if wall > 0 else None,
        "peak_memory_mb": _peak_rss_mb(),
        "trajectory_rows": n_rows,
        "output_note": result.output_note,
        "update_latency": _latency_stats(d.latencies_s),
        "counters": dict(d.counters),
        "values": dict(d.values),
        "events": [[t, s] for t, s in d.events[:1000]],
        "standstills": [list(iv) for iv in d.standstills],
        "warnings": warnings,
        "extra_trajectories": sorted(result.extra_trajectories),
        "extra_trajectory_files": {n: extra_trajectory_file(n)
                                   for n in sorted(result.extra_trajectories)},
        "files": files,
        "config": to_dict(config, keep_none=True),
        "host": {"python": platform.python_version(), "machine": platform.machine()},
    }


def outputs_complete(out_dir: str | Path) -> bool:
    """True when ``out_dir`` holds a finished run (run.json is written last)."""
    return RunDir(out_dir).is_complete()


def run_path_to_dir(log_path: str | Path, estimator: str, out_dir: str | Path,
                    config: SlamnavConfig, *, progress: Progress = NULL_PROGRESS,
                    rerun_path: str | Path | None = None,
                    ignore_sensors: Sequence[str] = ()) -> RunSummary:
    """``load_log`` + ``run_log_to_dir`` (what ``slamnav run`` and the batch workers do). The
    outputs are checked before the log is loaded."""
    if rerun_path is None and config.output.rerun:
        rerun_path = Path(out_dir) / "run.rrd"
    check_sensor_names(ignore_sensors)
    rf = open_run_folder(out_dir, rerun_path)
    try:
        t0 = time.perf_counter()
        get_estimator(estimator)  # the estimator's modules: the end of the import phase
        t_import = time.perf_counter() - t0
        peaks = {"import": _peak_rss_mb()}
        if not _RUNS_IN_PROCESS:
            t_import = process_age_s() or t_import
        _RUNS_IN_PROCESS.append(estimator)
        t0 = time.perf_counter()
        with collect_warnings() as load_warnings:
            lp = resolve_log_path(log_path)
            log = load_log(lp)
        release_freed_memory()  # the readers' text and parse buffers: before the estimator
        timings = {"import": t_import, "load": time.perf_counter() - t0}
        peaks["load"] = _peak_rss_mb()
    except BaseException:
        discard_run_folder(rf)
        raise
    return run_log_to_dir(log, estimator, out_dir, config, log_path=lp, progress=progress,
                          rerun_path=rerun_path, folder=rf, load_warnings=load_warnings,
                          timings_s=timings, ignore_sensors=ignore_sensors, peaks_mb=peaks)


__all__ = ["RunSummary", "load_log", "run_log_to_dir", "run_path_to_dir", "outputs_complete",
           "resample", "write_json", "SlamnavError"]
