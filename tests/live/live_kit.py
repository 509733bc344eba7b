"""Shared helpers of the live tests: a short simulated paper_uav flight, free loopback ports,
a ``slamnav live`` process, and the comparisons."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from slamnav import geo, sim
from slamnav.frames import attitude_error_n, quat_to_dcm
from slamnav.io.native import write_flightlog
from slamnav.io.trajectory_csv import read_trajectory_csv
from slamnav.types import GnssFixes

REPO = Path(__file__).resolve().parents[2]
DURATION_S = 30.0


def simulated_log(duration_s: float = DURATION_S, seed: int = 5):
    """paper_uav, with the GNSS 1-sigmas a MAVLink GNSS message can carry (one horizontal
    position sigma, one speed accuracy): the offline run then sees the data the live run gets
    (up to the messages' float32 / degE7 quantisation)."""
    sc = sim.load_scenario(sim.scenario_path("paper_uav"))
    lg = sim.simulate(sc, seed=seed, duration_s=duration_s)
    g = lg.gnss
    ps = np.array(g.pos_sigma_n)
    ps[:, 0:2] = ps[:, 0:2].max(axis=1, keepdims=True)
    vs = np.repeat(np.max(g.vel_sigma_n, axis=1, keepdims=True), 3, axis=1)
    return dataclasses.replace(lg, gnss=GnssFixes(g.t, g.lla, ps, g.vel_n, vs, g.quality))


def write_native(log, folder: Path) -> Path:
    return write_flightlog(log, folder / "flight.h5")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def live_manifest(folder: Path, port: int, log, idle_s: float = 1.5, behind_s: float = 1.0) -> Path:
    """A live manifest whose noise and lever arm are the simulated flight's."""
    n = log.meta.imu_noise
    la = [float(x) for x in log.meta.lever_arm_b]
    text = f"""name = "bench"
[source]
url = "udp://127.0.0.1:{port}"
format = "mavlink"
idle_timeout_s = {idle_s}
start_timeout_s = 60.0
behind_s = {behind_s}
[imu]
noise = {{ preset = "{n.preset}" }}
[gnss]
lever_arm_m = {la}
"""
    p = folder / "live.toml"
    p.write_text(text)
    return p


def start_live(manifest: Path, out: Path, *extra: str, estimator: str = "ekf") -> subprocess.Popen:
    """``slamnav live`` in a process of its own, returned once its source is open (live.csv)."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, "-m", "slamnav", "-q", "live", str(manifest),
                             "--estimator", estimator, "--out", str(out), *extra], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not (out / "live.csv").exists():
        if proc.poll() is not None or time.monotonic() - t0 > 120:
            raise AssertionError(f"slamnav live did not start: {proc.communicate()}")
        time.sleep(0.05)
    return proc


def finish(proc: subprocess.Popen, timeout: float = 120.0) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def interrupt(proc: subprocess.Popen, name: str = "SIGINT") -> None:
    proc.send_signal(getattr(signal, name))


def run_json(out: Path) -> dict:
    return json.loads((out / "run.json").read_text())


def trajectory(path: Path):
    return read_trajectory_csv(path)


def matched(a, b):
    """Rows of ``a`` and ``b`` at the same times."""
    common, ia, ib = np.intersect1d(np.round(a.t, 6), np.round(b.t, 6), return_indices=True)
    return a.select(ia), b.select(ib)


def max_differences(a, b) -> tuple[float, float]:
    """(max 3D position difference m, max attitude difference deg) over the common times."""
    a, b = matched(a, b)
    d = geo.lla_diff_to_ned(a.lla, b.lla)
    dth = attitude_error_n(quat_to_dcm(a.q_nb), quat_to_dcm(b.q_nb))
    return float(np.max(np.linalg.norm(d, axis=1))), float(np.degrees(np.max(np.linalg.norm(dth, axis=-1))))


def horizontal_rmse(est, truth) -> float:
    """Horizontal RMSE (m) of ``est`` against the truth interpolated at its times."""
    lat = np.interp(est.t, truth.t, truth.lla[:, 0])
    lon = np.interp(est.t, truth.t, truth.lla[:, 1])
    h = np.interp(est.t, truth.t, truth.lla[:, 2])
    d = geo.lla_diff_to_ned(est.lla, np.column_stack([lat, lon, h]))
    return float(np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1))))


def replay_into_live(flight, folder: Path, opts, *extra: str, estimator: str = "ekf",
                     behind_s: float = 1.0):
    """``slamnav replay`` of ``flight`` with ``opts`` into a ``slamnav live`` process; returns
    (its out folder, the replay summary)."""
    from slamnav.live.replay import replay
    folder.mkdir(parents=True, exist_ok=True)
    port = free_udp_port()
    out = folder / "live"
    proc = start_live(live_manifest(folder, port, flight, behind_s=behind_s), out, *extra,
                      estimator=estimator)
    try:
        s = replay(flight, f"udp://127.0.0.1:{port}", opts)
        code, _, err = finish(proc)
    finally:
        proc.kill()
    assert code == 0, err
    return out, s


def interrupted_run(flight, folder: Path, sig: str, estimator: str = "ekf") -> Path:
    """A live run stopped by ``sig`` 9 s into a 2x replay; checks that it left complete outputs
    (run.json, trajectory.csv, live.csv of whole rows) and returns its out folder."""
    import threading
    from slamnav.live.replay import ReplayOptions, replay
    port = free_udp_port()
    out = folder / "live"
    proc = start_live(live_manifest(folder, port, flight, idle_s=30.0), out, estimator=estimator)
    try:
        th = threading.Thread(target=replay, args=(flight, f"udp://127.0.0.1:{port}",
                                                   ReplayOptions(speed=2.0)), daemon=True)
        th.start()
        th.join(timeout=9.0)  # the flight is 30 s: at 2x still running after 9 s
        interrupt(proc, sig)
        code, _, err = finish(proc)
    finally:
        proc.kill()
    assert code == 0, err
    rec = run_json(out)
    assert rec["stopped_by"] == sig
    tr = trajectory(out / "trajectory.csv")
    assert 0 < len(tr) < len(flight.imu)
    text = (out / "live.csv").read_text()
    assert text.endswith("\n")
    assert len({len(line.split(",")) for line in text.splitlines()}) == 1
    assert rec["trajectory_rows"] == len(tr)
    return out


def check_faults_tolerated(flight, folder: Path, **kw) -> dict:
    """A clean and a ``--drop 0.05 --reorder 0.01`` replay at 5x (``kw``: of
    :func:`replay_into_live`): the faults are counted, nothing is lost unseen, and the
    horizontal RMSE is within 1.5x of the clean stream's. Returns the faulty run's run.json."""
    from slamnav.live.replay import ReplayOptions
    clean_out, _ = replay_into_live(flight, folder / "a", ReplayOptions(speed=5.0), **kw)
    clean = horizontal_rmse(trajectory(clean_out / "trajectory.csv"), flight.truth)
    out, s = replay_into_live(flight, folder / "b", ReplayOptions(speed=5.0, drop=0.05,
                                                                  reorder=0.01, seed=11), **kw)
    rec = run_json(out)
    c = rec["stream_counters"]
    assert s.dropped > 0 and s.reordered > 0
    assert c["imu_received"] + c["gnss_received"] == s.sent
    assert c["reordered"] > 0 and c["imu_gaps"] > 0 and c["imu_samples_missing"] > 0
    faulty = horizontal_rmse(trajectory(out / "trajectory.csv"), flight.truth)
    assert faulty <= 1.5 * clean, (faulty, clean)
    return rec
