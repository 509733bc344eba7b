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
from .aggregate import McAccumulator, McConsistency
from .batch import check_estimator
from .cluster import dask_client
from .execute import DEFAULT_RETRIES, Job, Outcome, run_jobs
from .mctasks import FLIGHT_FILE, estimator_complete, run_seed
from .runseries import MAX_RATE_HZ, SERIES_FILE, read_run_series
from .summary import (RowCounts, STATUS_FAILED, STATUS_NOT_RUN, STATUS_OK, FlightRow, counts, read_finished,
                      table_text, write_summary_csv)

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


def _row(seed: int, name: str, run_dir: Path, payload: dict) -> FlightRow:
    status = payload.get("status", STATUS_FAILED)
    return FlightRow(flight=run_dir.name, estimator=name, status=status,
                     reason=payload.get("reason", ""), wall_s=payload.get("wall_s"),
                     skipped=bool(payload.get("skipped", False)),
                     input=str(run_dir / FLIGHT_FILE), out_dir=str(run_dir / name),
                     metrics=payload.get("metrics", {}) if status == STATUS_OK else {})


def _disk_row(run_dir: Path, name: str, *, skipped: bool) -> FlightRow:
    wall, metrics = read_finished(run_dir / name)
    return FlightRow(flight=run_dir.name, estimator=name, status=STATUS_OK, wall_s=wall,
                     skipped=skipped, input=str(run_dir / FLIGHT_FILE),
                     out_dir=str(run_dir / name), metrics=metrics)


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
    from ..sim import load_scenario, scenario_path
    t_start = time.perf_counter()
    if runs < 1:
        raise ConfigError(f"--runs must be >= 1, got {runs}", key="runs")
    if not estimators:
        raise ConfigError("give at least one --estimator", key="estimator")
    estimators = list(dict.fromkeys(estimators))
    for e in estimators:
        check_estimator(e)
    sc_path = Path(scenario_path(scenario)).resolve()
    sc = load_scenario(sc_path)
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    params = {"scenario": sc.name, "scenario_file": str(sc_path),
              "scenario_sha256": hashlib.sha256(sc.toml_text.encode()).hexdigest(),
              "duration_s": duration_s, "seed0": seed0, "runs": runs, "estimators": estimators,
              "probability": probability, "max_rate_hz": max_rate_hz}
    _check_params(out_dir, params)
    seeds = list(range(seed0, seed0 + runs))
    run_dirs = {s: out_dir / f"run_{s}" for s in seeds}
    rows: dict[tuple[int, str], FlightRow] = {}
    jobs: list[Job] = []
    for s in seeds:
        rd = run_dirs[s]
        if all(estimator_complete(rd / e) for e in estimators):
            for e in estimators:
                rows[(s, e)] = _disk_row(rd, e, skipped=True)
        else:
            jobs.append(Job(rd.name, run_seed, (sc.toml_text, str(sc_path), s, duration_s,
                                                tuple(estimators), str(rd), config,
                                                max_rate_hz)))
    seed_of = {run_dirs[s].name: s for s in seeds}
    summary_path = out_dir / "summary.csv"

    def ordered() -> list[FlightRow]:
        return [rows.get((s, e)) or FlightRow(
                    flight=run_dirs[s].name, estimator=e, status=STATUS_NOT_RUN,
                    reason="pending", input=str(run_dirs[s] / FLIGHT_FILE),
                    out_dir=str(run_dirs[s] / e))
                for s in seeds for e in estimators]

    client_phases: dict[str, float] = {}
    task_profiles: list[dict] = []
    # each finished (run, estimator) is folded into its estimator's sums as it settles, while
    # the other tasks still run; only the small consistency.npz is read, never a CSV
    accs = {e: McAccumulator(e) for e in estimators}
    acc_errors: dict[str, str] = {}
    folded: set[tuple[int, str]] = set()

    def fold(s: int, e: str) -> None:
        row = rows.get((s, e))
        if row is None or row.status != STATUS_OK or (s, e) in folded or e in acc_errors:
            return
        folded.add((s, e))
        t0 = time.perf_counter()
        try:
            accs[e].add(read_run_series(Path(row.out_dir) / SERIES_FILE))
        except SlamnavError as err:
            acc_errors[e] = str(err)
        client_phases["aggregate"] = client_phases.get("aggregate", 0.0) + (
            time.perf_counter() - t0)

    def settle(oc: Outcome) -> None:
        s = seed_of[oc.name]
        rd = run_dirs[s]
        if oc.result is not None and "profile" in oc.result:
            task_profiles.append(oc.result["profile"])
        if oc.result is not None:
            for e in estimators:
                rows[(s, e)] = _row(s, e, rd, oc.result["estimators"].get(
                    e, {"status": STATUS_FAILED, "reason": "no result"}))
        else:
            status = STATUS_NOT_RUN if oc.not_run else STATUS_FAILED
            reason = "interrupted (Ctrl-C) before it finished" if oc.not_run else oc.error
            for e in estimators:
                rows[(s, e)] = (_disk_row(rd, e, skipped=False) if estimator_complete(rd / e)
                                else _row(s, e, rd, {"status": status, "reason": reason}))
        for e in estimators:
            fold(s, e)
        write_summary_csv(ordered(), summary_path)

    for s, e in list(rows):  # complete on disk before this call
        fold(s, e)
    write_summary_csv(ordered(), summary_path)
    link, interrupted = None, False
    n_pre = len({s for s, _ in rows})
    closing = None
    if jobs:
        t0 = time.perf_counter()
        client_phases["setup"] = t0 - t_start
        closer = None
        try:
            with ExitStack() as stack:
                client, link = stack.enter_context(dask_client(scheduler, workers))
                t1 = time.perf_counter()
                client_phases["cluster_start"] = t1 - t0
                outcomes, interrupted = run_jobs(
                    client, jobs, progress=progress, description=f"montecarlo {sc.name}",
                    retries=retries, dashboard_link=link, already_done=n_pre, on_outcome=settle)
                client_phases["tasks"] = time.perf_counter() - t1
                closer = stack.pop_all()
        except KeyboardInterrupt:
            outcomes, interrupted = {}, True
        if closer is not None:  # shut the cluster down while the client aggregates and plots
            closing = threading.Thread(target=_close, args=(closer, client_phases),
                                       name="slamnav-dask-close")
            closing.start()
    try:
        for oc in outcomes.values() if jobs else ():
            if oc.not_run:
                settle(oc)
        for job in jobs:  # interrupted before the task settled
            if any((seed_of[job.name], e) not in rows for e in estimators):
                settle(Outcome(job.name, not_run=True))
        final = ordered()
        write_summary_csv(final, summary_path)
        results: dict[str, McConsistency] = {}
        figures: dict[str, tuple[Path, ...]] = {}
        csvs: dict[str, Path] = {}

        def clock(phase: str, t0: float) -> float:
            t1 = time.perf_counter()
            client_phases[phase] = client_phases.get(phase, 0.0) + (t1 - t0)
            return t1

        t0 = time.perf_counter()
        from .plots import plot_consistency, plot_errors
        from .report import write_epoch_csv, write_report
        t0 = clock("imports", t0)
        for e in estimators:
            acc = accs[e]
            if acc.n == 0 and e not in acc_errors:
                continue
            try:
                if e in acc_errors:
                    raise SlamnavError(acc_errors[e])
                st = settle_s if settle_s is not None else SETTLE_FRACTION * acc.t_max
                mc = acc.result(probability=probability, settle_s=st)
            except SlamnavError as err:
                log_.warning("%s: cannot aggregate: %s", e, err)
                continue
            finally:
                t0 = clock("aggregate", t0)
            results[e] = mc
            figures[e] = (plot_consistency(mc, out_dir / f"consistency_{e}.png",
                                           f"{e} on {sc.name}: consistency over {mc.n_runs} runs"),
                          plot_errors(mc, out_dir / f"errors_{e}.png",
                                      f"{e} on {sc.name}: errors over {mc.n_runs} runs"))
            t0 = clock("plots", t0)
            csvs[e] = write_epoch_csv(mc, out_dir / f"epochs_{e}.csv")
            t0 = clock("report", t0)
        wall = time.perf_counter() - t_start
        report_path = write_report(
            out_dir / REPORT_FILE, scenario=sc.name, runs=runs, seeds=(seeds[0], seeds[-1]),
            duration_s=duration_s, estimators=estimators, results=results, figures=figures,
            epoch_csvs=csvs, rows=final, wall_s=wall, interrupted=interrupted,
            probability=probability,
            settle_s=next(iter(results.values())).settle_s if results else 0.0)
        write_json(out_dir / PARAMS_FILE, {"params": params, "wall_s": wall,
                                           "interrupted": interrupted,
                                           "results": {k: v.summary() for k, v in results.items()}})
        clock("report", t0)
        report = MonteCarloReport(
            scenario=sc.name, out_dir=out_dir, estimators=tuple(estimators), seeds=tuple(seeds),
            rows=tuple(final), consistency=results, figures=figures, epoch_csvs=csvs,
            summary_path=summary_path, report_path=report_path, interrupted=interrupted,
            dashboard_link=link, wall_s=wall,
            profile={"client": client_phases, "tasks": task_profiles})
        log_.info("montecarlo %s: %d ok, %d failed, %d not run (%.1f s)", sc.name, report.n_ok,
                  report.n_failed, report.n_not_run, wall)
        return report
    finally:
        if closing is not None:
            t0 = time.perf_counter()
            closing.join()
            client_phases["close_wait"] = time.perf_counter() - t0


def _close(closer: ExitStack, phases: dict[str, float]) -> None:
    """Close the Dask client and cluster (in a background thread); log, never raise."""
    t0 = time.perf_counter()
    try:
        closer.close()
    except Exception as e:  # noqa: BLE001 - the results are written; a noisy shutdown is not fatal
        log_.warning("closing the Dask cluster: %s", e)
    phases["cluster_close"] = time.perf_counter() - t0
