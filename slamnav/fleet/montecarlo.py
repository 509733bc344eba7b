"""``slamnav montecarlo``: N seeds of a scenario, simulated and estimated on Dask workers,
averaged into NEES/NIS consistency against χ² bounds and per-epoch error statistics.

One Dask task per seed: the worker simulates the flight, writes ``DIR/run_<seed>/flight.h5``
(and truth.csv ...), runs every estimator into ``DIR/run_<seed>/<estimator>/`` (the ``slamnav
run`` layout plus ``consistency.npz``) and returns a few scalars and where its time went. As
each task finishes, the client reads that run's small series file and folds it into running
sums (:class:`.aggregate.McAccumulator`) while the other tasks still run; at the end it writes,
in ``DIR``:

- ``summary.csv``: one row per (run, estimator) (see :mod:`.summary`);
- ``consistency_<est>.png``, ``errors_<est>.png``, ``epochs_<est>.csv``;
- ``report.md``: the page that ties them together; ``montecarlo.json``: parameters + results.

A re-run into the same ``DIR`` skips (run, estimator) pairs whose outputs are complete, so
``--runs`` can be raised later; a different scenario or duration into the same ``DIR`` is
refused (the runs would not be comparable).
"""

from __future__ import annotations

import hashlib
import logging
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from ..config import SlamnavConfig
from ..errors import ConfigError, SlamnavError
from ..io.run_files import read_json, write_json
from ..progress import NULL_PROGRESS, Progress
from .aggregate import McConsistency
from .batch import check_estimator
from .cluster import dask_client
from .execute import DEFAULT_RETRIES, Job, Outcome, run_jobs
from .mcstate import McState
from .mctasks import run_seed
from .runseries import MAX_RATE_HZ
from .summary import RowCounts, STATUS_OK, FlightRow, counts, table_text

log_ = logging.getLogger(__name__)

PARAMS_FILE = "montecarlo.json"
REPORT_FILE = "report.md"
#: default settling time as a fraction of the evaluated span (when ``settle_s`` is None)
SETTLE_FRACTION = 0.1


@dataclass(frozen=True, eq=False)
class MonteCarloReport(RowCounts):
    scenario: str
    out_dir: Path
    estimators: tuple[str, ...]
    seeds: tuple[int, ...]
    rows: tuple[FlightRow, ...]  #: one per (run, estimator), seeds ascending
    consistency: Mapping[str, McConsistency] = field(default_factory=dict)
    figures: Mapping[str, tuple[Path, ...]] = field(default_factory=dict)
    epoch_csvs: Mapping[str, Path] = field(default_factory=dict)
    summary_path: Path | None = None
    report_path: Path | None = None
    interrupted: bool = False
    dashboard_link: str | None = None
    wall_s: float = 0.0
    #: where the time went: ``client`` (phase -> s, on the client: setup, cluster_start,
    #: tasks, aggregate (folding the runs in, overlapped with the tasks, and the final
    #: averages), plots, report; cluster_close runs in the background meanwhile, close_wait
    #: is what was left to wait for) and ``tasks`` (the ``profile`` dict of every task that
    #: ran, see :func:`slamnav.fleet.mctasks.run_seed`)
    profile: Mapping[str, object] = field(default_factory=dict)

    @property
    def table_text(self) -> str:
        lines = [f"Monte-Carlo {self.scenario}: {len(self.seeds)} runs, "
                 f"{', '.join(self.estimators)}"]
        hdr = ("estimator", "runs", "ANEES", "95% interval", "inside", "ANIS/dof", "NIS inside",
               "h RMS m", "vel RMS m/s", "att RMS deg")
        body = []
        for name, mc in self.consistency.items():
            s = mc.summary()

            def f(k, fmt="{:.3g}"):
                v = s.get(k)
                return "-" if v is None or v != v else fmt.format(v)
            body.append((name, str(mc.n_runs), f("anees_mean"),
                         f"[{mc.nees_bounds[0]:.2f}, {mc.nees_bounds[1]:.2f}]" if mc.has_nees
                         else "-", f("anees_frac_inside", "{:.0%}"), f("anis_norm_mean"),
                         f("anis_frac_inside", "{:.0%}"), f("pos_h_rms_m"), f("vel_rms_mps"),
                         f("att_rms_deg")))
        w = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
             for i, h in enumerate(hdr)]
        lines.append("  ".join(h.ljust(x) for h, x in zip(hdr, w)).rstrip())
        lines += ["  ".join(c.ljust(x) for c, x in zip(b, w)).rstrip() for b in body]
        bad = [r for r in self.rows if r.status != STATUS_OK]
        if bad:
            lines.append("")
            lines.append(table_text(bad).rstrip("\n").rsplit("\n", 1)[0])
        c = counts(self.rows)
        lines.append(f"{len(self.rows)} run x estimator: {c['ok']} ok ({c['skipped']} already "
                     f"complete), {c['failed']} failed, {c['not run']} not run"
                     + (" (interrupted)" if self.interrupted else ""))
        if self.report_path is not None:
            lines.append(f"report: {self.report_path}")
        return "\n".join(lines) + "\n"


def _check_params(out_dir: Path, params: dict) -> None:
    p = out_dir / PARAMS_FILE
    if not p.is_file():
        return
    try:
        old = read_json(p).get("params", {})
    except (OSError, SlamnavError):
        return
    for k in ("scenario_sha256", "duration_s"):
        if k in old and old[k] != params[k]:
            raise ConfigError(f"{out_dir} holds a Monte-Carlo with another {k.split('_sha')[0]} "
                              f"({old[k]!r} vs {params[k]!r}); choose another --out",
                              key=k.split("_sha")[0])


def run_montecarlo(scenario: str, runs: int, estimators: list[str], out_dir: Path,
                   config: SlamnavConfig, *, scheduler: str | None = None,
                   workers: int | None = None, seed0: int = 0, duration_s: float | None = None,
                   progress: Progress = NULL_PROGRESS, settle_s: float | None = None,
                   probability: float = 0.95, max_rate_hz: float = MAX_RATE_HZ,
                   retries: int = DEFAULT_RETRIES) -> MonteCarloReport:
    """Simulate seeds ``seed0 .. seed0+runs-1`` of ``scenario`` (a shipped name or a TOML
    path), run ``estimators`` on each, aggregate; see the module docstring.

    ``settle_s``: epochs before it are left out of the fractions/means (default: the first
    10 % of the flight). ``scheduler``/``workers`` as in :func:`slamnav.fleet.run_batch`."""
    t_start = time.perf_counter()
    estimators = _checked_estimators(runs, estimators)
    sc, sc_path, out_dir = _scenario_and_folder(scenario, out_dir)
    params = {"scenario": sc.name, "scenario_file": str(sc_path),
              "scenario_sha256": hashlib.sha256(sc.toml_text.encode()).hexdigest(),
              "duration_s": duration_s, "seed0": seed0, "runs": runs, "estimators": estimators,
              "probability": probability, "max_rate_hz": max_rate_hz}
    _check_params(out_dir, params)
    st = McState(list(range(seed0, seed0 + runs)), estimators, out_dir)
    done = set(st.seeds_complete_on_disk())
    jobs = [Job(st.run_dirs[s].name, run_seed,
                (sc.toml_text, str(sc_path), s, duration_s, tuple(estimators),
                 str(st.run_dirs[s]), config, max_rate_hz))
            for s in st.seeds if s not in done]
    st.fold_all()
    st.write_summary()
    outcomes, interrupted, link, closing = {}, False, None, None
    if jobs:
        st.client_phases["setup"] = time.perf_counter() - t_start
        outcomes, interrupted, link, closing = _run_tasks(
            st, jobs, scheduler, workers, progress, f"montecarlo {sc.name}", retries, len(done))
    try:
        _settle_the_rest(st, jobs, outcomes)
        final = st.write_summary()
        results, figures, csvs = _aggregate_and_plot(st, sc.name, out_dir, settle_s, probability)
        wall = time.perf_counter() - t_start
        t0 = time.perf_counter()
        from .report import write_report
        report_path = write_report(
            out_dir / REPORT_FILE, scenario=sc.name, runs=runs, seeds=(st.seeds[0], st.seeds[-1]),
            duration_s=duration_s, estimators=estimators, results=results, figures=figures,
            epoch_csvs=csvs, rows=final, wall_s=wall, interrupted=interrupted,
            probability=probability,
            settle_s=next(iter(results.values())).settle_s if results else 0.0)
        write_json(out_dir / PARAMS_FILE, {"params": params, "wall_s": wall,
                                           "interrupted": interrupted,
                                           "results": {k: v.summary() for k, v in results.items()}})
        st.clock("report", t0)
        report = MonteCarloReport(
            scenario=sc.name, out_dir=out_dir, estimators=tuple(estimators),
            seeds=tuple(st.seeds), rows=tuple(final), consistency=results, figures=figures,
            epoch_csvs=csvs, summary_path=st.summary_path, report_path=report_path,
            interrupted=interrupted, dashboard_link=link, wall_s=wall,
            profile={"client": st.client_phases, "tasks": st.task_profiles})
        log_.info("montecarlo %s: %d ok, %d failed, %d not run (%.1f s)", sc.name, report.n_ok,
                  report.n_failed, report.n_not_run, wall)
        return report
    finally:
        if closing is not None:
            t0 = time.perf_counter()
            closing.join()
            st.client_phases["close_wait"] = time.perf_counter() - t0


def _checked_estimators(runs: int, estimators: list[str]) -> list[str]:
    if runs < 1:
        raise ConfigError(f"--runs must be >= 1, got {runs}", key="runs")
    if not estimators:
        raise ConfigError("give at least one --estimator", key="estimator")
    estimators = list(dict.fromkeys(estimators))
    for e in estimators:
        check_estimator(e)
    return estimators


def _scenario_and_folder(scenario: str, out_dir: Path):
    from ..sim import load_scenario, scenario_path
    sc_path = Path(scenario_path(scenario)).resolve()
    sc = load_scenario(sc_path)
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    return sc, sc_path, out_dir


def _run_tasks(st: McState, jobs: list[Job], scheduler, workers, progress: Progress,
               description: str, retries: int, n_pre: int):
    """Run the jobs on the cluster, settling each as it finishes. Returns (outcomes,
    interrupted, dashboard link, the thread closing the cluster meanwhile or None)."""
    t0 = time.perf_counter()
    closer, link, closing = None, None, None
    try:
        with ExitStack() as stack:
            client, link = stack.enter_context(dask_client(scheduler, workers))
            t1 = time.perf_counter()
            st.client_phases["cluster_start"] = t1 - t0
            outcomes, interrupted = run_jobs(
                client, jobs, progress=progress, description=description, retries=retries,
                dashboard_link=link, already_done=n_pre, on_outcome=st.settle)
            st.client_phases["tasks"] = time.perf_counter() - t1
            closer = stack.pop_all()
    except KeyboardInterrupt:
        outcomes, interrupted = {}, True
    if closer is not None:  # shut the cluster down while the client aggregates and plots
        closing = threading.Thread(target=_close, args=(closer, st.client_phases),
                                   name="slamnav-dask-close")
        closing.start()
    return outcomes, interrupted, link, closing


def _settle_the_rest(st: McState, jobs: list[Job], outcomes: dict) -> None:
    for oc in outcomes.values():
        if oc.not_run:
            st.settle(oc)
    for job in jobs:  # interrupted before the task settled
        if any((st.seed_of[job.name], e) not in st.rows for e in st.estimators):
            st.settle(Outcome(job.name, not_run=True))


def _aggregate_and_plot(st: McState, scenario: str, out_dir: Path, settle_s, probability):
    """Per estimator: the consistency over the runs, its two figures and its epoch CSV."""
    results: dict[str, McConsistency] = {}
    figures: dict[str, tuple[Path, ...]] = {}
    csvs: dict[str, Path] = {}
    t0 = time.perf_counter()
    from .plots import plot_consistency, plot_errors
    from .report import write_epoch_csv
    t0 = st.clock("imports", t0)
    for e in st.estimators:
        acc = st.accs[e]
        if acc.n == 0 and e not in st.acc_errors:
            continue
        try:
            if e in st.acc_errors:
                raise SlamnavError(st.acc_errors[e])
            mc = acc.result(probability=probability, settle_s=settle_s if settle_s is not None
                            else SETTLE_FRACTION * acc.t_max)
        except SlamnavError as err:
            log_.warning("%s: cannot aggregate: %s", e, err)
            continue
        finally:
            t0 = st.clock("aggregate", t0)
        results[e] = mc
        figures[e] = (plot_consistency(mc, out_dir / f"consistency_{e}.png",
                                       f"{e} on {scenario}: consistency over {mc.n_runs} runs"),
                      plot_errors(mc, out_dir / f"errors_{e}.png",
                                  f"{e} on {scenario}: errors over {mc.n_runs} runs"))
        t0 = st.clock("plots", t0)
        csvs[e] = write_epoch_csv(mc, out_dir / f"epochs_{e}.csv")
        t0 = st.clock("report", t0)
    return results, figures, csvs


def _close(closer: ExitStack, phases: dict[str, float]) -> None:
    """Close the Dask client and cluster (in a background thread); log, never raise."""
    t0 = time.perf_counter()
    try:
        closer.close()
    except Exception as e:  # noqa: BLE001 - the results are written; a noisy shutdown is not fatal
        log_.warning("closing the Dask cluster: %s", e)
    phases["cluster_close"] = time.perf_counter() - t0
