"""Faults in the inputs of a real log (the walk): each ends in exit 0 with complete outputs and a
warning, or in exit 2 with one line naming the file, line and key. Never a traceback, never
unbounded memory."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

from slamnav.io.trajectory_csv import read_trajectory_csv

from faultkit import assert_complete, assert_one_line_error, copy_walk, slamnav, temp_files

NOISE_KEYS = ("gyro_arw_deg_per_sqrt_h", "accel_vrw_mps_per_sqrt_h", "gyro_bias_sigma_deg_per_h",
              "accel_bias_sigma_mg")
BAD_VALUES = ("0.0", "-0.24", "1e308", "nan", "inf", "-1e-30")
#: a process that started reading /dev/zero grows ~400 MB/s; a refused one stays at import size
MAX_RSS_MB = 600.0


@pytest.fixture(scope="module")
def clean_ekf(walk_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("clean")
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", d / "run", cwd=d)
    assert r.returncode == 0, r.stderr
    run = assert_complete(d / "run")
    assert run["warnings"] == []  # the clean log is clean
    return d / "run", run


@pytest.mark.parametrize("seed", range(4))
def test_bad_noise_sigma_names_key_file_and_line(walk_dir, tmp_path, seed):
    rng = np.random.default_rng(seed)
    key, value = rng.choice(NOISE_KEYS), rng.choice(BAD_VALUES)
    m = copy_walk(walk_dir, tmp_path / "log")
    text = m.read_text().replace('noise = { preset = "consumer-mems" }',
                                 f'noise = {{ preset = "consumer-mems", {key} = {value} }}')
    m.write_text(text)
    line = 1 + text.splitlines().index(next(ln for ln in text.splitlines() if key in ln))
    r = slamnav("run", m, "-e", "batch", "--out", tmp_path / "out", cwd=tmp_path)
    assert_one_line_error(r, f"{m}:{line}:", f"[imu.noise.{key}]", "must be > 0")
    assert not (tmp_path / "out").exists() and not temp_files(tmp_path)


@pytest.mark.parametrize("arm", ["[0.0, 0.0, 1e308]", "[250.0, 0.0, 0.0]"])
def test_bad_lever_arm(walk_dir, tmp_path, arm):
    m = copy_walk(walk_dir, tmp_path / "log")
    m.write_text(m.read_text().replace("lever_arm_m = [0.0, 0.0, 0.0]", f"lever_arm_m = {arm}"))
    r = slamnav("run", m, "-e", "ekf", "--out", tmp_path / "out", cwd=tmp_path)
    msg = assert_one_line_error(r, f"{m}:13: [gnss.lever_arm_m")
    assert "below 100 m" in msg or "magnitude <= 1e+15" in msg


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/urandom", "fifo"])
def test_non_regular_input_refused_with_bounded_memory(walk_dir, tmp_path, target):
    m = copy_walk(walk_dir, tmp_path / "log")
    if target == "fifo":
        target = str(tmp_path / "log" / "imu.fifo")
        os.mkfifo(target)
    m.write_text(m.read_text().replace('path = "imu.csv"', f'path = "{target}"'))
    r = slamnav("run", m, "-e", "ekf", "--out", tmp_path / "out", cwd=tmp_path, timeout=60)
    assert_one_line_error(r, target, "not a regular file")
    assert r.peak_rss_mb < MAX_RSS_MB


@pytest.mark.parametrize("seed", range(3))
def test_truncated_last_imu_line_warned_and_dropped(walk_dir, tmp_path, clean_ekf, seed):
    """The logger was killed mid-line: the partial last line goes, the rest of the log is used
    and the result equals the clean run's up to the cut."""
    m = copy_walk(walk_dir, tmp_path / "log")
    imu = tmp_path / "log" / "imu.csv"
    raw = imu.read_bytes()
    last_start = raw.rstrip(b"\n").rfind(b"\n") + 1
    cut = last_start + int(np.random.default_rng(seed).integers(1, len(raw) - last_start - 2))
    imu.write_bytes(raw[:cut])
    n_lines = raw[:cut].count(b"\n") + 1
    r = slamnav("run", m, "-e", "ekf", "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    run = assert_complete(tmp_path / "out")
    w = [x for x in run["warnings"] if "last line is incomplete" in x]
    assert len(w) == 1 and f"imu.csv:{n_lines}:" in w[0]
    assert "warning:" in r.stderr and "last line is incomplete" in r.stderr
    clean_dir, clean_run = clean_ekf
    a = read_trajectory_csv(clean_dir / "trajectory.csv", time_ref_s=clean_run["time_ref_s"])
    b = read_trajectory_csv(tmp_path / "out" / "trajectory.csv", time_ref_s=run["time_ref_s"])
    assert len(b) == len(a) - 1  # one IMU sample fewer, nothing else lost
    np.testing.assert_array_equal(b.t, a.t[:-1])
    assert np.abs(b.lla[:, :2] - a.lla[:-1, :2]).max() * 6.4e6 < 1e-6  # metres: identical


def test_truncated_last_gnss_line(walk_dir, tmp_path):
    m = copy_walk(walk_dir, tmp_path / "log")
    pos = tmp_path / "log" / "gnss.pos"
    raw = pos.read_bytes().rstrip(b"\n")
    pos.write_bytes(raw[: raw.rfind(b"\n") + 40])
    r = slamnav("run", m, "-e", "ekf", "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    run = assert_complete(tmp_path / "out")
    assert any(re.search(r"gnss\.pos:\d+: last line is incomplete", w) for w in run["warnings"])


def test_truncated_line_inside_the_log_refused(walk_dir, tmp_path):
    m = copy_walk(walk_dir, tmp_path / "log")
    imu = tmp_path / "log" / "imu.csv"
    lines = imu.read_text().splitlines(keepends=True)
    lines[500] = lines[500][:20] + "\n"
    imu.write_text("".join(lines))
    r = slamnav("run", m, "-e", "ekf", "--out", tmp_path / "out", cwd=tmp_path)
    assert_one_line_error(r, f"imu.csv:501:", "expected 7 fields")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("seed", range(2))
def test_bad_run_config_number(walk_dir, tmp_path, seed):
    rng = np.random.default_rng(seed)
    key = rng.choice(["ekf.init_pos_sigma_m", "ekf.gnss_pos_sigma_floor_m",
                      "graph.prior_tilt_sigma_deg", "graph.integration_sigma"])
    value = rng.choice(["1e308", "nan", "1e12"])
    sec, leaf = key.split(".")
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(f"[{sec}]\n{leaf} = {value}\n")
    est = "ekf" if sec == "ekf" else "batch"
    r = slamnav("run", walk_dir / "flight.toml", "-e", est, "--out", tmp_path / "out",
                "--config", cfg, cwd=tmp_path)
    assert_one_line_error(r, f"{cfg}:2: [{key}]")
    assert not (tmp_path / "out").exists() and not temp_files(tmp_path)
