#!/usr/bin/env python
"""Benchmark: the same Monte-Carlo (default: 20 runs of paper_uav with the EKF) on an embedded
Dask LocalCluster with 1 worker and with 2 workers; prints wall times, the speed-up, the cores
each pass obtained and where the time went.

    .venv/bin/python scripts/bench_montecarlo.py [--runs 20] [--scenario paper_uav]
        [--estimator ekf] [--duration S] [--out DIR] [--workers 1 2 2 1] [--no-warmup]
        [--profile]

Each pass writes into its own fresh folder (nothing is skipped), so every pass does the same
full work: simulate every seed, run the estimator, write all outputs, aggregate, plot, report.
The wall time includes starting and stopping the cluster, as a user sees it; the figure
without them (``tasks+post``) is printed too. ``--workers 1 2 2 1`` runs the passes in that
order (interleaved, so a change of the machine's load hits both) and reports the mean per
worker count. A warm-up pass (1 run of 20 s, not counted) first makes sure numba's caches
are compiled, so that no pass pays a one-off recompilation.

Cores obtained = CPU seconds of the client and the worker processes / wall: on a machine
shared with other jobs that, not the code, bounds the speed-up. The load average (1 min) is
printed before and after every pass. ``--profile`` adds per-phase medians over the tasks
(simulate, write_sim, estimate, outputs, series), the first task of each worker (imports,
numba cache loads), the client's phases (cluster start-up, aggregation, plots, report,
shut-down) and the workers' busy fraction.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from slamnav.config import default_config
from slamnav.fleet import run_montecarlo


def _cpu(who: int) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def _median(v: list[float]) -> float:
    return statistics.median(v) if v else float("nan")


def profile_lines(rep, wall: float, workers: int) -> list[str]:
    """Human-readable breakdown of ``rep.profile`` (see MonteCarloReport.profile)."""
    client = rep.profile.get("client", {})
    tasks = rep.profile.get("tasks", [])
    out = ["  client: " + ", ".join(f"{k} {v:.2f} s" for k, v in client.items())]
    if not tasks:
        return out
    later = [p for p in tasks if p["task_in_process"] > 1] or tasks
    first = [p for p in tasks if p["task_in_process"] == 1]
    names = list(dict.fromkeys(k for p in tasks for k in p["phases"]))
    out.append("  task phases, median over tasks after each worker's first (s): " + ", ".join(
        f"{k} {_median([p['phases'][k] for p in later if k in p['phases']]):.2f}"
        for k in names))
    task_wall = [p["t_end"] - p["t_start"] for p in later]
    task_cpu = [p["cpu_s"] for p in later]
    out.append(f"  task wall median {_median(task_wall):.2f} s, task CPU median "
               f"{_median(task_cpu):.2f} s (CPU/wall {_median(task_cpu) / _median(task_wall):.2f})")
    if first:
        extra = {k: _median([p["phases"].get(k, 0.0) for p in first])
                 - _median([p["phases"].get(k, 0.0) for p in later]) for k in names}
        out.append("  first task of each worker, extra over the median (s): " + ", ".join(
            f"{k} {v:+.2f}" for k, v in extra.items() if abs(v) >= 0.05))
    t_first = min(p["t_start"] for p in tasks)
    t_last = max(p["t_end"] for p in tasks)
    starts = {}
    for p in tasks:
        starts[p["pid"]] = min(starts.get(p["pid"], p["t_start"]), p["t_start"])
    busy = sum(p["t_end"] - p["t_start"] for p in tasks)
    span = t_last - t_first
    out.append(f"  {len(starts)} worker processes; task span {span:.1f} s, workers busy "
               f"{busy / max(1e-9, workers * span):.0%} of it; first task start lags "
               f"{', '.join(f'{s - t_first:.2f}' for s in sorted(starts.values()))} s; "
               f"worker process start to its first task "
               f"{', '.join(f'{starts[p] - pt:.2f}' for p, pt in _process_t0(tasks).items())} s")
    serial = wall - span
    out.append(f"  outside the task span (serial: start-up, collection, post-processing): "
               f"{serial:.1f} s = {serial / wall:.0%} of the wall time")
    return out


def _process_t0(tasks) -> dict[int, float]:
    return {p["pid"]: p["process_t0"] for p in tasks if p["task_in_process"] == 1}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--scenario", default="paper_uav")
    ap.add_argument("--estimator", action="append", default=None)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--out", type=Path, default=None,
                    help="keep results here (default: a temporary folder, removed at the end: "
                         "a 20-run pass writes ~1.5 GB)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--no-warmup", action="store_true")
    ap.add_argument("--profile", action="store_true", help="print where the time went")
    a = ap.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    estimators = a.estimator or ["ekf"]
    root = a.out or Path(tempfile.mkdtemp(prefix="bench_mc_"))
    if not a.no_warmup:
        t0 = time.perf_counter()
        run_montecarlo(a.scenario, 1, estimators, root / "warmup", default_config(), workers=1,
                       duration_s=20.0)
        shutil.rmtree(root / "warmup")
        print(f"warm-up (numba caches): {time.perf_counter() - t0:.1f} s", flush=True)
    stats: dict[int, list[tuple[float, float, float]]] = {}
    for i, w in enumerate(a.workers):
        d = root / f"pass{i}_workers_{w}"
        if d.exists():
            shutil.rmtree(d)
        load0 = os.getloadavg()[0]
        c0, s0 = _cpu(resource.RUSAGE_CHILDREN), _cpu(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        rep = run_montecarlo(a.scenario, a.runs, estimators, d, default_config(), workers=w,
                             duration_s=a.duration)
        dt = time.perf_counter() - t0
        cpu_w = _cpu(resource.RUSAGE_CHILDREN) - c0
        cpu_c = _cpu(resource.RUSAGE_SELF) - s0
        cl = rep.profile.get("client", {})
        # the shutdown overlaps the aggregation and plots: only the wait for it is excluded
        inner = dt - cl.get("cluster_start", 0.0) - cl.get("close_wait", 0.0)
        stats.setdefault(w, []).append((dt, inner, (cpu_w + cpu_c) / dt))
        run_walls = [r.wall_s for r in rep.rows if r.wall_s is not None]
        print(f"pass {i}, workers={w}: {dt:.1f} s wall for {a.runs} runs ({rep.n_ok} ok, "
              f"{rep.n_failed} failed), {inner:.1f} s without cluster start/stop; estimator "
              f"wall per run {sum(run_walls) / max(1, len(run_walls)):.2f} s; CPU workers "
              f"{cpu_w:.0f} s + client {cpu_c:.0f} s = {(cpu_w + cpu_c) / dt:.2f} cores; "
              f"load average {load0:.1f} -> {os.getloadavg()[0]:.1f}", flush=True)
        if a.profile:
            print("\n".join(profile_lines(rep, dt, w)), flush=True)
        if rep.n_failed:
            print(rep.table_text, flush=True)
    base_w = 1 if 1 in stats else min(stats)
    mean = {w: [sum(x[j] for x in v) / len(v) for j in range(3)] for w, v in stats.items()}
    for w in sorted(mean):
        runs = ", ".join(f"{x[0]:.1f}" for x in stats[w])
        print(f"workers={w}: mean wall {mean[w][0]:.1f} s ({runs}), {mean[w][1]:.1f} s without "
              f"cluster start/stop, {mean[w][2]:.2f} cores; speed-up vs {base_w} worker "
              f"{mean[base_w][0] / mean[w][0]:.2f}x ({mean[base_w][1] / mean[w][1]:.2f}x "
              f"without cluster start/stop)")
    if a.out is None:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
