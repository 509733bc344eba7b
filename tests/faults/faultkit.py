"""Fault injection on the real walk log: helpers to copy and corrupt it, run the CLI in a
subprocess (exit status, stderr, peak memory) and check that an output folder is complete.
(A uniquely named module: ``conftest`` names collide across test folders.)"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from slamnav.io.atomic import is_temp_name
from slamnav.resources import walk_manifest
from slamnav.io.trajectory_csv import read_trajectory_csv

REPO = Path(__file__).resolve().parents[2]
WALK_FILES = ("flight.toml", "imu.csv", "gnss.pos")


def walk_source() -> Path:
    """The real walk log shipped with the package (``datasets/real/rtklib_walk_0827``)."""
    return walk_manifest().parent


def copy_walk(walk_dir: Path, dest: Path) -> Path:
    """A writable copy of the walk log in ``dest``; returns its manifest."""
    dest.mkdir(parents=True, exist_ok=True)
    for f in WALK_FILES:
        shutil.copyfile(walk_dir / f, dest / f)
    return dest / "flight.toml"


@dataclass(frozen=True)
class CliRun:
    returncode: int
    stdout: str
    stderr: str
    peak_rss_mb: float


#: runs argv[2:] and writes its peak RSS (kB) to the file argv[1]. A child forked straight from
#: pytest inherits pytest's own high-water RSS in its rusage (Linux copies it at fork and keeps it
#: across exec); a child of this small process starts from this process's few MB.
_RSS_WRAPPER = ("import resource, subprocess, sys; rc = subprocess.call(sys.argv[2:]); "
                "open(sys.argv[1], 'w').write(str(resource.getrusage("
                "resource.RUSAGE_CHILDREN).ru_maxrss)); sys.exit(rc)")


def slamnav(*args, cwd: Path, timeout: float = 240.0, preexec=None, signal_after=None) -> CliRun:
    """``python -m slamnav -q ARGS`` of this checkout in ``cwd``; ``signal_after=(sig, s)`` sends
    ``sig`` after ``s`` seconds (to the slamnav process itself). ``peak_rss_mb`` is the process's
    own peak memory when no signal is sent (measured through :data:`_RSS_WRAPPER`), else NaN."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    cmd = [sys.executable, "-m", "slamnav", "-q", *map(str, args)]
    rss_file = None
    if signal_after is None:
        fd, rss_file = tempfile.mkstemp(suffix=".rss")
        os.close(fd)
        cmd = [sys.executable, "-c", _RSS_WRAPPER, rss_file, *cmd]
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=fo, stderr=fe, text=True,
                             preexec_fn=preexec, start_new_session=True)
        killer = threading.Timer(timeout, _kill_group, (p.pid,))
        killer.start()
        if signal_after is not None:
            sig, delay = signal_after
            time.sleep(delay)
            # os.kill, not Popen.send_signal: that polls first and would reap a child that
            # already finished, and the wait4 below would find no child
            with contextlib.suppress(ProcessLookupError):
                os.kill(p.pid, sig)
        _, status, ru = os.wait4(p.pid, 0)
        killer.cancel()
        p.returncode = os.waitstatus_to_exitcode(status)
        fo.seek(0)
        fe.seek(0)
        rss_mb = float("nan")
        if rss_file is not None:
            text = Path(rss_file).read_text()
            os.unlink(rss_file)
            rss_mb = float(text) / 1024.0 if text else rss_mb
        return CliRun(p.returncode, fo.read(), fe.read(), rss_mb)


def _kill_group(pid: int) -> None:
    """SIGKILL the session of the child (the wrapper and slamnav under it)."""
    with contextlib.suppress(ProcessLookupError):  # already gone
        os.killpg(pid, signal.SIGKILL)


def assert_one_line_error(r: CliRun, *needles: str) -> str:
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("WARNING ")]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("slamnav: error: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def temp_files(root: Path) -> list[Path]:
    """Every slamnav temporary or backup under ``root``."""
    return [p for p in root.rglob("*") if is_temp_name(p.name)]


def assert_complete(out: Path) -> dict:
    """``out`` holds a finished run: run.json parses, names files that exist, and the trajectory
    has the rows it announces, time ascending."""
    run = json.loads((out / "run.json").read_text())
    for f in run["files"]:
        assert (out / f).is_file(), f
    tr = read_trajectory_csv(out / "trajectory.csv", time_ref_s=run["time_ref_s"])
    assert len(tr) == run["trajectory_rows"] and (tr.t[1:] > tr.t[:-1]).all()
    for f in run["extra_trajectory_files"].values():
        assert len(read_trajectory_csv(out / f, time_ref_s=run["time_ref_s"])) > 1
    return run


def folder_digest(out: Path) -> dict[str, int]:
    """name -> (size, mtime_ns) hash of every file: changes when any file is rewritten."""
    return {p.name: hash((p.stat().st_size, p.stat().st_mtime_ns)) for p in sorted(out.iterdir())}


def wait_until(cond, timeout: float = 30.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return False
