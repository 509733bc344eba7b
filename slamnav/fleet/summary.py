"""One row per flight: the fleet's ``summary.csv`` and the table printed after a batch.

Columns, in this order: ``flight, estimator, status, reason, wall_s, skipped, input, out_dir``,
then one column per scalar metric found in any row (the headline metrics first,
then the others alphabetically). ``status`` is ``ok``, ``failed`` or ``not run`` (the batch was
interrupted before the flight finished); ``reason`` says why a flight failed or did not run;
``skipped`` is ``true`` for flights whose outputs were already complete and were not recomputed.
Empty cells mean "no value" (no truth, no covariance, failed flight ...).
"""

from __future__ import annotations

import csv
import contextlib
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Iterable, Mapping

from ..errors import SlamnavError
from ..io.atomic import write_text_atomic
from ..io.run_files import RunDir

STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_NOT_RUN = "not run"
STATUSES = (STATUS_OK, STATUS_FAILED, STATUS_NOT_RUN)

BASE_COLUMNS = ("flight", "estimator", "status", "reason", "wall_s", "skipped", "input", "out_dir")
#: metrics shown first (docs/evaluation.md "metrics.json keys") and in the printed table
HEADLINE_METRICS = ("pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "att_rmse_deg",
                    "yaw_rmse_deg", "nees_mean", "map_rmse_m")
TABLE_METRICS = ("pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "att_rmse_deg", "nees_mean")


@dataclass(frozen=True)
class FlightRow:
    """The outcome of one flight (one estimator on one log)."""

    flight: str
    estimator: str
    status: str
    reason: str = ""
    wall_s: float | None = None  #: the estimator's wall time on its worker, s
    skipped: bool = False
    input: str = ""
    out_dir: str = ""
    metrics: Mapping[str, float | int] = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")
        object.__setattr__(self, "metrics", MappingProxyType(dict(self.metrics)))


def scalar_metrics(metrics: Mapping | None) -> dict[str, float | int]:
    """The numeric scalars of a metrics dict (nested dicts flattened with ``/``); strings,
    lists and None are left out (they live in metrics.json)."""
    out: dict[str, float | int] = {}

    def walk(prefix: str, d: Mapping):
        for k, v in d.items():
            name = f"{prefix}{k}"
            if isinstance(v, Mapping):
                walk(name + "/", v)
            elif isinstance(v, bool):
                out[name] = int(v)
            elif isinstance(v, (int, float)):
                out[name] = v
            elif hasattr(v, "item") and getattr(v, "ndim", None) == 0:
                out[name] = v.item()
    walk("", metrics or {})
    return out


def read_finished(out_dir: Path) -> tuple[float | None, dict[str, float | int]]:
    """(wall time, scalar metrics) of a complete output folder (run.json, metrics.json)."""
    rd = RunDir(out_dir)
    wall = None
    metrics: dict | None = None
    with contextlib.suppress(OSError, SlamnavError):
        wall = rd.run().get("wall_time_s")
    with contextlib.suppress(OSError, SlamnavError):
        metrics = rd.metrics()
    return wall, scalar_metrics(metrics or {})


def metric_columns(rows: Iterable[FlightRow]) -> list[str]:
    names: set[str] = set()
    for r in rows:
        names.update(r.metrics)
    head = [m for m in HEADLINE_METRICS if m in names]
    return head + sorted(names - set(head))


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def summary_csv_text(rows: Iterable[FlightRow]) -> str:
    rows = list(rows)
    mcols = metric_columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(BASE_COLUMNS) + mcols)
    for r in rows:
        base = [r.flight, r.estimator, r.status, r.reason, r.wall_s, r.skipped, r.input, r.out_dir]
        w.writerow([_cell(v) for v in base] + [_cell(r.metrics.get(m)) for m in mcols])
    return buf.getvalue()


def write_summary_csv(rows: Iterable[FlightRow], path: Path) -> Path:
    """Write ``summary.csv`` atomically (a reader never sees a half-written table)."""
    write_text_atomic(path, summary_csv_text(rows))
    return path


def read_summary_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def counts(rows: Iterable[FlightRow]) -> dict[str, int]:
    rows = list(rows)
    return {"ok": sum(r.status == STATUS_OK for r in rows),
            "failed": sum(r.status == STATUS_FAILED for r in rows),
            "not run": sum(r.status == STATUS_NOT_RUN for r in rows),
            "skipped": sum(r.skipped for r in rows)}


class RowCounts:
    """Tallies of a report's ``rows`` (mixed into the batch and Monte-Carlo reports)."""

    rows: tuple[FlightRow, ...]

    @property
    def n_ok(self) -> int:
        return counts(self.rows)["ok"]

    @property
    def n_failed(self) -> int:
        return counts(self.rows)["failed"]

    @property
    def n_not_run(self) -> int:
        return counts(self.rows)["not run"]

    @property
    def n_skipped(self) -> int:
        return counts(self.rows)["skipped"]


def table_text(rows: Iterable[FlightRow], *, summary_path: Path | None = None,
               reason_width: int = 60) -> str:
    """A fixed-width text table of the rows plus a one-line tally."""
    rows = list(rows)
    present = [m for m in TABLE_METRICS if any(m in r.metrics for r in rows)]
    header = ["flight", "estimator", "status", "wall_s"] + present + ["reason"]
    body = []
    for r in rows:
        status = r.status + (" (skipped)" if r.skipped else "")
        reason = r.reason if len(r.reason) <= reason_width else r.reason[:reason_width - 3] + "..."
        body.append([r.flight, r.estimator, status, _fmt(r.wall_s)]
                    + [_fmt(r.metrics.get(m)) for m in present] + [reason])
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
              for i, h in enumerate(header)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(header, widths)).rstrip(),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(b, widths)).rstrip() for b in body]
    c = counts(rows)
    tally = (f"{len(rows)} flights: {c['ok']} ok ({c['skipped']} already complete), "
             f"{c['failed']} failed, {c['not run']} not run")
    if summary_path is not None:
        tally += f"; summary: {summary_path}"
    lines.append(tally)
    return "\n".join(lines) + "\n"
