"""``slamnav batch``: one estimator over many flights, one Dask task per flight.

Layout of ``out_dir``: ``<flight>/`` per input, exactly what ``slamnav run`` writes
(trajectory.csv, metrics.json, run.json ...), and ``summary.csv`` (see :mod:`.summary`),
rewritten atomically each time a flight settles so it is valid at any moment. A flight whose
folder is already complete (``run.json`` present, see
:func:`slamnav.pipeline.outputs_complete`) is not recomputed: its row is read back from disk.
The flight name is the input's folder name for ``.../NAME/flight.h5`` or a folder, else the
file's stem; repeated names get ``-2``, ``-3`` ... in input order.
"""

from __future__ import annotations

import logging
import re
import time
from dataclasses import dataclass
from pathlib import Path

from ..config import SlamnavConfig
from ..estimator import REGISTRY
from ..errors import UnknownEstimatorError
from ..progress import NULL_PROGRESS, Progress
from .cluster import dask_client
from .execute import DEFAULT_RETRIES, Job, Outcome, outcome_payload, run_jobs
from .summary import (RowCounts, STATUS_FAILED, STATUS_NOT_RUN, STATUS_OK, FlightRow, read_finished,
                      table_text, write_summary_csv)
from .tasks import run_flight

log_ = logging.getLogger(__name__)

SUMMARY_CSV = "summary.csv"


@dataclass(frozen=True)
class BatchReport(RowCounts):
    """The outcome of a batch: one row per input, in input order."""

    estimator: str
    out_dir: Path
    rows: tuple[FlightRow, ...]
    summary_path: Path
    interrupted: bool = False  #: Ctrl-C stopped it; unfinished flights are "not run"
    dashboard_link: str | None = None
    wall_s: float = 0.0

    @property
    def table_text(self) -> str:
        return table_text(self.rows, summary_path=self.summary_path)

    def row(self, flight: str) -> FlightRow:
        for r in self.rows:
            if r.flight == flight:
                return r
        raise KeyError(flight)


def check_estimator(name: str) -> None:
    """Fail once, in the client, for an unknown estimator (without importing it: the workers
    do that)."""
    if name not in REGISTRY:
        raise UnknownEstimatorError(
            f"unknown estimator {name!r}; choose one of: {', '.join(REGISTRY)}")


def _safe(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._+-]+", "_", name).strip("._")
    return s or "flight"


def flight_names(inputs: list[Path]) -> list[str]:
    """Output folder name per input (unique, filesystem-safe, stable in input order)."""
    names, seen = [], {}
    for p in inputs:
        p = Path(p)
        if p.name == "flight.h5" or p.suffix == "":
            base = p.parent.name if p.name == "flight.h5" else p.name
        else:
            base = p.stem
        base = _safe(base)
        k = seen.get(base, 0) + 1
        seen[base] = k
        names.append(base if k == 1 else f"{base}-{k}")
    return names


def _row_from_payload(name: str, estimator: str, inp: Path, out: Path, payload: dict) -> FlightRow:
    status = payload.get("status", STATUS_FAILED)
    return FlightRow(flight=name, estimator=estimator, status=status,
                     reason=payload.get("reason", ""), wall_s=payload.get("wall_s"),
                     input=str(inp), out_dir=str(out),
                     metrics=payload.get("metrics", {}) if status == STATUS_OK else {})


def run_batch(inputs: list[Path], estimator: str, out_dir: Path, config: SlamnavConfig, *,
              scheduler: str | None = None, workers: int | None = None,
              progress: Progress = NULL_PROGRESS, retries: int = DEFAULT_RETRIES) -> BatchReport:
    """Run ``estimator`` on every input (native log, folder with flight.h5, or manifest) on
    Dask and write ``out_dir/<flight>/`` plus ``out_dir/summary.csv``.

    ``scheduler``: ``tcp://host:port`` of a running Dask scheduler, or None for an embedded
    LocalCluster of ``workers`` processes (default: the number of cores). Every worker must see
    the inputs and ``out_dir`` under the same paths (shared filesystem). Failed flights do not
    stop the others; Ctrl-C returns a report with ``interrupted=True`` (finished flights kept,
    the rest "not run"); a re-run skips flights whose outputs are complete."""
    t_start = time.perf_counter()
    check_estimator(estimator)
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    given = [Path(p).expanduser().absolute() for p in inputs]
    names = flight_names(given)  # from the paths as given (a symlink keeps its own name)
    inputs = [p.resolve() for p in given]
    summary_path = out_dir / SUMMARY_CSV
    rows: dict[str, FlightRow] = {}
    jobs: list[Job] = []
    from ..pipeline import outputs_complete
    for name, inp in zip(names, inputs):
        fdir = out_dir / name
        if outputs_complete(fdir):
            wall, metrics = read_finished(fdir)
            rows[name] = FlightRow(flight=name, estimator=estimator, status=STATUS_OK,
                                   wall_s=wall, skipped=True, input=str(inp), out_dir=str(fdir),
                                   metrics=metrics)
            log_.info("%s: outputs complete in %s, skipped", name, fdir)
        else:
            jobs.append(Job(name, run_flight, (str(inp), estimator, str(fdir), config)))
    by_name = dict(zip(names, inputs))

    def ordered() -> list[FlightRow]:
        return [rows.get(n) or FlightRow(flight=n, estimator=estimator, status=STATUS_NOT_RUN,
                                         reason="pending", input=str(by_name[n]),
                                         out_dir=str(out_dir / n)) for n in names]

    def from_disk(name: str, *, skipped: bool) -> FlightRow:
        wall, metrics = read_finished(out_dir / name)
        return FlightRow(flight=name, estimator=estimator, status=STATUS_OK, wall_s=wall,
                         skipped=skipped, input=str(by_name[name]), out_dir=str(out_dir / name),
                         metrics=metrics)

    def settle(oc) -> None:
        if (oc.not_run or oc.error) and outputs_complete(out_dir / oc.name):
            # finished on its worker before the interrupt / the worker's death reached us
            rows[oc.name] = from_disk(oc.name, skipped=False)
        else:
            rows[oc.name] = _row_from_payload(oc.name, estimator, by_name[oc.name],
                                              out_dir / oc.name, outcome_payload(oc))
        write_summary_csv(ordered(), summary_path)

    write_summary_csv(ordered(), summary_path)
    link = None
    interrupted = False
    if jobs:
        try:
            with dask_client(scheduler, workers) as (client, link):
                outcomes, interrupted = run_jobs(
                    client, jobs, progress=progress, description=f"batch {estimator}",
                    retries=retries, dashboard_link=link, already_done=len(rows),
                    on_outcome=settle)
        except KeyboardInterrupt:  # while the cluster starts or stops
            outcomes, interrupted = {}, True
        for oc in outcomes.values():
            if oc.name not in rows:
                settle(oc)
        for job in jobs:  # interrupted before its task settled
            if job.name not in rows:
                settle(Outcome(job.name, not_run=True))
    else:
        with progress.task(f"batch {estimator}", total=len(rows), unit="flight") as bar:
            bar.advance(len(rows))
            bar.set_postfix(f"done {len(rows)} failed 0")
    final = ordered()
    write_summary_csv(final, summary_path)
    report = BatchReport(estimator=estimator, out_dir=out_dir, rows=tuple(final),
                         summary_path=summary_path, interrupted=interrupted, dashboard_link=link,
                         wall_s=time.perf_counter() - t_start)
    log_.info("batch %s: %d ok, %d failed, %d not run (%.1f s)", estimator, report.n_ok,
              report.n_failed, report.n_not_run, report.wall_s)
    return report
