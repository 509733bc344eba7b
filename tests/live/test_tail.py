"""``format = "tail"``: EuRoC + RTKLIB files still being written (lines cut mid-way between
writes) give the same samples as the file readers give on the finished files: the live run
equals the in-process live filter fed by ``load_manifest`` of the finished files."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.errors import LogFormatError
from slamnav.io.manifest import load_manifest
from slamnav.live.ekf_live import LiveEkf
from slamnav.live.replay import log_samples
from slamnav.live.tail import Clock, EurocTail, GrowingFile

from live_kit import REPO, finish, run_json, start_live, trajectory

WALK = REPO / "datasets" / "real" / "rtklib_walk_0827"
SECONDS = 40.0


def _cut(src: Path, n_data: int, skip: int = 0) -> list[str]:
    lines = src.read_text().splitlines(keepends=True)
    head = [s for s in lines if s.startswith(("#", "%"))]
    return head + [s for s in lines if not s.startswith(("#", "%"))][skip:skip + n_data]


def _batches(lines: list[str], n_batches: int) -> list[str]:
    """``lines`` as ``n_batches`` texts, each but the last ending 7 characters short of a
    newline (the rest of that line comes with the next batch)."""
    text = "".join(lines)
    ends = np.cumsum([len(s) for s in lines])
    cuts = [int(ends[min(len(ends) - 1, (i + 1) * len(ends) // n_batches - 1)]) - 7
            for i in range(n_batches - 1)]
    edges = [0] + cuts + [len(text)]
    return [text[a:b] for a, b in zip(edges[:-1], edges[1:])]


def _write_growing(files: dict[Path, list[str]], n_batches: int, pause_s: float) -> None:
    """A logger: every file grows by one batch per step, in time order across the files."""
    parts = {p: _batches(ls, n_batches) for p, ls in files.items()}
    handles = {p: open(p, "a") for p in files}
    try:
        for i in range(n_batches):
            for p, f in handles.items():
                f.write(parts[p][i])
                f.flush()
            time.sleep(pause_s)
    finally:
        for f in handles.values():
            f.close()


def test_growing_files_give_the_finished_files_run(tmp_path):
    every = _cut(WALK / "imu.csv", 10 ** 6)
    ns = np.array([int(x.split(",")[0]) for x in every if not x.startswith("#")])
    n_imu = int(np.sum(ns <= ns[0] + SECONDS * 1e9))  # the walk's IMU runs at about 150 Hz
    imu_lines = _cut(WALK / "imu.csv", n_imu)
    # the fixes inside the IMU's span (the first five are before it; a file manifest drops them)
    gnss_lines = _cut(WALK / "gnss.pos", int(SECONDS * 4), skip=5)
    fin = tmp_path / "finished"
    fin.mkdir()
    (fin / "imu.csv").write_text("".join(imu_lines))
    (fin / "gnss.pos").write_text("".join(gnss_lines))
    man = (WALK / "flight.toml").read_text()
    (fin / "flight.toml").write_text(man)
    ref_log = load_manifest(fin / "flight.toml")
    cfg = default_config()
    ekf = LiveEkf(cfg, ref_log.meta)
    rows = []
    for s in log_samples(ref_log):
        rows += ekf.push(s)
    rows += ekf.finish()

    live = tmp_path / "growing"
    live.mkdir()
    (live / "live.toml").write_text('''name = "walk"
[source]
format = "tail"
idle_timeout_s = 1.5
start_timeout_s = 60.0
reorder_window_s = 2.0
[imu]
path = "imu.csv"
axes = "frd"
noise = { preset = "consumer-mems" }
[gnss]
path = "gnss.pos"
lever_arm_m = [0.0, 0.0, 0.0]
''')
    out = tmp_path / "out"
    proc = start_live(live / "live.toml", out)
    try:
        _write_growing({live / "imu.csv": imu_lines, live / "gnss.pos": gnss_lines},
                       int(SECONDS * 4), 0.01)  # a quarter second of data per batch
        code, _, err = finish(proc)
    finally:
        proc.kill()
    assert code == 0, err
    rec = run_json(out)
    c = rec["stream_counters"]
    assert c["imu_received"] == n_imu and c["late_dropped"] == 0 and c["imu_gaps"] == 0
    tr = trajectory(out / "trajectory.csv")
    t_ref = np.array([r.t for r in rows]) + ref_log.meta.time_ref_s
    assert rec["time_ref_s"] > 1e9 and np.allclose(tr.t, t_ref, atol=1e-6, rtol=0)  # GPS seconds in the file
    nav = np.array([r.nav for r in rows])
    assert np.max(np.abs(tr.lla[:, :2] - nav[:, :2])) < 1e-11  # rad: 0.1 mm
    assert np.max(np.abs(tr.lla[:, 2] - nav[:, 2])) < 1e-4


def test_only_complete_lines_and_a_bad_line_names_its_number(tmp_path):
    p = tmp_path / "imu.csv"
    p.write_text("#timestamp [ns],wx,wy,wz,ax,ay,az\n1000000000,0,0,0,0,0,-9.8\n2000000000,0,0")
    tail = EurocTail(p, np.eye(3), Clock())
    got = tail.poll()
    assert [s.t for s in got] == [0.0]
    with open(p, "a") as f:
        f.write(",0,0,0,-9.8\n3000000000,0,x,0,0,0,-9.8\n")
    with pytest.raises(LogFormatError, match=r"imu.csv:4"):
        tail.poll()


def test_a_file_that_shrinks_is_an_error(tmp_path):
    p = tmp_path / "f.txt"
    p.write_text("a\nb\n")
    g = GrowingFile(p)
    assert g.new_lines() == (1, ["a", "b"])
    p.write_text("a\n")
    with pytest.raises(LogFormatError, match="shrank"):
        g.new_lines()


def test_the_merge_holds_a_file_that_is_ahead_until_the_other_catches_up():
    """A poll reads the IMU file, then the GNSS file, while a writer appends to both: the GNSS
    file may be ahead. The merge releases only up to the slower growing file, so the order is
    the finished files' however the reads fall; an idle file stops holding the other back."""
    from types import SimpleNamespace as S

    from slamnav.live.tail import HOLD_S, _Merge
    imu = [S(t=0.01 * k, kind="imu") for k in range(300)]
    gnss = [S(t=0.25 * j, kind="gnss") for j in range(12)]
    m = _Merge(2)
    m.add(0, imu[:100], 0.0)  # IMU to 0.99 s
    m.add(1, gnss[:8], 0.0)  # GNSS already to 1.75 s
    out = m.release(0.0)
    assert out[-1].t <= 0.99 and all(s.t <= 0.99 for s in out) and len(m.pending) == 4
    m.add(0, imu[100:300], 0.1)
    out2 = m.release(0.1)
    assert all(a.t <= b.t for a, b in zip(out + out2, (out + out2)[1:]))  # one time order
    assert max(s.t for s in out2) <= 1.75  # the GNSS file bounds the IMU now
    out3 = m.release(0.1 + HOLD_S + 0.01)  # the GNSS file idle (an outage): no longer holds
    assert out3 and out3[-1].t == imu[-1].t and not m.pending
