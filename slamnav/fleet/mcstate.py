"""The state of one Monte-Carlo on the client (:func:`slamnav.fleet.run_montecarlo`): one row per
(run, estimator), settled as the tasks finish; each finished row folded into its estimator's
running sums while the other tasks still run (only the small consistency.npz is read, never a
CSV); the client's phase timings."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import SlamnavError
from .aggregate import McAccumulator
from .execute import Outcome
from .mctasks import FLIGHT_FILE, estimator_complete
from .runseries import SERIES_FILE, read_run_series
from .summary import STATUS_FAILED, STATUS_NOT_RUN, STATUS_OK, FlightRow, read_finished, write_summary_csv


def task_row(name: str, run_dir: Path, payload: dict) -> FlightRow:
    """The row of estimator ``name`` from a task's result ``payload``."""
    status = payload.get("status", STATUS_FAILED)
    return FlightRow(flight=run_dir.name, estimator=name, status=status,
                     reason=payload.get("reason", ""), wall_s=payload.get("wall_s"),
                     skipped=bool(payload.get("skipped", False)),
                     input=str(run_dir / FLIGHT_FILE), out_dir=str(run_dir / name),
                     metrics=payload.get("metrics", {}) if status == STATUS_OK else {})


def disk_row(run_dir: Path, name: str, *, skipped: bool) -> FlightRow:
    """The row of a complete estimator folder on disk."""
    wall, metrics = read_finished(run_dir / name)
    return FlightRow(flight=run_dir.name, estimator=name, status=STATUS_OK, wall_s=wall,
                     skipped=skipped, input=str(run_dir / FLIGHT_FILE),
                     out_dir=str(run_dir / name), metrics=metrics)


class McState:
    """Rows, running sums and timings of a Monte-Carlo over ``seeds`` x ``estimators``."""

    def __init__(self, seeds: list[int], estimators: list[str], out_dir: Path):
        self.seeds, self.estimators = seeds, estimators
        self.run_dirs = {s: out_dir / f"run_{s}" for s in seeds}
        self.seed_of = {d.name: s for s, d in self.run_dirs.items()}
        self.summary_path = out_dir / "summary.csv"
        self.rows: dict[tuple[int, str], FlightRow] = {}
        self.accs = {e: McAccumulator(e) for e in estimators}
        self.acc_errors: dict[str, str] = {}
        self.folded: set[tuple[int, str]] = set()
        self.client_phases: dict[str, float] = {}
        self.task_profiles: list[dict] = []

    def seeds_complete_on_disk(self) -> list[int]:
        """Seeds whose every estimator folder is complete; their rows are read from disk."""
        done = [s for s in self.seeds
                if all(estimator_complete(self.run_dirs[s] / e) for e in self.estimators)]
        for s in done:
            for e in self.estimators:
                self.rows[(s, e)] = disk_row(self.run_dirs[s], e, skipped=True)
        return done

    def ordered(self) -> list[FlightRow]:
        return [self.rows.get((s, e)) or FlightRow(
                    flight=self.run_dirs[s].name, estimator=e, status=STATUS_NOT_RUN,
                    reason="pending", input=str(self.run_dirs[s] / FLIGHT_FILE),
                    out_dir=str(self.run_dirs[s] / e))
                for s in self.seeds for e in self.estimators]

    def write_summary(self) -> list[FlightRow]:
        rows = self.ordered()
        write_summary_csv(rows, self.summary_path)
        return rows

    def clock(self, phase: str, t0: float) -> float:
        t1 = time.perf_counter()
        self.client_phases[phase] = self.client_phases.get(phase, 0.0) + (t1 - t0)
        return t1

    def fold(self, s: int, e: str) -> None:
        row = self.rows.get((s, e))
        if (row is None or row.status != STATUS_OK or (s, e) in self.folded
                or e in self.acc_errors):
            return
        self.folded.add((s, e))
        t0 = time.perf_counter()
        try:
            self.accs[e].add(read_run_series(Path(row.out_dir) / SERIES_FILE))
        except SlamnavError as err:
            self.acc_errors[e] = str(err)
        self.clock("aggregate", t0)

    def fold_all(self) -> None:
        for s, e in list(self.rows):
            self.fold(s, e)

    def settle(self, oc: Outcome) -> None:
        """Record a finished (or not run) task's rows, fold them, rewrite summary.csv."""
        s = self.seed_of[oc.name]
        rd = self.run_dirs[s]
        if oc.result is not None and "profile" in oc.result:
            self.task_profiles.append(oc.result["profile"])
        if oc.result is not None:
            for e in self.estimators:
                self.rows[(s, e)] = task_row(e, rd, oc.result["estimators"].get(
                    e, {"status": STATUS_FAILED, "reason": "no result"}))
        else:
            status = STATUS_NOT_RUN if oc.not_run else STATUS_FAILED
            reason = "interrupted (Ctrl-C) before it finished" if oc.not_run else oc.error
            for e in self.estimators:
                self.rows[(s, e)] = (disk_row(rd, e, skipped=False)
                                     if estimator_complete(rd / e)
                                     else task_row(e, rd, {"status": status, "reason": reason}))
        for e in self.estimators:
            self.fold(s, e)
        self.write_summary()
