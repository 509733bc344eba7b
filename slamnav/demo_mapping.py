"""The mapping stage of ``slamnav demo``: navigation and mapping at once on a short survey flight.

``paper_uav`` (the paper's flight) has no landmarks, so the demo flies a second, short scenario,
``datasets/demo_mapping.toml`` (two survey legs over a field of ground landmarks, a camera and a
range-bearing sensor, a 25 s GNSS outage through the turn), and runs the factor-graph smoother on
it twice: with the landmark factors (navigation and map estimated together) and, as the baseline,
with ``graph.use_landmarks = false``. Outputs go to ``OUT/mapping/`` (``sim/``, ``runs/<label>/``
with ``map.csv``, ``map.ply`` and ``run.rrd``, ``eval/``); the report gets a section from
:func:`mapping_markdown`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import SlamnavError
from .progress import NULL_PROGRESS

log_ = logging.getLogger(__name__)

MAPPING_SCENARIO = "demo_mapping"
MAPPING_SEED = 0
MAPPING_ESTIMATOR = "batch"
#: run label -> use the landmark factors
MAPPING_RUNS = {"batch": True, "batch_no_landmarks": False}

#: (metrics key, label) rows of the mapping section
MAPPING_ROWS = (
    ("pos_h_rmse_m", "horizontal position RMSE [m]"),
    ("pos_v_rmse_m", "vertical position RMSE [m]"),
    ("outage_max_h_rms_m", "outage: RMS of max horiz. error [m]"),
    ("yaw_rmse_deg", "yaw RMSE [deg]"),
    ("map_rmse_m", "map RMSE [m]"),
    ("map_matched", "landmarks mapped (matched to truth)"),
)


@dataclass(frozen=True)
class MappingSummary:
    log_path: Path
    status: dict = field(default_factory=dict)   #: label -> "ok" | "failed: ..."
    run_dirs: dict = field(default_factory=dict)  #: label -> run folder
    metrics: dict = field(default_factory=dict)   #: label -> metrics (as in metrics.json)
    wall_s: dict = field(default_factory=dict)    #: step -> seconds
    plots: tuple[Path, ...] = ()
    n_landmarks: int = 0
    n_detections: int = 0


def run_mapping_stage(out_dir: Path, cfg, progress=NULL_PROGRESS) -> MappingSummary:
    """Simulate ``demo_mapping`` into ``out_dir/sim``, run the graph with and without landmarks,
    evaluate both against truth. A failing run is recorded in ``status``, not raised."""
    from .eval.compare import evaluate_run_dirs
    from .pipeline import run_log_to_dir
    from .sim import simulate_scenario
    out_dir = Path(out_dir)
    walls: dict[str, float] = {}
    t0 = time.perf_counter()
    log, log_path = simulate_scenario(MAPPING_SCENARIO, MAPPING_SEED, out_dir / "sim", progress)
    walls["mapping: simulate"] = time.perf_counter() - t0

    status, run_dirs = {}, {}
    for label, use_landmarks in MAPPING_RUNS.items():
        run_cfg = dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph,
                                                                     use_landmarks=use_landmarks))
        d = out_dir / "runs" / label
        t0 = time.perf_counter()
        try:
            s = run_log_to_dir(log, MAPPING_ESTIMATOR, d, run_cfg, log_path=log_path,
                               progress=progress, rerun_path=d / "run.rrd")
        except SlamnavError as e:
            status[label] = f"failed: {e}"
            log_.warning("mapping %s failed: %s", label, e)
            continue
        walls[f"mapping: {label}"] = time.perf_counter() - t0
        status[label], run_dirs[label] = "ok", s.out_dir

    metrics, plots = {}, ()
    if run_dirs:
        t0 = time.perf_counter()
        rep = evaluate_run_dirs(list(run_dirs.values()), out_dir / "eval", progress)
        walls["mapping: evaluate"] = time.perf_counter() - t0
        by_dir = {Path(r.run_dir).resolve(): r.metrics for r in rep.runs}
        metrics = {label: by_dir[Path(d).resolve()] for label, d in run_dirs.items()}
        plots = tuple(p for p in rep.plots if Path(p).stem in ("tracks", "outages"))
    n_det = sum(len(o) for o in log.landmarks)
    n_lm = 0 if log.landmarks_truth is None else len(log.landmarks_truth)
    return MappingSummary(log_path=log_path, status=status, run_dirs=run_dirs, metrics=metrics,
                          wall_s=walls, plots=plots, n_landmarks=n_lm, n_detections=n_det)


def mapping_markdown(m: MappingSummary, rel) -> str:
    """The report section; ``rel(path)`` makes a path relative to the report."""
    from .eval.table import fmt
    labels = list(m.status)
    lines = [
        "## Mapping flight (navigation and mapping at once)",
        "",
        f"Scenario `{MAPPING_SCENARIO}` (seed {MAPPING_SEED}): {m.n_detections} landmark detections "
        f"of {m.n_landmarks} ground landmarks, a 25 s GNSS outage through the turn. "
        f"`{MAPPING_ESTIMATOR}` with the landmark factors estimates the trajectory and the map "
        "together; `batch_no_landmarks` is the same graph without them.",
        "",
        "| quantity | " + " | ".join(labels) + " |",
        "|---|" + "---:|" * len(labels),
    ]
    for label in labels:
        if m.status[label] != "ok":
            lines.append(f"| status of {label} | {m.status[label]} |")
    for key, name in MAPPING_ROWS:
        cells = [fmt(m.metrics.get(lb, {}).get(key)) if lb in m.metrics else "—" for lb in labels]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    d = m.run_dirs.get("batch")
    if d is not None:
        lines += ["", f"Map: `{rel(Path(d) / 'map.csv')}`, `{rel(Path(d) / 'map.ply')}` (open3d "
                  f"point cloud); recording with the map and the observation rays: "
                  f"`{rel(Path(d) / 'run.rrd')}`."]
    for p in m.plots:
        title = "mapping flight: " + Path(p).stem.replace("_", " ")
        lines += ["", f"![{title}]({rel(p)})"]
    return "\n".join(lines)
