"""``slamnav eval DIR...``: compare finished runs against the truth of their log, and against the
autopilot's onboard estimate where the log has one (:mod:`.onboard`: ``vs_onboard/...`` keys,
``vs_onboard_<run>.png`` plots of slamnav minus onboard, and, with a truth, the onboard estimate
scored as one more column of the table). A log with an onboard estimate but no truth is
evaluated against the onboard estimate only.

Each run folder holds ``trajectory.csv``, ``run.json`` (with ``log``: the native log or manifest
used, ``estimator``, ``time_ref_s``) and maybe ``map.csv`` and ``metrics.json``. The truth is read
from the log. Metrics are recomputed from the files with :func:`run_metrics`; where the folder
has a ``metrics.json`` (written by the pipeline from the in-memory result, with the full 9x9
covariance that ``trajectory.csv`` cannot carry), its values are taken for the keys it has, so
``nees_mean`` is the full-covariance NEES and the table equals metrics.json.

Writes into ``out_dir`` (default: ``<first run folder's parent>/eval``): ``comparison.txt``,
``comparison.md``, ``metrics_all.json`` and the PNG plots of :mod:`.plots`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import LogFormatError, SlamnavError
from ..geo import lla_to_enu
from ..io.atomic import write_text_atomic
from ..io.run_files import RunDir, write_json
from ..io.trajectory_csv import read_trajectory_csv
from ..progress import NULL_PROGRESS
from ..types import FlightLog, LandmarkMap, Trajectory
from .consistency import NeesSeries, nees_diag_series, nees_series
from .errors import NavErrors, nav_errors
from .metrics import run_metrics
from .onboard import ONBOARD_LABEL, onboard_truth_metrics, vs_onboard, vs_onboard_metrics
from .outage import OutageResult, find_outages, outage_errors
from .table import markdown_table, text_table

log_ = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class RunEval:
    """One evaluated run."""

    label: str
    run_dir: Path
    estimator: str
    metrics: dict
    errors: NavErrors | None  #: against the truth (None: the log has none, only an onboard)
    trajectory: Trajectory
    landmark_map: LandmarkMap | None = None
    nees: NeesSeries | None = None
    outages: list[OutageResult] = field(default_factory=list)
    onboard_errors: NavErrors | None = None  #: the run minus the autopilot's onboard estimate


@dataclass(frozen=True, eq=False)
class EvalReport:
    runs: list[RunEval]
    table_text: str
    table_markdown: str
    plots: list[Path]
    out_dir: Path | None
    log: FlightLog | None = None
    #: the onboard estimate scored against the truth (a column of the table), where both exist
    onboard_metrics: dict | None = None

    @property
    def metrics(self) -> dict[str, dict]:
        out = {r.label: r.metrics for r in self.runs}
        if self.onboard_metrics is not None:
            out[ONBOARD_LABEL] = self.onboard_metrics
        return out


def _load_log(path: Path) -> FlightLog:
    if path.suffix.lower() == ".toml":
        from ..io.logs import load_log
        return load_log(path)
    from ..io.native import read_flightlog
    if not path.exists():
        raise LogFormatError("log named in run.json not found", path=path)
    return read_flightlog(path)


def evaluate_run_dirs(run_dirs: list[Path], out_dir: Path | None = None,
                      progress=NULL_PROGRESS, *, make_plots: bool = True,
                      results: Mapping | None = None) -> EvalReport:
    """Evaluate run folders against the truth of their logs; table + plots (see module doc).

    ``results`` (estimator name -> RunResult, optional) supplies the in-memory results of the
    same runs (the demo has them): their trajectories and maps are used instead of re-reading
    the files (the same numbers, at full precision), and their full covariances give the NEES
    plot (the files carry per-axis sigmas only)."""
    if not run_dirs:
        raise SlamnavError("no run folders given")
    logs: dict[Path, FlightLog] = {}
    runs: list[RunEval] = []
    labels: set[str] = set()
    with progress.task("evaluate", total=len(run_dirs), unit="run") as task:
        for d in map(Path, run_dirs):
            if not d.is_dir():
                raise SlamnavError(f"{d}: not a folder")
            rd = RunDir(d)
            run, lp = rd.run(), rd.log_path()
            if lp not in logs:
                logs[lp] = _load_log(lp)
            log = logs[lp]
            if log.truth is None and log.onboard is None:
                raise SlamnavError(f"{d}: its log {lp} has no truth (and no onboard "
                                   "estimate); only simulated logs, manifests with a [truth] "
                                   "section, or autopilot logs with an onboard estimate can be "
                                   "evaluated")
            res = (results or {}).get(str(run.get("estimator")))
            runs.append(_evaluate_one(d, run, log, labels, res))
            task.advance(1)
    table = {r.label: r.metrics for r in runs}
    ob = onboard_truth_metrics(logs[next(iter(logs))]) if len(logs) == 1 else None
    if ob is not None:
        table[ONBOARD_LABEL] = ob
    if out_dir is None:
        out_dir = Path(run_dirs[0]).resolve().parent / "eval"
    out_dir = Path(out_dir)
    plots: list[Path] = []
    main_log = logs[next(iter(logs))]
    if make_plots:
        plots = make_eval_plots(runs, main_log, out_dir)
    txt, md = text_table(table), markdown_table(table)
    write_text_atomic(out_dir / "comparison.txt", txt + "\n")
    write_text_atomic(out_dir / "comparison.md", md + "\n")
    write_json(out_dir / "metrics_all.json", table)
    return EvalReport(runs=runs, table_text=txt, table_markdown=md, plots=plots, out_dir=out_dir,
                      log=main_log, onboard_metrics=ob)


def _evaluate_one(d: Path, run: dict, log: FlightLog, labels: set[str], res=None) -> RunEval:
    from ..estimator import RunResult
    name = str(run.get("estimator") or d.name)
    t_ref = float(run.get("time_ref_s", log.meta.time_ref_s))
    if not (d / "trajectory.csv").is_file():
        raise SlamnavError(f"{d}: not a finished run folder (no trajectory.csv)")
    lm = None
    if res is not None:
        tr, lm = res.trajectory, res.landmark_map
    else:
        tr = read_trajectory_csv(d / "trajectory.csv", t_ref, label=name)
    rd = RunDir(d)
    if res is None and rd.map_csv_path.exists():
        from ..mapping.export import read_map_csv
        lm = read_map_csv(rd.map_csv_path)
    ob = None if log.onboard is None else vs_onboard(tr, log.onboard)
    metrics = vs_onboard_metrics(ob, height=log.meta.extra.get("onboard_height") != "unknown")
    if log.truth is None:
        metrics = {"estimator": name, **metrics}
    else:
        metrics = {**run_metrics(log, RunResult(estimator=name, trajectory=tr, landmark_map=lm)),
                   **metrics}
    stored = rd.metrics()
    if stored is not None:
        metrics.update({k: (float("nan") if v is None else v) for k, v in stored.items()})
    if "wall_time_s" in run and run["wall_time_s"] is not None:
        metrics["wall_s"] = float(run["wall_time_s"])
    label = name if name not in labels else f"{name} ({d.name})"
    labels.add(label)
    if log.truth is None:
        return RunEval(label=label, run_dir=d, estimator=name, metrics=metrics, errors=None,
                       trajectory=tr, landmark_map=lm, onboard_errors=ob)
    err = nav_errors(tr, log.truth)
    gnss_t = None if log.gnss is None else log.gnss.t
    outs = outage_errors(err, find_outages(gnss_t, log.t_span))
    ns = nees_series(err, tr.cov_t, tr.nav_cov) if tr.nav_cov is not None else None
    if ns is None:
        diag = nees_diag_series(err)
        if diag is not None:  # trajectory.csv has per-axis sigmas only
            pos = np.sum((err.dp_n / err.pos_sigma_n) ** 2, axis=1)
            ns = NeesSeries(t=err.t, nees=diag, nees_pos=pos, source="per-axis sigmas")
    return RunEval(label=label, run_dir=d, estimator=name, metrics=metrics, errors=err,
                   trajectory=tr, landmark_map=lm, nees=ns, outages=outs, onboard_errors=ob)


def _safe(label: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in label)


def onboard_plots(runs: list[RunEval], outages, out_dir: Path) -> list[Path]:
    """Per run, slamnav minus the onboard estimate over time (position, velocity, attitude)."""
    from . import plots as P
    return [P.plot_error_panels(r.label, r.onboard_errors, outages,
                                out_dir / f"vs_onboard_{_safe(r.label)}.png",
                                versus="the autopilot's onboard estimate")
            for r in runs if r.onboard_errors is not None]


def make_eval_plots(runs: list[RunEval], log: FlightLog, out_dir: Path,
                    nees: dict[str, NeesSeries] | None = None) -> list[Path]:
    """All plots of an evaluation; ``nees`` may supply full-covariance NEES series per label
    (the files cannot carry them)."""
    from . import plots as P
    out_dir = Path(out_dir)
    gnss_t = None if log.gnss is None else log.gnss.t
    outages = find_outages(gnss_t, log.t_span)
    paths = onboard_plots(runs, outages, out_dir)
    if log.truth is None:
        return paths
    for r in runs:
        paths.append(P.plot_error_panels(r.label, r.errors, outages,
                                         out_dir / f"errors_{_safe(r.label)}.png"))
    paths.append(P.plot_fig1({r.label: r.errors for r in runs}, outages, out_dir / "fig1_lat_vel.png"))
    ns = dict(nees or {})
    for r in runs:
        if r.nees is not None and r.label not in ns:
            ns[r.label] = r.nees
    if ns:
        paths.append(P.plot_nees(ns, out_dir / "nees.png"))
    if any(r.outages for r in runs):
        paths.append(P.plot_outages({r.label: r.outages for r in runs}, out_dir / "outages.png"))
    with_bias = {r.label: r.trajectory for r in runs
                 if r.trajectory.gyro_bias is not None or r.trajectory.accel_bias is not None}
    if with_bias:
        paths.append(P.plot_biases(with_bias, log.imu_errors_truth, out_dir / "biases.png"))
    o = log.truth.lla[0]
    truth_en = lla_to_enu(log.truth.lla, o)
    tracks = {r.label: lla_to_enu(r.trajectory.lla, o) for r in runs}
    if log.onboard is not None:
        tracks[ONBOARD_LABEL] = lla_to_enu(log.onboard.lla, o)
    lm_true = None if log.landmarks_truth is None else lla_to_enu(log.landmarks_truth.lla, o)
    lm_est = {r.label: lla_to_enu(r.landmark_map.lla, o) for r in runs
              if r.landmark_map is not None and len(r.landmark_map)}
    segs = [truth_en[(log.truth.t >= a) & (log.truth.t <= b)] for a, b in outages]
    paths.append(P.plot_tracks(truth_en, tracks, out_dir / "tracks.png",
                               landmarks_true_en=lm_true, landmarks_est_en=lm_est,
                               outage_segments_en=[x for x in segs if len(x) > 1]))
    return paths
