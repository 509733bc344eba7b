"""Live ``isam2`` / ``fixed-lag`` against the offline runs' causal outputs: in process sample by
sample, and through real loopback UDP sockets (``slamnav replay`` at 5x into ``slamnav live``)."""

from __future__ import annotations

import dataclasses
import time
from types import SimpleNamespace

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from slamnav import geo
from slamnav.config import default_config
from slamnav.errors import ConfigError
from slamnav.frames import attitude_error_n, quat_to_dcm
from slamnav.graph.estimator import make_estimator
from slamnav.io.run_dir import extra_trajectory_file
from slamnav.live.graph_live import LiveGraph
from slamnav.live.live_csv import LiveCsv
from slamnav.live.mavlink_codec import decode, encode_gps_input, encode_imu
from slamnav.live.record import LiveStats
from slamnav.live.runner import LiveOptions, _process, _Sinks
from slamnav.live.samples import Arrival, ImuSample
from slamnav.live.replay import ReplayOptions, log_samples
from slamnav.pipeline import run_log_to_dir

from live_kit import (check_faults_tolerated, horizontal_rmse, interrupted_run, max_differences,
                      replay_into_live, run_json, simulated_log, trajectory)

SPEED = 5.0
NAMES = ("isam2", "fixed-lag")
#: live against offline causal output: issue 16's bars (m, deg)
POSITION_TOLERANCE_M, ATTITUDE_TOLERANCE_DEG = 0.5, 0.05
#: the file of each estimator's causal output in an offline run folder
CAUSAL = {"isam2": "trajectory.csv", "fixed-lag": extra_trajectory_file("causal")}


@pytest.fixture(scope="module")
def flight():
    return simulated_log()


@pytest.fixture(scope="module")
def offline(flight, tmp_path_factory):
    out = {}
    for name in NAMES:
        d = tmp_path_factory.mktemp("offline") / name
        run_log_to_dir(flight, name, d, default_config())
        out[name] = trajectory(d / CAUSAL[name])
    return out


def _live_run(flight, folder, name, opts: ReplayOptions, behind_s: float = 0.0):
    """A replay into ``slamnav live``; by default relinearisation is never skipped (the
    comparisons are of the estimators; a loaded test machine must not change them), see
    :func:`test_falling_behind_skips_relinearisation`."""
    return replay_into_live(flight, folder, opts, estimator=name, behind_s=behind_s)


def _with_outage(log, t0: float, t1: float):
    g = log.gnss
    return dataclasses.replace(log, gnss=g.select((g.t < t0) | (g.t > t1)))


def _offline_causal(flight, name):
    r = make_estimator(name).run(flight.without_truth(), default_config())
    return r, (r.trajectory if name == "isam2" else r.extra_trajectories["causal"])


def _stepped(flight, name, samples):
    """The live graph fed ``samples`` one by one, as the runner does; (its rows, itself)."""
    lg = LiveGraph(default_config(), flight.meta, name)
    rows = []
    for s in samples:
        rows += lg.push(s)
        rows += lg.idle()  # the runner asks after each arrival
    rows += lg.finish()
    return rows, lg


def _through_mavlink(samples):
    """Each sample packed into the message ``slamnav replay`` sends and parsed back by
    pymavlink: the stream's float32 / degE7 / microsecond values, without a socket."""
    link = mav.MAVLink(None)
    for s in samples:
        msg = encode_imu(s) if isinstance(s, ImuSample) else encode_gps_input(s)
        yield decode(link.decode(bytearray(msg.pack(link))))


@pytest.mark.parametrize("outage", [False, True])
@pytest.mark.parametrize("name", NAMES)
def test_in_process_stepping_equals_offline_causal(flight, name, outage):
    """Sample by sample, the live keyframes and the stepper give the offline causal output;
    with a 6 s GNSS outage too (the outage keyframes are placed on the offline grid)."""
    if outage:
        flight = _with_outage(flight, 12.0, 18.0)
    r, ref = _offline_causal(flight, name)
    rows, lg = _stepped(flight, name, log_samples(flight))
    assert np.array_equal([x.t for x in rows], ref.t)
    nav = np.array([x.nav for x in rows])
    assert np.max(np.abs(nav[:, 0:2] - ref.lla[:, 0:2])) < 1e-12  # rad: 6 µm
    assert np.max(np.abs(nav[:, 2] - ref.lla[:, 2])) < 1e-6
    assert np.max(np.abs(np.abs(np.sum(nav[:, 6:10] * ref.q_nb, axis=1)) - 1.0)) < 1e-10
    assert np.max(np.abs(np.array([x.par for x in rows])[:, 0:3] - ref.gyro_bias)) < 1e-9
    assert lg.record_fields()["counters"]["keyframes"] == r.diagnostics.counters["keyframes"]


@pytest.mark.parametrize("name", NAMES)
def test_stream_rounding_does_not_move_the_causal_estimate(flight, name):
    """The samples rounded as the MAVLink messages carry them (relative changes of 1e-7, 1 cm
    in latitude/longitude) move the causal estimate by less than issue 16's bars: the estimate
    is a smooth function of its inputs, not of which relinearisation decisions round-off flips
    (isam2 with its relinearisation check on stale wildfire deltas: 0.45 deg, docs/graph.md
    "Solvers")."""
    dp, dth, _ = _rounding_differences(flight, name)
    assert dp < 0.1 * POSITION_TOLERANCE_M and dth < ATTITUDE_TOLERANCE_DEG, (dp, dth)


def _rounding_differences(flight, name):
    """(max position m, max attitude deg) differences between the causal estimate of the
    samples rounded as MAVLink carries them and the offline causal output; the live graph."""
    _, ref = _offline_causal(flight, name)
    rows, lg = _stepped(flight, name, _through_mavlink(log_samples(flight)))
    t = np.array([x.t for x in rows])
    i = np.searchsorted(ref.t, t).clip(0, len(ref.t) - 1)
    same = np.abs(ref.t[i] - t) < 1e-6
    assert same.mean() > 0.99
    nav = np.array([x.nav for x in rows])[same]
    dp = geo.lla_diff_to_ned(nav[:, 0:3], ref.lla[i[same]])
    dth = attitude_error_n(quat_to_dcm(nav[:, 6:10]), quat_to_dcm(ref.q_nb[i[same]]))
    return (float(np.max(np.linalg.norm(dp, axis=1))),
            float(np.degrees(np.max(np.linalg.norm(dth, axis=1)))), lg)


def test_stream_rounding_through_the_heading_gate():
    """Over 90 s of paper_uav the heading becomes observed (its first turn) and the newest
    keyframes' full relinearisation stops (its gate, docs/graph.md "Solvers"): the rounded
    stream still moves the causal estimate by less than issue 16's bars, before and after."""
    dp, dth, lg = _rounding_differences(simulated_log(90.0), "isam2")
    rr = lg.st.solver.recent
    checks = rr.calls // rr.skip
    assert rr.heading_sigma_rad < rr.heading_sigma_max_rad and 0 < rr.extra < checks - 5
    assert dp < 0.1 * POSITION_TOLERANCE_M and dth < ATTITUDE_TOLERANCE_DEG, (dp, dth)


@pytest.mark.parametrize("shift_s", [0.0, 0.002])
def test_every_fix_keyframe_has_its_latency(flight, tmp_path, shift_s):
    """Each fix that becomes a keyframe after the start is published and its latency counted
    once: at its own push, or (fix times between IMU samples: ``shift_s``) at the IMU sample
    that completes the keyframe."""
    g = flight.gnss
    fl = dataclasses.replace(flight, gnss=dataclasses.replace(g, t=g.t + shift_s))
    lg, stats = LiveGraph(default_config(), fl.meta, "isam2"), LiveStats()
    sinks = _Sinks(LiveCsv(tmp_path / "live.csv", lg.sig_cols, 0.0, "isam2"), LiveOptions(),
                   SimpleNamespace(recording=None))
    n_start, waited = None, 0
    for s in log_samples(fl):
        _process(Arrival(s, time.monotonic()), lg, sinks, stats)
        waited += lg.waiting
        if lg.aligned and n_start is None:  # the start buffer's keyframes have no latency
            n_start = lg.problem.counters["gnss_factors"]
    sinks.close()
    if shift_s > 0:  # every fix keyframe waited (the last one may still wait: no finish)
        assert waited == len(stats.latencies_s) + lg.waiting
    assert len(stats.latencies_s) == lg.problem.counters["gnss_factors"] - n_start > 50


@pytest.mark.parametrize("setting", ["unmodelled_imu_errors", "estimate_imu_scale_misalignment"])
def test_settings_not_available_live_are_refused(flight, setting):
    cfg = default_config()
    cfg = dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, **{setting: True}))
    with pytest.raises(ConfigError, match=setting):
        LiveGraph(cfg, flight.meta, "isam2")


@pytest.mark.parametrize("name", NAMES)
def test_replay_into_live_equals_offline(flight, offline, tmp_path, name):
    out, s = _live_run(flight, tmp_path, name, ReplayOptions(speed=SPEED))
    rec = run_json(out)
    live = trajectory(out / "trajectory.csv")
    assert rec["estimator"] == name and rec["stopped_by"] == "end of stream"
    assert rec["stream_counters"]["imu_received"] == len(flight.imu)
    assert rec["stream_counters"]["gnss_received"] == len(flight.gnss)
    assert len(live) > 0.95 * len(offline[name])
    dp, dth = max_differences(live, offline[name])
    assert dp < POSITION_TOLERANCE_M and dth < ATTITUDE_TOLERANCE_DEG, (dp, dth)
    lat = rec["update_latency"]
    assert lat["count"] > 0 and 0 < lat["median_s"] <= lat["p95_s"] <= lat["max_s"]
    st = rec["update_latency_stages"]
    assert all(st[k]["count"] == lat["count"] for k in ("queued", "reorder", "estimate"))
    # a fix waits for a sample one reorder window (20 ms of stream time) newer: at 5x, 4 ms
    # of wall time less at most one IMU period
    assert st["reorder"]["median_s"] >= (0.02 - 0.005) / SPEED
    assert rec["counters"]["relinearizations_skipped"] == 0
    assert (out / "live.csv").read_bytes() == (out / "trajectory.csv").read_bytes()


@pytest.mark.parametrize("name", NAMES)
def test_loss_and_reordering_are_counted_and_tolerated(flight, tmp_path, name):
    check_faults_tolerated(flight, tmp_path, estimator=name, behind_s=0.0)


@pytest.mark.parametrize("name", NAMES)
def test_interruption_leaves_complete_outputs(flight, tmp_path, name):
    interrupted_run(flight, tmp_path, "SIGINT", estimator=name)


def test_falling_behind_skips_relinearisation(flight, tmp_path):
    """With a backlog threshold below the reorder buffer's own wait every isam2 update counts
    as behind: relinearisation is skipped (all but the newest keyframes held at their
    linearisation point), counted, no sample is lost, and the estimate stays usable."""
    clean = horizontal_rmse(trajectory(_live_run(flight, tmp_path / "a", "isam2",
                                                 ReplayOptions(speed=SPEED))[0] / "trajectory.csv"),
                            flight.truth)
    out, s = _live_run(flight, tmp_path / "b", "isam2", ReplayOptions(speed=SPEED), behind_s=1e-6)
    rec = run_json(out)
    assert rec["counters"]["relinearizations_skipped"] >= 0.7 * rec["counters"]["keyframes"]
    assert rec["stream_counters"]["imu_received"] == len(flight.imu)
    behind = horizontal_rmse(trajectory(out / "trajectory.csv"), flight.truth)
    assert behind <= 1.5 * clean, (behind, clean)
