"""Recordings validated headlessly: `rerun rrd verify`, the expected entities, values read back
against the known errors, observation rays against the true landmarks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import viz_rrd_tools as rrd_tools
import eval_synth as synth
from slamnav.errors import SlamnavError
from slamnav.estimator import RunDiagnostics, TimeSeries
from slamnav.frames import euler_to_dcm, quat_to_dcm
from slamnav.geo import lla_to_ned
from slamnav.types import LandmarkObs, LandmarkSensorSpec
from slamnav.viz.recording import rejected_gnss_mask, write_recording
from slamnav.viz.scene import ellipsoids_from_cov, observation_targets_n

SENSOR = LandmarkSensorSpec("range_bearing", R_body_sensor=euler_to_dcm([0.0, -0.5, 0.2]),
                            lever_arm_b=[0.5, 0.0, 0.1])


def range_bearing_obs(truth, lm, epochs):
    """Noise-free range/azimuth/elevation of every landmark at the given truth rows."""
    o = lm.lla[0]
    p_lm = lla_to_ned(lm.lla, o)
    ts, ids, vals = [], [], []
    for i in epochs:
        p_b = lla_to_ned(truth.lla[i], o)
        R_nb = quat_to_dcm(truth.q_nb[i])
        for j, lid in enumerate(lm.landmark_id):
            p_s = SENSOR.R_body_sensor.T @ (R_nb.T @ (p_lm[j] - p_b) - SENSOR.lever_arm_b)
            x, y, z = p_s
            ts.append(truth.t[i])
            ids.append(lid)
            vals.append([np.linalg.norm(p_s), math.atan2(y, x), math.atan2(-z, math.hypot(x, y))])
    return LandmarkObs(SENSOR, np.array(ts), np.array(ids), np.array(vals),
                       np.full((len(ts), 3), 0.1))


@pytest.fixture(scope="module")
def flight():
    rng = np.random.default_rng(4)
    truth = synth.truth_trajectory(60.0, 10.0)
    n = len(truth)
    lm_true, lm_est = synth.landmark_maps(rng, 10)
    gnss_t = np.r_[np.arange(0.0, 20.0, 1.0), np.arange(40.0, 61.0, 1.0)]
    log = synth.make_log(truth, gnss_t=gnss_t, landmarks_truth=lm_true,
                         imu_errors_truth={"gyro_bias_dph": [1.0, 2.0, 3.0],
                                           "accel_bias_mg": [0.1, 0.2, 0.3]})
    log = log.replace(landmarks=(range_bearing_obs(truth, lm_true, range(0, n, 50)),))
    est = synth.offset_estimate(
        truth, dp_n=(3.0, -1.0, 0.5),
        pos_sigma_n=np.full((n, 3), 2.0), vel_sigma_n=np.full((n, 3), 0.1),
        att_sigma=np.full((n, 3), 0.01), gyro_bias=np.full((n, 3), 1e-6),
        accel_bias=np.full((n, 3), 1e-3), cov_t=truth.t[::10],
        nav_cov=np.tile(np.eye(9), (len(truth.t[::10]), 1, 1)))
    rejected = np.zeros(gnss_t.size)
    rejected[[3, 30]] = 1.0
    accepted = np.ones(gnss_t.size)
    accepted[[7]] = 0.0  # the EKF's convention: gnss_gated, column "accepted"
    diag = RunDiagnostics(series={
        "gnss/nis": TimeSeries(gnss_t, rng.chisquare(6, gnss_t.size)),
        "gnss/innovation": TimeSeries(gnss_t, rng.normal(size=(gnss_t.size, 3)),
                                      ("north", "east", "down"), "m"),
        "gnss/rejected": TimeSeries(gnss_t, rejected),
        "gnss_gated": TimeSeries(gnss_t, accepted, ("accepted",)),
        "graph/residual/imu": TimeSeries(truth.t[::20], np.abs(rng.normal(size=31))),
    }, events=((5.0, "eps-mode engaged"),))
    results = {"ekf": synth.result(est, "ekf", landmark_map=lm_est, diagnostics=diag),
               "batch": synth.result(synth.offset_estimate(truth, dp_n=(0.2, 0, 0)), "batch",
                                     extra_trajectories={"forward": est})}
    return log, results


@pytest.fixture(scope="module")
def rrd(flight, tmp_path_factory):
    log, results = flight
    return write_recording(tmp_path_factory.mktemp("rrd") / "run.rrd", log, results)


def test_recording_verifies(rrd):
    out = rrd_tools.verify(rrd)
    assert "1 file verified" in out, out
    assert not list(rrd.parent.glob(".run.rrd.tmp-*"))


def test_verify_detects_garbage(tmp_path):
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording at all" * 10)
    assert "1 file verified" not in rrd_tools.verify(bad)


def test_expected_entities_are_present(rrd):
    ents = rrd_tools.entity_paths(rrd)
    want = {
        "/world", "/world/truth/path", "/world/truth/vehicle", "/world/ekf/path",
        "/world/ekf/vehicle", "/world/batch/path", "/world/batch_forward/path",
        "/world/gnss/fixes", "/world/gnss/rejected", "/world/gnss/outages",
        "/world/landmarks/truth", "/world/landmarks/ekf", "/world/landmarks/ekf/ellipsoids",
        "/world/observations/rays/0",
        "/map/truth", "/map/ekf", "/map/gnss", "/map/landmarks/ekf", "/map/landmarks/truth",
        "/plots/errors/pos/north/ekf", "/plots/errors/pos/north/ekf_3sigma",
        "/plots/errors/att/yaw/batch", "/plots/nees/ekf", "/plots/gnss/available",
        "/plots/diagnostics/ekf/gnss/nis", "/plots/diagnostics/ekf/gnss/innovation",
        "/plots/diagnostics/ekf/graph/residual/imu",
        "/plots/biases/gyro_dph/ekf", "/plots/biases/gyro_dph/truth", "/events/ekf",
        "/events/gnss",
    }
    assert want <= ents, sorted(want - ents)


def test_error_series_hold_the_known_errors(rrd):
    t, v = rrd_tools.scalars(rrd, "/plots/errors/pos/north/ekf")
    assert t.size == 601 and t[-1] == pytest.approx(60.0)
    np.testing.assert_allclose(v[:, 0], 3.0, atol=1e-6)
    t, b = rrd_tools.scalars(rrd, "/plots/errors/pos/north/ekf_3sigma")
    np.testing.assert_allclose(b, np.tile([6.0, -6.0], (t.size, 1)))
    t, nees = rrd_tools.scalars(rrd, "/plots/nees/ekf")
    # identity covariance: NEES = |dp|^2 = 9 + 1 + 0.25
    np.testing.assert_allclose(nees[:, 0], 10.25, atol=1e-5)


def test_biases_are_in_boundary_units(rrd):
    t, g = rrd_tools.scalars(rrd, "/plots/biases/gyro_dph/ekf")
    np.testing.assert_allclose(g, 1e-6 * 180 / math.pi * 3600, rtol=1e-12)
    t, a = rrd_tools.scalars(rrd, "/plots/biases/accel_mg/ekf")
    np.testing.assert_allclose(a, 1e-3 / 9.80665e-3, rtol=1e-12)


def test_rejected_fixes_are_found(flight):
    log, results = flight
    mask = rejected_gnss_mask(log, results)
    assert np.flatnonzero(mask).tolist() == [3, 7, 30]


def test_observation_rays_end_at_the_true_landmarks(flight):
    log, _ = flight
    obs = log.landmarks[0]
    o = log.landmarks_truth.lla[0]
    from slamnav.eval.align import pose_at
    lla, q = pose_at(log.truth, obs.t)
    tgt = observation_targets_n(obs, quat_to_dcm(q), None, lla_to_ned(lla, o))
    lm = lla_to_ned(log.landmarks_truth.lla, o)
    np.testing.assert_allclose(tgt, lm[obs.landmark_id], atol=1e-6)


def test_ellipsoids_reproduce_the_covariance():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5, 3, 3))
    cov = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(3)
    half, q_xyzw = ellipsoids_from_cov(cov, n_sigma=3.0)
    R = quat_to_dcm(q_xyzw[:, [3, 0, 1, 2]])
    back = R @ np.einsum("ki,ij->kij", (half / 3.0) ** 2, np.eye(3)) @ np.swapaxes(R, 1, 2)
    np.testing.assert_allclose(back, cov, rtol=1e-5, atol=1e-6)


def test_positions_are_local_and_float32_safe(rrd):
    strip = rrd_tools.static_column(rrd, "/world/truth/path", "LineStrips3D:strips")[0][0]
    p = np.array(strip, float)
    np.testing.assert_allclose(p[0], 0.0, atol=1e-3)  # the origin is the first true position
    assert np.abs(p).max() < 5000.0


def test_needs_a_sink(flight):
    log, results = flight
    with pytest.raises(SlamnavError):
        write_recording(None, log, results)


def test_spawn_without_display_is_refused_not_hung(flight, monkeypatch):
    log, results = flight
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(SlamnavError, match="no display"):
        write_recording(None, log, results, spawn=True)


def test_blueprint_views_point_at_logged_entities(rrd):
    views = rrd_tools.blueprint_views(rrd)
    kinds = {k for k, _ in views}
    assert {"3D", "Map", "TimeSeries", "TextLog"} <= kinds, kinds
    ents = rrd_tools.entity_paths(rrd)
    for kind, origin in views:
        o = "/" + origin.strip("/")
        assert any(e == o or e.startswith(o + "/") for e in ents), (kind, origin)
    origins = {o for _, o in views}
    # Fig. 1 quantities, a ±3σ grid per estimator, NEES, diagnostics and biases are arranged
    assert {"plots/errors/pos/north", "plots/errors/vel/north", "plots/nees",
            "plots/diagnostics/ekf/gnss/nis", "plots/biases/gyro_dph", "world", "map"} <= origins


def test_blueprint_tab_by_name():
    """A live recording opens on its diagnostics tab (rerun finds only views by name: the tab's
    index is looked up); an unknown tab is refused."""
    from slamnav.viz.recording import build_blueprint
    diag = {"isam2": ["plots/diagnostics/isam2/update_latency"]}
    bp = build_blueprint(["isam2"], {}, diag, has_nees=False, has_biases=True,
                         active_tab="isam2 diagnostics", play_state="following")
    tabs = bp.root_container.contents[1]
    assert tabs.contents[tabs.active_tab].name == "isam2 diagnostics"
    with pytest.raises(ValueError, match="no tab"):
        build_blueprint(["isam2"], {}, diag, has_nees=False, has_biases=True, active_tab="nope")
