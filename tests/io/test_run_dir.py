"""The run folder's life cycle: staging, swap, merge, stale temporaries, interrupted swaps."""

import os
import subprocess
import sys
import time

import pytest

from slamnav.errors import OutputError
from slamnav.io.atomic import is_stale_temp, temp_prefix, write_text_atomic
from slamnav.io.run_dir import (commit_run_folder, discard_run_folder, extra_trajectory_file,
                                open_run_folder, output_errors)


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _finished(out):
    out.mkdir()
    (out / "trajectory.csv").write_text("old")
    (out / "run.json").write_text("{}")


def test_staged_run_swapped_in_and_old_one_kept_until_then(tmp_path):
    out = tmp_path / "out"
    _finished(out)
    rf = open_run_folder(out)
    assert rf.staging.parent == tmp_path and rf.staging.name.startswith(temp_prefix("out"))
    (rf.staging / "trajectory.csv").write_text("new")
    assert (out / "trajectory.csv").read_text() == "old"  # nothing touched before the commit
    (rf.staging / "run.json").write_text("{}")
    commit_run_folder(rf)
    assert (out / "trajectory.csv").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging, no backup


def test_discarded_run_leaves_the_old_one(tmp_path):
    out = tmp_path / "out"
    _finished(out)
    rf = open_run_folder(out)
    (rf.staging / "trajectory.csv").write_text("half")
    discard_run_folder(rf)
    assert (out / "trajectory.csv").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_working_folder_is_merged_not_renamed(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "flight.toml").write_text("mine")
    rf = open_run_folder(".")
    (rf.staging / "run.json").write_text("{}")
    commit_run_folder(rf)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight.toml", "run.json"]
    assert os.getcwd() == str(tmp_path)


def test_symlinked_out_keeps_its_link(tmp_path):
    real = tmp_path / "real"
    _finished(real)
    (tmp_path / "out").symlink_to(real, target_is_directory=True)
    rf = open_run_folder(tmp_path / "out")
    (rf.staging / "trajectory.csv").write_text("new")
    (rf.staging / "run.json").write_text("{}")
    commit_run_folder(rf)
    assert (tmp_path / "out").is_symlink() and (real / "trajectory.csv").read_text() == "new"


def test_stale_temporaries_of_dead_writers_removed(tmp_path):
    out = tmp_path / "out"
    _finished(out)
    dead = _dead_pid()
    stale_dir = tmp_path / f".out.tmp-{dead}-abc"
    stale_dir.mkdir()
    stale_file = out / f".trajectory.csv.tmp-{dead}-xyz"
    stale_file.write_text("partial")
    rrd = tmp_path / f".walk.rrd.tmp-{dead}.rrd"
    rrd.write_text("partial")
    legacy = out / ".map.csv.tmp-k2j4h1"
    legacy.write_text("partial")
    live = tmp_path / f".out.tmp-{os.getppid()}-live"  # a running writer's (our parent's)
    live.mkdir()
    assert is_stale_temp(stale_dir) and not is_stale_temp(live) and not is_stale_temp(legacy)
    os.utime(legacy, (time.time() - 7200, time.time() - 7200))
    rf = open_run_folder(out, tmp_path / "walk.rrd")
    discard_run_folder(rf)
    assert not stale_dir.exists() and not stale_file.exists() and not rrd.exists()
    assert not legacy.exists() and live.exists()


def test_interrupted_swap_restored(tmp_path):
    """Killed between the two renames of a swap: the finished run sits in its backup."""
    backup = tmp_path / f".out.old-{_dead_pid()}-abc"
    _finished(backup)
    rf = open_run_folder(tmp_path / "out")
    assert (tmp_path / "out" / "trajectory.csv").read_text() == "old"
    discard_run_folder(rf)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_os_error_names_the_user_path_not_the_temporary(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(OutputError, match=f"^{out}: cannot write: Is a directory"):
        with output_errors(out):
            write_text_atomic(tmp_path / ".out.tmp-1-x" / "trajectory.csv", "x")
            os.mkdir(tmp_path / ".out.tmp-1-x" / "d")
            open(tmp_path / ".out.tmp-1-x" / "d", "w")


def test_extra_trajectory_names():
    assert extra_trajectory_file("smoothed") == "trajectory_smoothed.csv"
    with pytest.raises(ValueError):
        extra_trajectory_file("../x")
