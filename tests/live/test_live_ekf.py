"""The live EKF against the offline forward filter, through real loopback UDP sockets."""

from __future__ import annotations

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.ekf.estimator import make_estimator
from slamnav.live.ekf_live import LiveEkf
from slamnav.live.replay import ReplayOptions, log_samples
from slamnav.pipeline import run_log_to_dir

from live_kit import (check_faults_tolerated, horizontal_rmse, interrupted_run, max_differences,
                      replay_into_live, run_json, simulated_log, trajectory)

SPEED = 5.0


@pytest.fixture(scope="module")
def flight():
    return simulated_log()


@pytest.fixture(scope="module")
def offline(flight, tmp_path_factory):
    out = tmp_path_factory.mktemp("offline") / "run"
    run_log_to_dir(flight, "ekf", out, default_config())
    return trajectory(out / "trajectory.csv")


def _live_run(flight, folder, opts: ReplayOptions, *extra):
    return replay_into_live(flight, folder, opts, *extra)


def test_in_process_stepping_equals_run_forward(flight):
    """Sample by sample, the stepper gives the offline forward pass (same float operations)."""
    cfg = default_config()
    ref = make_estimator("ekf").run(flight.without_truth(), cfg).trajectory
    ekf = LiveEkf(cfg, flight.meta)
    rows = []
    for s in log_samples(flight):
        rows += ekf.push(s)
    rows += ekf.finish()
    assert np.array_equal([r.t for r in rows], ref.t)
    nav = np.array([r.nav for r in rows])
    assert np.max(np.abs(nav[:, 0:2] - ref.lla[:, 0:2])) < 1e-14  # rad
    assert np.max(np.abs(nav[:, 2] - ref.lla[:, 2])) < 1e-9
    assert np.max(np.abs(nav[:, 6:10] - ref.q_nb)) < 1e-12
    assert np.max(np.abs(np.array([r.par for r in rows])[:, 0:3] - ref.gyro_bias)) < 1e-15


def test_replay_into_live_equals_offline(flight, offline, tmp_path):
    out, s = _live_run(flight, tmp_path, ReplayOptions(speed=SPEED))
    rec = run_json(out)
    live = trajectory(out / "trajectory.csv")
    assert rec["stopped_by"] == "end of stream"
    assert rec["stream_counters"]["imu_received"] == len(flight.imu)
    assert rec["stream_counters"]["gnss_received"] == len(flight.gnss)
    assert len(live) == len(offline)
    dp, dth = max_differences(live, offline)
    assert dp < 0.5 and dth < 0.05, (dp, dth)
    lat = rec["update_latency"]
    assert lat["count"] > 0 and 0 < lat["median_s"] <= lat["p95_s"] <= lat["max_s"]
    assert (out / "live.csv").read_bytes() == (out / "trajectory.csv").read_bytes()


def test_loss_and_reordering_are_counted_and_tolerated(flight, tmp_path):
    check_faults_tolerated(flight, tmp_path)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_interruption_leaves_complete_outputs(flight, tmp_path, sig):
    interrupted_run(flight, tmp_path, sig)


def test_live_recording_and_published_estimate(flight, tmp_path):
    """--rerun writes the offline blueprint's entities as the run goes; --publish sends the
    estimate, which matches trajectory.csv at the fix times."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "viz"))
    from viz_rrd_tools import entity_paths, scalars
    from slamnav.live.source import open_connection
    from slamnav.viz import paths as P
    from live_kit import free_udp_port as fp
    pub_port = fp()
    rx = open_connection(f"udp://127.0.0.1:{pub_port}")
    rrd = tmp_path / "live.rrd"
    got = []
    import threading
    done = threading.Event()

    def listen():
        while not done.is_set():
            m = rx.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.2)
            if m is not None:
                got.append(m)
    th = threading.Thread(target=listen, daemon=True)
    th.start()
    out, s = _live_run(flight, tmp_path, ReplayOptions(speed=SPEED), "--rerun", str(rrd),
                       "--publish", f"udp://127.0.0.1:{pub_port}")
    done.set()
    th.join()
    rx.close()
    ents = entity_paths(rrd)
    assert "/" + P.traj_vehicle("ekf") in ents and "/" + P.traj_path("ekf") in ents
    t_b, v_b = scalars(rrd, "/" + P.diag_series("ekf", "backlog"))
    assert t_b.size > 0 and np.all(v_b >= 0)
    tr = trajectory(out / "trajectory.csv")
    assert len(got) > 0.8 * len(flight.gnss)  # every fix after the alignment
    t_pub = np.array([m.time_boot_ms / 1e3 for m in got])
    lat_pub = np.array([m.lat * 1e-7 for m in got])
    k = np.searchsorted(tr.t, t_pub - 1e-4)  # the row at the fix's IMU sample (<= 5 ms before)
    k = np.clip(k, 0, len(tr) - 1)
    assert np.max(np.abs(np.degrees(tr.lla[k, 0]) - lat_pub)) < 1e-6  # degE7 rounding: 1 cm


def test_gps_raw_int_stream(flight, offline, tmp_path):
    """The autopilot's usual GNSS message (no vertical velocity: fused as 0 +- 10 m/s): the
    horizontal RMSE stays within 1.5x of the offline run on the full fixes."""
    out, _ = _live_run(flight, tmp_path, ReplayOptions(speed=SPEED, gnss_message="GPS_RAW_INT"))
    rec = run_json(out)
    assert rec["counters"]["gnss_velocity_used"] == rec["counters"]["gnss_used"] > 0
    live = horizontal_rmse(trajectory(out / "trajectory.csv"), flight.truth)
    assert live <= 1.5 * horizontal_rmse(offline, flight.truth), live
