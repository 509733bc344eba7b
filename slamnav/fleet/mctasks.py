"""What a worker runs for one Monte-Carlo seed: simulate the flight (or reuse the one already
on disk), write ``run_<seed>/flight.h5`` and the truth files, then run every estimator on it,
each into ``run_<seed>/<estimator>/`` exactly as ``slamnav run`` writes it, plus its
``consistency.npz`` (:mod:`.runseries`). Returns a small dict per estimator; the series stay on
disk (shared filesystem) for the client to aggregate."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from ..config import SlamnavConfig
from ..errors import SlamnavError
from .runseries import SERIES_FILE, read_run_series, run_series, write_run_series
from .summary import STATUS_FAILED, STATUS_OK, read_finished, scalar_metrics
from .tasks import failure_reason

log_ = logging.getLogger(__name__)

FLIGHT_FILE = "flight.h5"


def estimator_complete(est_dir: Path) -> bool:
    """The estimator's run folder is complete and its consistency series is readable."""
    from ..pipeline import outputs_complete
    if not (outputs_complete(est_dir) and (est_dir / SERIES_FILE).is_file()):
        return False
    try:
        read_run_series(est_dir / SERIES_FILE)
    except SlamnavError:
        return False
    return True


def _flight(scenario_text: str, scenario_source: str, seed: int, duration_s, run_dir: Path,
            phases: dict[str, float]):
    """The simulated log of this seed: read back if a previous attempt wrote it, else made.
    Adds the seconds of ``simulate`` and ``write_sim`` (or ``read_sim``) to ``phases``."""
    from ..io.logs import load_log
    from ..sim import simulate, write_simulation
    from ..sim.scenario_io import loads_scenario
    flight = run_dir / FLIGHT_FILE
    t0 = time.perf_counter()
    if flight.is_file():
        try:
            log = load_log(flight)
            if log.meta.seed == seed and log.truth is not None:
                phases["read_sim"] = time.perf_counter() - t0
                return log, True
        except SlamnavError as e:
            log_.info("%s unreadable (%s): simulating again", flight, e)
    scenario = loads_scenario(scenario_text, source=scenario_source)
    t0 = time.perf_counter()
    log = simulate(scenario, seed=seed, duration_s=duration_s)
    t1 = time.perf_counter()
    write_simulation(log, run_dir)
    phases["simulate"] = t1 - t0
    phases["write_sim"] = time.perf_counter() - t1
    return log, False


_TASKS_IN_PROCESS = 0


def _process_start() -> float:
    """Wall clock (``time.time``) when this worker process was created."""
    import psutil  # a dependency of distributed
    return psutil.Process().create_time()


def run_seed(scenario_text: str, scenario_source: str, seed: int, duration_s: float | None,
             estimators: tuple[str, ...], run_dir: str, config: SlamnavConfig,
             max_rate_hz: float) -> dict:
    """Simulate seed ``seed`` and run ``estimators`` on it; see the module docstring.

    Returns ``{"sim": {"status", "reason", "wall_s", "reused"},
    "estimators": {name: {"status", "reason", "wall_s", "skipped", "metrics"}},
    "profile": {...}}`` (``profile``: :func:`_profile`, the seconds of every phase). A
    :class:`SlamnavError` fails only what it concerns (the simulation: every estimator; an
    estimator: its own row); anything else propagates (Dask retries the task; estimators
    already complete are then skipped)."""
    global _TASKS_IN_PROCESS
    _TASKS_IN_PROCESS += 1
    t_wall0, cpu0 = time.time(), time.process_time()
    phases: dict[str, float] = {}
    t_imp = time.perf_counter()
    from ..pipeline import run_log_to_dir
    phases["import"] = time.perf_counter() - t_imp
    rd = Path(run_dir)
    rd.mkdir(parents=True, exist_ok=True)
    out: dict = {"estimators": {}}
    t0 = time.perf_counter()
    try:
        log, reused = _flight(scenario_text, scenario_source, seed, duration_s, rd, phases)
    except SlamnavError as e:
        reason = f"simulation failed: {failure_reason(e)}"
        out["sim"] = {"status": STATUS_FAILED, "reason": reason, "wall_s": None, "reused": False}
        for name in estimators:
            out["estimators"][name] = {"status": STATUS_FAILED, "reason": reason,
                                       "wall_s": None, "skipped": False, "metrics": {}}
        out["status"] = STATUS_FAILED
        out["profile"] = _profile(phases, t_wall0, cpu0)
        return out
    out["sim"] = {"status": STATUS_OK, "reason": "", "wall_s": time.perf_counter() - t0,
                  "reused": reused}
    for name in estimators:
        est_dir = rd / name
        if estimator_complete(est_dir):
            wall, metrics = read_finished(est_dir)
            out["estimators"][name] = {"status": STATUS_OK, "reason": "", "wall_s": wall,
                                       "skipped": True, "metrics": metrics}
            continue
        try:
            t1 = time.perf_counter()
            summary = run_log_to_dir(log, name, est_dir, config, log_path=rd / FLIGHT_FILE)
            t2 = time.perf_counter()
            write_run_series(run_series(log.truth, summary.result, max_rate_hz=max_rate_hz),
                             est_dir / SERIES_FILE)
            phases[f"{name}:estimate"] = summary.wall_s
            # trajectory.csv, metrics.json (errors against truth), run.json ...
            phases[f"{name}:outputs"] = (t2 - t1) - summary.wall_s
            phases[f"{name}:series"] = time.perf_counter() - t2
        except SlamnavError as e:
            log_.warning("seed %d, %s failed: %s", seed, name, e)
            out["estimators"][name] = {"status": STATUS_FAILED, "reason": failure_reason(e),
                                       "wall_s": None, "skipped": False, "metrics": {}}
            continue
        out["estimators"][name] = {"status": STATUS_OK, "reason": "", "wall_s": summary.wall_s,
                                   "skipped": False,
                                   "metrics": scalar_metrics(summary.metrics)}
    ok = all(v["status"] == STATUS_OK for v in out["estimators"].values())
    out["status"] = STATUS_OK if ok else STATUS_FAILED
    out["profile"] = _profile(phases, t_wall0, cpu0)
    return out


def _profile(phases: dict[str, float], t_wall0: float, cpu0: float) -> dict:
    """Where the task's time went: ``phases`` (s), the task's wall-clock start/end
    (``time.time``, comparable across processes on one machine), the worker process's CPU
    seconds meanwhile (all its threads, Dask's own included), its pid, when that process
    started and how many tasks it has run (1 = this task paid the imports and the numba
    cache loads)."""
    import os
    return {"phases": dict(phases), "t_start": t_wall0, "t_end": time.time(),
            "cpu_s": time.process_time() - cpu0, "pid": os.getpid(),
            "process_t0": _process_start(), "task_in_process": _TASKS_IN_PROCESS}
