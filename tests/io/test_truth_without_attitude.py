"""A truth without attitude (the usual RTK-only reference of a real log): the walk log's manifest
with a ``[truth]`` section whose file has ``nan`` roll/pitch/yaw is accepted; ``slamnav run``
and ``slamnav eval`` score position and velocity and say the attitude is not scored."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from slamnav.errors import DataValidationError, LogFormatError
from slamnav.estimator import RunResult
from slamnav.eval.metrics import run_metrics
from slamnav.imu_presets import preset
from slamnav.io.manifest import load_manifest
from slamnav.io.trajectory_csv import BASE_COLUMNS, read_trajectory_csv
from slamnav.types import FlightLog, FlightMeta, ImuSamples, Trajectory

HEADER = ",".join(BASE_COLUMNS)


def _rtk_truth_csv(walk, path):
    """The RTK-fixed (Q=1) epochs of the walk's own GNSS as the truth: position and velocity,
    no attitude (written as ``nan``), on the log's clock."""
    g = walk.gnss
    q1 = (g.quality == 1) & g.has_vel
    t_abs = g.t[q1] + walk.meta.time_ref_s
    rows = np.column_stack([t_abs, np.degrees(g.lla[q1, :2]), g.lla[q1, 2], g.vel_n[q1],
                            np.full((q1.sum(), 3), np.nan)])
    np.savetxt(path, rows, fmt="%.17g", delimiter=",", header=HEADER, comments="")
    return int(q1.sum())


@pytest.fixture(scope="module")
def walk_with_truth(tmp_path_factory, walk_dir):
    d = tmp_path_factory.mktemp("walk_truth")
    walk = load_manifest(walk_dir / "flight.toml")
    n = _rtk_truth_csv(walk, d / "truth_rtk.csv")
    text = (walk_dir / "flight.toml").read_text()
    for name in ("imu.csv", "gnss.pos"):
        text = text.replace(f'"{name}"', json.dumps(str(walk_dir / name)))
    man = d / "flight.toml"
    man.write_text(text + '\n[truth]\npath = "truth_rtk.csv"\nformat = "slamnav-csv"\n')
    return man, n


def test_manifest_accepts_a_truth_without_attitude(walk_with_truth):
    man, n = walk_with_truth
    log = load_manifest(man)
    assert log.truth is not None and log.truth.partial and len(log.truth) == n
    assert np.isnan(log.truth.q_nb).all() and np.isfinite(log.truth.vel_n).all()
    assert log.without_truth().truth is None


def test_run_and_eval_score_only_what_the_truth_has(walk_with_truth, tmp_path):
    man, _ = walk_with_truth

    def slamnav(*args):
        return subprocess.run([sys.executable, "-m", "slamnav", "-q", *map(str, args)],
                              capture_output=True, text=True, timeout=600)

    r = slamnav("run", man, "--estimator", "ekf", "--out", tmp_path / "ekf")
    assert r.returncode == 0, r.stderr
    assert "the truth lacks attitude: not scored" in r.stdout
    m = json.loads((tmp_path / "ekf" / "metrics.json").read_text())
    assert m["truth_lacks"] == "attitude"
    for k in ("att_rmse_deg", "yaw_rmse_deg", "roll_rmse_deg", "nees_mean", "rpe_10s_rot_deg",
              "rpe_10s_trans_m"):
        assert k not in m, k
    # the withheld-epoch test bounds the RTS error below 1 m; the forward fit at the fixes it
    # used sits well inside the handheld walk's metre-level reach, velocity at walking speed
    assert 0.0 < m["pos_h_rmse_m"] < 3.0 and 0.0 < m["vel_rmse_mps"] < 1.0
    assert np.isfinite(m["nees_pos_mean"]) and np.isfinite(m["ate_m"])
    e = slamnav("eval", tmp_path / "ekf", "--out", tmp_path / "eval")
    assert e.returncode == 0 and "Warning" not in e.stderr, e.stderr
    assert "truth lacks (not scored)" in e.stdout and "attitude RMSE" not in e.stdout
    assert "horizontal position RMSE" in e.stdout and "velocity RMSE" in e.stdout
    row = next(ln for ln in e.stdout.splitlines() if ln.startswith("horizontal position RMSE"))
    assert float(row.split()[-1]) == pytest.approx(m["pos_h_rmse_m"], rel=1e-3)


def test_partial_epochs_are_scored_where_present(tmp_path):
    """Attitude missing at some epochs only: the RMS is over the epochs that have it."""
    n = 20
    t = np.arange(n, dtype=float)
    lla = np.tile([0.8, 0.2, 100.0], (n, 1))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    q_truth = q.copy()
    q_truth[:5] = np.nan
    truth = Trajectory(t, lla, np.zeros((n, 3)), q_truth, partial=True)
    yaw = np.radians(np.where(np.arange(n) < 5, 30.0, 2.0))  # big errors where truth lacks it
    est_q = np.column_stack([np.cos(yaw / 2), np.zeros(n), np.zeros(n), np.sin(yaw / 2)])
    imu = ImuSamples(t=t, gyro=np.zeros((n, 3)), accel=np.zeros((n, 3)))
    log = FlightLog(meta=FlightMeta(name="x", imu_noise=preset("tactical")), imu=imu, truth=truth)
    est = Trajectory(t, lla, np.zeros((n, 3)), est_q)
    m = run_metrics(log, RunResult(estimator="ekf", trajectory=est))
    assert "truth_lacks" not in m
    assert m["yaw_rmse_deg"] == pytest.approx(2.0, rel=1e-9)


def test_missing_values_are_refused_outside_velocity_and_attitude(tmp_path):
    p = tmp_path / "truth.csv"
    p.write_text(HEADER + "\n0,10,20,5,nan,nan,nan,nan,nan,nan\n1,10,20,nan,0,0,0,0,0,0\n")
    with pytest.raises(LogFormatError, match="non-finite") as ei:
        read_trajectory_csv(p, partial=True)
    assert ei.value.line == 3
    p.write_text(HEADER + "\n0,10,20,5,0,0,0,inf,0,0\n")
    with pytest.raises(LogFormatError, match="non-finite"):
        read_trajectory_csv(p, partial=True)
    p.write_text(HEADER + "\n0,10,20,5,0,0,0,nan,0,0\n")
    with pytest.raises(LogFormatError, match="non-finite"):
        read_trajectory_csv(p)  # an estimate's trajectory.csv is never partial
    with pytest.raises(DataValidationError, match="q_nb"):
        Trajectory(np.zeros(1), [[0.8, 0.2, 1.0]], np.zeros((1, 3)), [[np.nan, 0, 0, 1]])
