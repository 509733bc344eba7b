"""`slamnav demo`: simulate, run the estimators, evaluate, report, record. The report's numbers
must be exactly metrics.json's; a failing estimator is reported with its error, without numbers."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from slamnav import pipeline
from slamnav.demo import DEMO_ESTIMATORS, STATUS_OK, run_demo
from slamnav.errors import EstimatorError
from slamnav.eval.table import TABLE_ROWS, fmt


def _report_table(md: str) -> tuple[list[str], dict[str, list[str]]]:
    lines = [ln for ln in md.splitlines() if ln.startswith("| metric |")]
    assert len(lines) == 1, "one comparison table"
    start = md.splitlines().index(lines[0])
    rows = md.splitlines()[start:]
    names = [c.strip() for c in rows[0].strip("|").split("|")][1:]
    table = {}
    for ln in rows[2:]:
        if not ln.startswith("|"):
            break
        cells = [c.strip() for c in ln.strip("|").split("|")]
        table[cells[0]] = cells[1:]
    return names, table


def _check_report_equals_metrics_json(summary) -> None:
    md = summary.report_path.read_text()
    names, table = _report_table(md)
    ok = [n for n, s in summary.status.items() if s == STATUS_OK]
    assert names == ok
    label_to_key = {label: key for key, label in TABLE_ROWS}
    checked = 0
    for label, cells in table.items():
        key = label_to_key[label]
        for name, cell in zip(names, cells):
            run_dir = summary.run_dirs[name]
            if key == "wall_s":
                want = json.loads((run_dir / "run.json").read_text())["wall_time_s"]
            else:
                stored = json.loads((run_dir / "metrics.json").read_text())
                want = stored.get(key)
            assert cell == fmt(want), (name, key, cell, want)
            checked += 1
    assert checked >= 10 * len(names)


def _check_mapping_stage(s) -> None:
    """The mapping flight: the map is scored against the simulator's landmark truth, the report
    shows exactly metrics.json's numbers, and the landmarks carry the attitude."""
    import open3d as o3d
    m = s.mapping
    assert m.status == {"batch": STATUS_OK, "batch_no_landmarks": STATUS_OK}
    with_lm, without = m.metrics["batch"], m.metrics["batch_no_landmarks"]
    assert with_lm["map_matched"] >= 100 and with_lm["map_rmse_m"] < 3.0
    assert "map_rmse_m" not in without
    # landmark factors make the heading observable on straight legs: far better yaw
    assert with_lm["yaw_rmse_deg"] < 0.5 * without["yaw_rmse_deg"]
    d = m.run_dirs["batch"]
    stored = json.loads((d / "metrics.json").read_text())
    md = s.report_path.read_text()
    assert f"| map RMSE [m] | {fmt(stored['map_rmse_m'])} | — |" in md
    pcd = o3d.io.read_point_cloud(str(d / "map.ply"))
    n_csv = len((d / "map.csv").read_text().splitlines()) - 1
    assert len(pcd.points) == n_csv >= with_lm["map_matched"]
    assert "1 file verified" in _rerun_verify(d / "run.rrd")


def _rerun_verify(path: Path) -> str:
    exe = str(Path(sys.executable).with_name("rerun"))
    p = subprocess.run([exe, "rrd", "verify", str(path)], capture_output=True, text=True,
                       timeout=120, stdin=subprocess.DEVNULL)
    return p.stdout + p.stderr


def test_quick_demo_with_a_failing_estimator(tmp_path, monkeypatch):
    real = pipeline.get_estimator

    class Broken:
        name = "ekf-rts"

        def run(self, log, config, progress):
            raise EstimatorError("unobservable yaw (test)")

    def fake(name):
        if name == "ekf-rts":
            return Broken()
        return real(name)

    monkeypatch.setattr(pipeline, "get_estimator", fake)
    s = run_demo(tmp_path / "demo", quick=True, estimators=("ekf", "ekf-rts", "batch"))
    assert s.status == {"ekf": STATUS_OK, "ekf-rts": "failed: unobservable yaw (test)",
                        "batch": STATUS_OK}
    md = s.report_path.read_text()
    assert "| ekf-rts | failed: unobservable yaw (test) |" in md
    _check_report_equals_metrics_json(s)
    assert "ekf-rts" not in s.run_dirs
    # the plots the report links exist
    for link in re.findall(r"\]\(([^)]+\.png)\)", md):
        p = s.report_path.parent / link
        assert p.is_file() and p.stat().st_size > 10_000, link
    assert "1 file verified" in _rerun_verify(s.recording_path)
    import rerun.chunk as rc
    summary = rc.RrdReader(s.recording_path).store().summary()
    for ent in ("/world/truth/path", "/world/ekf/path", "/world/batch/path",
                "/plots/errors/pos/north/ekf", "/map/batch"):
        assert f"\n{ent} rows=" in "\n" + summary, ent
    assert "/world/ekf-rts" not in summary
    _check_mapping_stage(s)
    # every run folder of the demo has its own run.rrd with that run in it
    for name in ("ekf", "batch"):
        rrd = s.run_dirs[name] / "run.rrd"
        assert "1 file verified" in _rerun_verify(rrd)
        own = rc.RrdReader(rrd).store().summary()
        assert f"\n/world/{name}/path rows=" in "\n" + own and "/world/truth/path" in own


@pytest.mark.slow
def test_full_demo(tmp_path):
    s = run_demo(tmp_path / "demo")
    assert tuple(s.status) == DEMO_ESTIMATORS  # "run every estimator" (docs/evaluation.md)
    assert set(s.status.values()) == {STATUS_OK}
    _check_mapping_stage(s)
    _check_report_equals_metrics_json(s)
    assert "1 file verified" in _rerun_verify(s.recording_path)
    # the paper_uav flight ends with a GNSS outage: the outage protocol is in the report
    md = s.report_path.read_text()
    assert "outage: RMS of max horiz. error" in md and "### GNSS outages" in md
    assert sum(s.wall_s.values()) < 300
