"""``slamnav demo``: simulate the default flight, run every estimator, evaluate, report.

Steps: simulate the ``paper_uav`` scenario (seed 0; ``quick`` cuts it to ``QUICK_DURATION_S``)
into ``OUT/sim/``; run every estimator (``ekf``, ``ekf-rts``, ``batch``, ``isam2``, ``fixed-lag``)
through the pipeline into ``OUT/runs/<name>/`` (each with its own ``run.rrd``, docs/evaluation.md); fly the short
``demo_mapping`` survey and smooth it with and without landmarks (``OUT/mapping/``,
:mod:`slamnav.demo_mapping`: ``paper_uav`` has no landmarks); evaluate the finished runs (``OUT/eval/``: table and plots); write
``OUT/report.md`` (table, plots, the status of every estimator) and ``OUT/demo.rrd`` (one rerun
recording with the truth and every run). An estimator that fails is listed with its error —
never with numbers — and the demo goes on.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import SlamnavError
from .progress import NULL_PROGRESS

log_ = logging.getLogger(__name__)

DEMO_SCENARIO = "paper_uav"
DEMO_ESTIMATORS = ("ekf", "ekf-rts", "batch", "isam2", "fixed-lag")
DEMO_SEED = 0
#: flight length of ``--quick`` (s)
QUICK_DURATION_S = 60.0

STATUS_OK = "ok"


@dataclass(frozen=True)
class DemoSummary:
    out_dir: Path
    log_path: Path
    report_path: Path
    recording_path: Path | None
    table_text: str
    plots: tuple[Path, ...] = ()
    run_dirs: dict = field(default_factory=dict)  #: estimator -> run folder (finished runs)
    status: dict = field(default_factory=dict)  #: estimator -> "ok" | "failed: ..."
    metrics: dict = field(default_factory=dict)  #: estimator -> metrics dict (as in metrics.json)
    wall_s: dict = field(default_factory=dict)  #: step -> seconds
    mapping: object = None  #: :class:`slamnav.demo_mapping.MappingSummary` (None if not run)


def simulate_demo_log(out_dir: Path, progress, *, quick: bool):
    """Simulate the demo scenario into ``out_dir``; returns (log, path of the native log)."""
    from .sim import simulate_scenario
    return simulate_scenario(DEMO_SCENARIO, DEMO_SEED, out_dir, progress,
                             duration_s=QUICK_DURATION_S if quick else None)


def run_demo(out_dir: Path, progress=NULL_PROGRESS, *, quick: bool = False,
             estimators: tuple[str, ...] = DEMO_ESTIMATORS, config=None,
             mapping_stage: bool = True) -> DemoSummary:
    """The whole demo (see the module doc). Returns where everything is."""
    from .config import default_config
    from .pipeline import run_log_to_dir
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = config if config is not None else default_config()
    walls: dict[str, float] = {}

    with progress.task("demo", total=len(estimators) + 4, unit="step") as step:
        t0 = time.perf_counter()
        log, log_path = simulate_demo_log(out_dir / "sim", progress, quick=quick)
        walls["simulate"] = time.perf_counter() - t0
        step.advance(1)

        status: dict[str, str] = {}
        results, run_dirs, metrics = {}, {}, {}
        for name in estimators:
            step.set_postfix(name)
            t0 = time.perf_counter()
            d = out_dir / "runs" / name
            try:
                s = run_log_to_dir(log, name, d, cfg, log_path=log_path, progress=progress,
                                   rerun_path=d / "run.rrd")
            except SlamnavError as e:
                status[name] = f"failed: {e}"
                log_.warning("%s failed: %s", name, e)
            else:
                walls[name] = time.perf_counter() - t0
                status[name] = STATUS_OK
                results[name], run_dirs[name] = s.result, s.out_dir
                metrics[name] = s.metrics or {}
            step.advance(1)

        table_text, table_md, outage_md, plots = "(no estimator produced a result)", "", "", []
        if run_dirs:
            from .eval.compare import evaluate_run_dirs
            t0 = time.perf_counter()
            rep = evaluate_run_dirs(list(run_dirs.values()), out_dir / "eval", progress,
                                    results=results)
            walls["evaluate"] = time.perf_counter() - t0
            table_text, table_md, plots = rep.table_text, rep.table_markdown, list(rep.plots)
            metrics = {r.estimator: r.metrics for r in rep.runs}
            from .eval.table import outage_markdown
            outage_md = outage_markdown(rep.metrics)
        step.advance(1)

        step.set_postfix("mapping")
        from .demo_mapping import mapping_markdown, run_mapping_stage
        mapping = run_mapping_stage(out_dir / "mapping", cfg, progress) if mapping_stage else None
        if mapping is not None:
            walls.update(mapping.wall_s)
        step.advance(1)

        t0 = time.perf_counter()
        from .viz.recording import write_recording
        rrd = write_recording(out_dir / "demo.rrd", log, results)
        walls["recording"] = time.perf_counter() - t0
        step.advance(1)

        from .eval.report import rel_to, write_report
        report = write_report(out_dir / "report.md", log=log, log_path=log_path, status=status,
                              table_markdown=table_md, plots=plots, recording=rrd, walls=walls,
                              quick=quick, scenario=DEMO_SCENARIO, seed=DEMO_SEED,
                              outage_markdown=outage_md,
                              extra_markdown="" if mapping is None else mapping_markdown(
                                  mapping, lambda p: rel_to(p, out_dir)))
    return DemoSummary(out_dir=out_dir, log_path=log_path, report_path=report, recording_path=rrd,
                       table_text=table_text, plots=tuple(plots), run_dirs=run_dirs,
                       status=status, metrics=metrics, wall_s=walls, mapping=mapping)
