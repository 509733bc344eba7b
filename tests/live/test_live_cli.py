"""Bad input to ``slamnav live`` / ``slamnav replay``: exit 2 and one line naming the file."""

from __future__ import annotations

import os
import subprocess
import sys

from live_kit import REPO


def _slamnav(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "slamnav", "-q", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)


def test_unknown_manifest_key_names_file_and_line(tmp_path):
    m = tmp_path / "live.toml"
    m.write_text('[source]\nurl = "udp://127.0.0.1:1"\nspeed = 3\n[imu]\nnoise = { preset = "tactical" }\n')
    p = _slamnav("live", str(m), "--out", str(tmp_path / "out"))
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "live.toml" in lines[0] and "speed" in lines[0]


def test_bad_url_and_bad_replay_options(tmp_path):
    m = tmp_path / "live.toml"
    m.write_text('[source]\nurl = "http://x:1"\n[imu]\nnoise = { preset = "tactical" }\n')
    p = _slamnav("live", str(m), "--out", str(tmp_path / "out"))
    assert p.returncode == 2 and "not a connection URL" in p.stderr
    p = _slamnav("replay", str(REPO / "datasets/real/rtklib_walk_0827/flight.toml"), "--to",
                 "udp://127.0.0.1:9", "--drop", "1.5")
    assert p.returncode == 2 and "--drop" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_tail_needs_the_imu_file(tmp_path):
    m = tmp_path / "live.toml"
    m.write_text('[source]\nformat = "tail"\n[imu]\nnoise = { preset = "tactical" }\n')
    p = _slamnav("live", str(m), "--out", str(tmp_path / "out"))
    assert p.returncode == 2 and "imu.path" in p.stderr
