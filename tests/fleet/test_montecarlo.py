"""A small Monte-Carlo on the embedded LocalCluster: every seed is simulated and estimated on
a worker, the aggregation and report land in DIR, and a re-run with more runs only computes
the new seed."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.errors import ConfigError
from slamnav.fleet import run_montecarlo
from slamnav.fleet.runseries import read_run_series
from slamnav.fleet.summary import read_summary_csv
from slamnav.geo import radii

ESTIMATOR = "ekf"
DURATION_S = 30.0


def _csv_columns(path, names):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {n: np.array([float(r[n]) for r in rows]) for n in names}


def test_montecarlo_end_to_end(tmp_path, dask_cluster):
    """First on the embedded LocalCluster (2 process workers), then one more seed on the real
    scheduler/worker processes."""
    out = tmp_path / "mc"
    out.mkdir()
    (out / "run_12").write_text("a file where seed 12's folder should go")
    rep = run_montecarlo("paper_uav", 3, [ESTIMATOR], out, default_config(), workers=2,
                         duration_s=DURATION_S, seed0=10)
    assert rep.n_failed == 1 and rep.n_ok == 2 and not rep.interrupted
    assert rep.seeds == (10, 11, 12)
    for s in (10, 11):
        rd = out / f"run_{s}"
        assert (rd / "flight.h5").is_file() and (rd / "truth.csv").is_file()
        assert (rd / ESTIMATOR / "run.json").is_file()
        assert (rd / ESTIMATOR / "consistency.npz").is_file()
    rows = read_summary_csv(out / "summary.csv")
    assert [(r["flight"], r["estimator"], r["status"]) for r in rows] == [
        ("run_10", ESTIMATOR, "ok"), ("run_11", ESTIMATOR, "ok"), ("run_12", ESTIMATOR, "failed")]
    assert rows[2]["reason"].startswith("FileExistsError")

    mc = rep.consistency[ESTIMATOR]
    assert mc.n_runs == 2 and mc.has_nees
    assert mc.t[0] >= 0 and mc.t[-1] <= DURATION_S + 1e-6
    assert np.isfinite(mc.nees_mean()) and mc.nees_mean() > 0
    # the worker's per-run errors agree with an independent recomputation from the CSV files
    # the run wrote (trajectory.csv vs truth.csv: north error from latitude)
    rs = read_run_series(out / "run_10" / ESTIMATOR / "consistency.npz")
    est = _csv_columns(out / "run_10" / ESTIMATOR / "trajectory.csv", ["t", "lat_deg", "h_m"])
    tru = _csv_columns(out / "run_10" / "truth.csv", ["t", "lat_deg", "h_m"])
    k = np.linspace(5, rs.t.size - 1, 10).astype(int)
    lat_e = np.interp(rs.t[k], est["t"], est["lat_deg"])
    lat_t = np.interp(rs.t[k], tru["t"], tru["lat_deg"])
    h_t = np.interp(rs.t[k], tru["t"], tru["h_m"])
    r_m, _ = radii(np.radians(lat_t))
    dn = np.radians(lat_e - lat_t) * (r_m + h_t)
    np.testing.assert_allclose(rs.err[k, 0], dn, atol=2e-3)
    dh = np.interp(rs.t[k], est["t"], est["h_m"]) - h_t
    np.testing.assert_allclose(rs.err[k, 2], -dh, atol=2e-3)
    # the averages are the averages of the finished runs' series
    ok = [read_run_series(out / f"run_{s}" / ESTIMATOR / "consistency.npz") for s in (10, 11)]
    np.testing.assert_allclose(mc.anees, np.mean([r.nees for r in ok], axis=0))

    # where the time went: each finished task's phases fit inside its own wall-clock span
    client = rep.profile["client"]
    assert {"cluster_start", "tasks", "aggregate", "plots", "cluster_close"} <= set(client)
    assert client["tasks"] < rep.wall_s
    tasks = rep.profile["tasks"]
    assert len(tasks) == 2  # run_12's task raised: no profile
    for p in tasks:
        ph = p["phases"]
        assert {"simulate", "write_sim", f"{ESTIMATOR}:estimate", f"{ESTIMATOR}:outputs",
                f"{ESTIMATOR}:series"} <= set(ph)
        assert min(ph.values()) >= 0 and sum(ph.values()) <= p["t_end"] - p["t_start"] + 0.01
        assert p["process_t0"] <= p["t_start"] and p["task_in_process"] >= 1

    for f in rep.figures[ESTIMATOR]:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = rep.report_path.read_text()
    assert "consistency_ekf.png" in md and "errors_ekf.png" in md and "| ekf | 2 |" in md
    assert "## Runs that did not finish" in md and "| run_12 | ekf | failed | FileExistsError" in md
    cols = rep.epoch_csvs[ESTIMATOR].read_text().splitlines()[0].split(",")
    assert cols[:4] == ["t", "anees", "anees_lo", "anees_hi"] and "rms_dp_n_m" in cols
    saved = json.loads((out / "montecarlo.json").read_text())
    assert saved["results"][ESTIMATOR]["runs"] == 2
    assert "3 run x estimator: 2 ok (0 already complete), 1 failed" in rep.table_text
    assert "run_12" in rep.table_text and "FileExistsError" in rep.table_text

    # unblocked, and one more seed: only run_12 and run_13 are computed
    (out / "run_12").unlink()
    stamp = (out / "run_10" / ESTIMATOR / "run.json").stat().st_mtime_ns
    rep2 = run_montecarlo("paper_uav", 4, [ESTIMATOR], out, default_config(),
                          scheduler=dask_cluster.address, duration_s=DURATION_S, seed0=10)
    assert rep2.n_ok == 4 and rep2.consistency[ESTIMATOR].n_runs == 4
    assert [r.skipped for r in rep2.rows] == [True, True, False, False]
    assert (out / "run_10" / ESTIMATOR / "run.json").stat().st_mtime_ns == stamp

    # another duration into the same folder would mix incomparable runs
    with pytest.raises(ConfigError, match="duration"):
        run_montecarlo("paper_uav", 4, [ESTIMATOR], out, default_config(), workers=1,
                       duration_s=DURATION_S + 5, seed0=10)
