"""The demo's Markdown report: what was flown, which estimators ran (or failed), the
comparison table (numbers formatted by :func:`slamnav.eval.table.fmt` from the same metrics
that ``metrics.json`` holds), the plots, and how to open the recording."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

from ..io.atomic import write_text_atomic
from ..types import FlightLog


def rel_to(p: Path, base: Path) -> str:
    """``p`` relative to ``base`` with forward slashes (for links in a report in ``base``)."""
    try:
        return os.path.relpath(Path(p).resolve(), base.resolve()).replace(os.sep, "/")
    except ValueError:
        return str(p)


def write_report(path: Path, *, log: FlightLog, log_path: Path, status: Mapping[str, str],
                 table_markdown: str, plots: list[Path], recording: Path | None,
                 walls: Mapping[str, float], quick: bool, scenario: str, seed: int,
                 outage_markdown: str = "", extra_markdown: str = "") -> Path:
    """Write the demo report to ``path``; ``extra_markdown`` (e.g. the mapping flight's
    section) goes after the plots."""
    path = Path(path)
    base = path.parent
    g = log.gnss
    lines = [
        "# slamnav demo report",
        "",
        f"Scenario `{scenario}` (seed {seed}{', quick: shortened flight' if quick else ''}): "
        f"{log.duration_s:.1f} s of flight, {len(log.imu)} IMU samples at {log.imu.rate_hz:.0f} Hz, "
        f"{0 if g is None else len(g)} GNSS fixes, "
        f"{sum(len(o) for o in log.landmarks)} landmark detections"
        f"{'' if log.landmarks_truth is None else f' of {len(log.landmarks_truth)} landmarks'}.",
        f"Native log: `{rel_to(log_path, base)}`.",
        "",
        "## Estimators",
        "",
        "| estimator | status | run + output files, wall time [s] |",
        "|---|---|---:|",
    ]
    for name, st in status.items():
        w = walls.get(name)
        st = " ".join(str(st).split()).replace("|", "\\|")  # one table cell
        lines.append(f"| {name} | {st} | {'' if w is None else f'{w:.2f}'} |")
    lines += ["", "## Comparison against truth", ""]
    if table_markdown:
        lines += [
            "Errors are estimate − truth over the whole flight (truth interpolated to the estimate's "
            "epochs). NEES uses the full 9×9 covariance where the estimator provides one. The GNSS "
            "outage rows follow the KF-GINS protocol (maximum horizontal error inside each outage, "
            "and its RMS over outages). Per-run values are in `runs/<name>/metrics.json`.",
            "",
            table_markdown,
        ]
        if outage_markdown:
            lines += ["", "### GNSS outages", "", "Maximum and end-of-outage horizontal error of "
                      "each estimator in each outage.", "", outage_markdown]
    else:
        lines.append("No estimator produced a result in this build, so there is nothing to compare.")
    if plots:
        lines += ["", "## Plots", ""]
        for p in plots:
            title = Path(p).stem.replace("_", " ")
            lines += [f"### {title}", "", f"![{title}]({rel_to(p, base)})", ""]
    if extra_markdown:
        lines += ["", extra_markdown, ""]
    lines += ["", "## Recording", ""]
    if recording is not None:
        r = rel_to(recording, base)
        lines += [f"`{r}` holds the truth, every run, GNSS fixes and outages, landmarks, errors with "
                  f"±3σ and the diagnostics. Open it with `slamnav view {recording}` (on a headless "
                  "machine: `rerun --serve-web FILE`, or copy the file to a machine with a display)."]
    lines += ["", "## Timing", "", "| step | wall time [s] |", "|---|---:|"]
    for k, w in walls.items():
        lines.append(f"| {k} | {w:.2f} |")
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path
