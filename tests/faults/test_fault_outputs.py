"""Faults at the outputs of a run on the real walk log: bad --out / --rerun paths, a full disk,
a re-run interrupted by SIGINT, SIGTERM or SIGKILL. Each ends in exit 0 with complete outputs or
exit 2 with one line, without a traceback, and a finished previous run is never lost."""

from __future__ import annotations

import json
import resource
import signal

import numpy as np
import pytest

from slamnav.io.trajectory_csv import read_trajectory_csv

from faultkit import (assert_complete, assert_one_line_error, folder_digest, slamnav,
                      temp_files)


@pytest.fixture()
def finished(walk_dir, tmp_path):
    """A finished ekf run in tmp_path/out, and its file digest."""
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert_complete(tmp_path / "out")
    return tmp_path / "out", folder_digest(tmp_path / "out")


def _file_size_limit(limit: int):
    """preexec: writes beyond ``limit`` bytes fail with EFBIG, as on a full disk."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


@pytest.mark.parametrize("case", ["out-is-file", "out-under-file", "rerun-is-folder",
                                  "rerun-unwritable", "rerun-under-file"])
def test_bad_output_paths_refused_before_the_work(walk_dir, tmp_path, case):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "recs").mkdir()
    args = {"out-is-file": ["--out", "afile"],
            "out-under-file": ["--out", "afile/run"],
            "rerun-is-folder": ["--out", "out", "--rerun", "recs"],
            "rerun-unwritable": ["--out", "out", "--rerun", "/proc/slamnav.rrd"],
            "rerun-under-file": ["--out", "out", "--rerun", "afile/x.rrd"]}[case]
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", *args, cwd=tmp_path)
    msg = assert_one_line_error(r)
    assert {"out-is-file": "exists and is not a folder", "out-under-file": "is not a folder",
            "rerun-is-folder": "is a folder: give the recording's file name",
            "rerun-unwritable": "/proc/slamnav.rrd: cannot write",
            "rerun-under-file": "afile: is not a folder"}[case] in msg
    assert not (tmp_path / "out").exists() and not temp_files(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "recs"]
    assert list((tmp_path / "recs").iterdir()) == []


@pytest.mark.parametrize("limit", [200_000, 3_000_000, 12_000_000])
def test_full_disk_keeps_the_previous_run(walk_dir, finished, limit):
    out, before = finished
    r = slamnav("run", walk_dir / "flight.toml", "-e", "isam2", "--out", "out", cwd=out.parent,
                preexec=_file_size_limit(limit))
    assert_one_line_error(r, f"{out}: cannot write: File too large")
    assert folder_digest(out) == before and assert_complete(out)["estimator"] == "ekf"
    assert not temp_files(out.parent)


def test_recording_that_cannot_be_written_keeps_the_finished_run(walk_dir, tmp_path):
    """The recording (1 MB) outside the run folder hits the full disk after the run (1 Hz
    output, a few kB) is written: the run is kept, complete, with a warning; exit 2 says so."""
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[output]\nrate_hz = 1.0\n")
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", "out", "--config", cfg,
                "--rerun", "recs/walk.rrd", cwd=tmp_path, preexec=_file_size_limit(300_000))
    assert_one_line_error(r, "the run is complete in", "the recording was not written",
                          "walk.rrd: cannot write")
    run = assert_complete(tmp_path / "out")
    assert any("walk.rrd: cannot write" in w for w in run["warnings"])
    assert not (tmp_path / "recs" / "walk.rrd").exists() and not temp_files(tmp_path)


def test_recording_beside_the_run(walk_dir, tmp_path):
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", "out", "--rerun",
                "out/walk.rrd", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert_complete(tmp_path / "out")
    assert (tmp_path / "out" / "walk.rrd").stat().st_size > 100_000
    assert not temp_files(tmp_path)


@pytest.mark.parametrize("sig, seed", [(signal.SIGTERM, 0), (signal.SIGTERM, 1),
                                       (signal.SIGINT, 2), (signal.SIGINT, 3)])
def test_interrupted_rerun_keeps_a_complete_run(walk_dir, finished, sig, seed):
    """Interrupted at a seeded moment (loading, estimating or writing): the folder holds the old
    run untouched or, if the signal came after the swap, the new one, and no temporaries."""
    out, before = finished
    delay = float(np.random.default_rng(seed).uniform(0.5, 4.0))
    r = slamnav("run", walk_dir / "flight.toml", "-e", "batch", "--out", "out", cwd=out.parent,
                signal_after=(sig, delay))
    assert "Traceback" not in r.stderr, r.stderr
    run = assert_complete(out)
    if r.returncode == 0:
        assert run["estimator"] == "batch"
    else:
        assert r.returncode == {signal.SIGTERM: 143, signal.SIGINT: 130}[sig], r.stderr
        # nothing at all when the signal came while the interpreter itself was starting
        assert r.stderr.strip().splitlines()[-1:] in ([], ["slamnav: error: terminated"],
                                                      ["slamnav: error: interrupted"])
        assert folder_digest(out) == before and run["estimator"] == "ekf"
    assert not temp_files(out.parent)


@pytest.mark.parametrize("seed", [0, 1])
def test_killed_rerun_keeps_a_complete_run_and_the_next_run_cleans_up(walk_dir, finished, seed):
    out, before = finished
    delay = float(np.random.default_rng(seed).uniform(1.0, 4.0))
    slamnav("run", walk_dir / "flight.toml", "-e", "batch", "--out", "out", cwd=out.parent,
            signal_after=(signal.SIGKILL, delay))
    run = assert_complete(out)
    assert run["estimator"] == "batch" or folder_digest(out) == before
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", "out", cwd=out.parent)
    assert r.returncode == 0, r.stderr
    assert assert_complete(out)["estimator"] == "ekf"
    assert not temp_files(out.parent)  # what the killed run left is gone


def test_rerun_replaces_a_finished_run_and_its_stale_files(walk_dir, tmp_path):
    """A folder with foreign files is updated in place: the foreign file stays, the old run's
    files are replaced, a run file the new run does not write (the old extra trajectory) goes."""
    out = tmp_path / "out"
    assert slamnav("run", walk_dir / "flight.toml", "-e", "isam2", "--out", out,
                   cwd=tmp_path).returncode == 0
    (out / "notes.txt").write_text("mine")
    assert slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", out,
                   cwd=tmp_path).returncode == 0
    run = assert_complete(out)
    assert run["estimator"] == "ekf" and (out / "notes.txt").read_text() == "mine"
    assert not (out / "trajectory_smoothed.csv").exists()
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "run.json", "trajectory.csv"]


def test_isam2_writes_the_smoothed_trajectory_it_lists(walk_dir, tmp_path):
    r = slamnav("run", walk_dir / "flight.toml", "-e", "isam2", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    run = assert_complete(tmp_path / "out")
    assert run["extra_trajectories"] == ["smoothed"]
    assert run["extra_trajectory_files"] == {"smoothed": "trajectory_smoothed.csv"}
    causal = read_trajectory_csv(tmp_path / "out" / "trajectory.csv", run["time_ref_s"])
    smooth = read_trajectory_csv(tmp_path / "out" / "trajectory_smoothed.csv", run["time_ref_s"])
    assert len(smooth) == len(causal) and np.array_equal(smooth.t, causal.t)
    # the smoothed solution uses later fixes: it differs from the causal one, by cm not km
    d_m = np.abs(smooth.lla[:, :2] - causal.lla[:, :2]).max() * 6.37e6
    assert 1e-4 < d_m < 50.0


def test_warning_of_an_estimator_reaches_run_json(walk_dir, tmp_path):
    """A real detector (the batch's iteration limit) warns through logging; the warning lands in
    run.json and on stderr."""
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[graph]\nlm_max_iterations = 2\n")
    r = slamnav("run", walk_dir / "flight.toml", "-e", "batch", "--out", "out", "--config", cfg,
                cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    w = [x for x in run["warnings"] if "iteration limit (2) before converging" in x]
    assert len(w) == 1 and "\n" not in w[0]
    assert "warning: Levenberg-Marquardt stopped at its iteration limit (2)" in r.stderr


@pytest.fixture()
def small_disk(tmp_path):
    """A 32 MB tmpfs mounted at tmp_path/disk: a real file system that fills up (ENOSPC).
    Mounting needs the privilege to; where it is missing the test says so and is skipped (the
    RLIMIT_FSIZE tests above cover the same code path with EFBIG)."""
    import shutil
    import subprocess
    disk = tmp_path / "disk"
    disk.mkdir()
    if shutil.which("mount") is None or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=32m", "tmpfs", str(disk)],
            capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN)")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def _fill(disk, leave_bytes: int) -> None:
    """Fill the file system of ``disk`` up to ``leave_bytes`` of free space."""
    import os
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * max(free - leave_bytes, 0))


@pytest.mark.parametrize("leave_bytes", [64_000, 400_000])
def test_no_space_left_keeps_the_previous_run(walk_dir, small_disk, leave_bytes):
    r = slamnav("run", walk_dir / "flight.toml", "-e", "ekf", "--out", "out", cwd=small_disk)
    assert r.returncode == 0, r.stderr
    out = small_disk / "out"
    before = folder_digest(out)
    _fill(small_disk, leave_bytes)
    r = slamnav("run", walk_dir / "flight.toml", "-e", "isam2", "--out", "out", cwd=small_disk)
    assert_one_line_error(r, f"{out}: cannot write: No space left on device")
    assert folder_digest(out) == before and assert_complete(out)["estimator"] == "ekf"
    assert not temp_files(small_disk)
