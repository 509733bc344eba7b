"""Metrics against independent expectations: known offsets give known RMSEs, errors drawn from a
known covariance give NEES ≈ dof, published χ² quantiles, hand-computed outage and map numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

import eval_synth as synth
from slamnav.errors import SlamnavError
from slamnav.eval.align import interpolate_trajectory
from slamnav.eval.consistency import chi2_interval, fraction_inside
from slamnav.eval.errors import nav_errors
from slamnav.eval.metrics import map_metrics, run_metrics
from slamnav.eval.outage import find_outages
from slamnav.eval.trajectory_metrics import ate, rpe, umeyama_rigid
from slamnav.frames import euler_to_dcm, so3_exp
from slamnav.types import LandmarkMap


@pytest.fixture(scope="module")
def truth():
    return synth.truth_trajectory(60.0, 10.0)


def test_constant_offsets_give_their_rmse(truth):
    est = synth.offset_estimate(truth, dp_n=(3.0, 4.0, 2.0), dv_n=(0.3, 0.0, -0.4),
                                dtheta_n=(0.0, 0.0, math.radians(1.5)))
    m = run_metrics(synth.make_log(truth), synth.result(est))
    assert m["pos_n_rmse_m"] == pytest.approx(3.0, abs=1e-6)
    assert m["pos_e_rmse_m"] == pytest.approx(4.0, abs=1e-6)
    assert m["pos_h_rmse_m"] == pytest.approx(5.0, abs=1e-6)
    assert m["pos_v_rmse_m"] == pytest.approx(2.0, abs=1e-6)
    assert m["vel_rmse_mps"] == pytest.approx(0.5, abs=1e-9)
    # a rotation about the NED down axis is a pure yaw error
    assert m["att_rmse_deg"] == pytest.approx(1.5, abs=1e-9)
    assert m["yaw_rmse_deg"] == pytest.approx(1.5, abs=1e-7)
    assert m["roll_rmse_deg"] == pytest.approx(0.0, abs=1e-7)
    assert m["ate_m"] == pytest.approx(math.sqrt(29.0), abs=1e-5)
    assert m["n_epochs"] == len(truth)
    # Δφ = dn / (M + h): about 3 m / 6.37e6 m in arc seconds
    assert m["dlat_rmse_arcsec"] == pytest.approx(3.0 / 6.37e6 * 206264.8, rel=0.01)


def test_sign_convention_is_estimate_minus_truth(truth):
    est = synth.offset_estimate(truth, dp_n=(2.0, -1.0, 0.5), dv_n=(0.1, 0.2, 0.3))
    e = nav_errors(est, truth)
    np.testing.assert_allclose(e.dp_n.mean(axis=0), [2.0, -1.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(e.dv_n.mean(axis=0), [0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(e.dv_nue.mean(axis=0), [0.1, -0.3, 0.2], atol=1e-12)
    assert e.dlla[0, 2] == pytest.approx(-0.5, abs=1e-9)  # Δh = −Δd


def test_truth_is_interpolated_to_estimate_epochs(truth):
    # estimate epochs in between the truth samples, on the exact (linear) motion: zero error
    t = np.arange(0.05, 59.9, 0.2)
    exact = interpolate_trajectory(truth, t)
    m = run_metrics(synth.make_log(truth), synth.result(exact))
    assert m["pos_h_rmse_m"] < 1e-6 and m["vel_rmse_mps"] < 1e-9
    # attitude is slerped: the yaw oscillation is smooth, so mid-sample errors stay tiny
    assert m["att_rmse_deg"] < 1e-3


def test_epochs_outside_truth_are_dropped(truth):
    longer = synth.truth_trajectory(80.0, 10.0)
    est = synth.offset_estimate(longer, dp_n=(1.0, 0.0, 0.0))
    m = run_metrics(synth.make_log(truth), synth.result(est))
    assert m["n_epochs"] == len(truth)
    assert m["eval_t1_s"] == pytest.approx(60.0)


def test_no_truth_is_refused(truth):
    log = synth.make_log(truth).without_truth()
    with pytest.raises(SlamnavError, match="no truth"):
        run_metrics(log, synth.result(truth))


def test_chi2_interval_matches_published_quantiles():
    # chi-square table: dof 9, 2.5 % and 97.5 % quantiles 2.700 and 19.023; dof 3: 0.216, 9.348
    assert chi2_interval(9) == pytest.approx((2.700, 19.023), abs=1e-3)
    assert chi2_interval(3) == pytest.approx((0.216, 9.348), abs=1e-3)


def test_nees_of_errors_drawn_from_the_covariance(truth):
    rng = np.random.default_rng(7)
    n = len(truth)
    A = rng.normal(size=(9, 9)) * np.r_[[2.0] * 3, [0.1] * 3, [0.01] * 3][:, None]
    P = A @ A.T + np.diag(np.r_[[0.5] * 3, [0.01] * 3, [1e-5] * 3])
    e = rng.multivariate_normal(np.zeros(9), P, size=n)
    est = synth.offset_estimate(truth, dp_n=e[:, :3], dv_n=e[:, 3:6], dtheta_n=e[:, 6:9],
                                cov_t=truth.t, nav_cov=np.tile(P, (n, 1, 1)))
    m = run_metrics(synth.make_log(truth), synth.result(est))
    lo, hi = chi2_interval(9, 0.999, n)
    assert lo < m["nees_mean"] < hi
    assert m["nees_frac_in_95"] == pytest.approx(0.95, abs=0.03)
    # the same errors against a covariance 4x too large: NEES about 9/4
    est4 = est.replace(nav_cov=np.tile(4 * P, (n, 1, 1)))
    m4 = run_metrics(synth.make_log(truth), synth.result(est4))
    assert m4["nees_mean"] == pytest.approx(m["nees_mean"] / 4, rel=1e-9)


def test_fraction_inside_bounds():
    assert fraction_inside(np.array([0.1, 9.0, 30.0, 5.0]), 9) == pytest.approx(0.5)


def test_outage_protocol_on_linear_drift(truth):
    gnss_t = np.r_[np.arange(0.0, 20.0, 1.0), np.arange(40.0, 61.0, 1.0)]
    outs = find_outages(gnss_t, (0.0, 60.0))
    assert outs == [(19.0, 40.0)]
    # horizontal error 0.5 m/s * (t - 19) inside the outage, 0.2 m elsewhere
    drift = np.where((truth.t > 19.0) & (truth.t < 40.0), 0.5 * (truth.t - 19.0), 0.2)
    est = synth.offset_estimate(truth, dp_n=np.column_stack([drift, 0 * drift, 0 * drift]))
    m = run_metrics(synth.make_log(truth, gnss_t=gnss_t), synth.result(est))
    assert m["outage_count"] == 1
    # last epoch strictly inside is t = 39.9 s
    assert m["outage_0_end_h_m"] == pytest.approx(0.5 * 20.9, abs=1e-5)
    assert m["outage_0_max_h_m"] == pytest.approx(0.5 * 20.9, abs=1e-5)
    assert m["outage_max_h_rms_m"] == pytest.approx(0.5 * 20.9, abs=1e-5)


def test_outage_rms_of_maxima_and_trailing_outage():
    t = np.r_[np.arange(0, 10.0), np.arange(30, 40.0), np.arange(70, 80.0)]
    outs = find_outages(t, (0.0, 100.0))
    assert outs == [(9.0, 30.0), (39.0, 70.0), (79.0, 100.0)]
    assert find_outages(np.arange(0, 100.0), (0.0, 100.0)) == []


def test_ate_alignment_and_rpe():
    rng = np.random.default_rng(3)
    p_true = np.cumsum(rng.normal(size=(500, 3)), axis=0)
    R = so3_exp(np.array([0.02, -0.01, 0.3]))
    p_est = p_true @ R.T + np.array([5.0, -3.0, 1.0])
    assert ate(p_est, p_true) > 1.0
    assert ate(p_est, p_true, align=True) == pytest.approx(0.0, abs=1e-9)
    Rf, pf = umeyama_rigid(p_est, p_true)
    np.testing.assert_allclose(Rf, R.T, atol=1e-10)
    # RPE: a velocity error of 0.3 m/s along a straight, level path -> 3 m per 10 s step
    t = np.arange(0, 100.0, 0.5)
    q = np.tile([1.0, 0, 0, 0], (t.size, 1))
    p_t = np.column_stack([10 * t, 0 * t, 0 * t])
    p_e = p_t + np.column_stack([0.3 * t, 0 * t, 0 * t])
    tr, rot, n = rpe(t, p_e, q, p_t, q, 10.0)
    assert tr == pytest.approx(3.0, abs=1e-9) and rot == pytest.approx(0.0, abs=1e-12)
    assert n == t.size - 20


def test_map_metrics_known_offset_and_nearest_neighbour_matching():
    rng = np.random.default_rng(1)
    tru, est = synth.landmark_maps(rng, 25, offset_ned=(1.0, -2.0, 0.5))
    m = map_metrics(est, tru)
    # the offset is applied in the origin's tangent plane, errors are read in each landmark's
    # (landmarks lie up to 700 m apart: the frames differ by ~1e-4 rad -> ~1e-5 m)
    assert m["map_matched"] == 25
    assert m["map_rmse_m"] == pytest.approx(math.sqrt(5.25), abs=1e-4)
    assert m["map_h_rmse_m"] == pytest.approx(math.sqrt(5.0), abs=1e-4)
    # sigmas (1, 2, 0.5) against errors (1, -2, 0.5): each axis contributes 1
    assert m["map_nees_mean"] == pytest.approx(3.0, abs=1e-4)
    # ids the truth does not know are matched to the nearest true landmark
    renum = LandmarkMap(landmark_id=est.landmark_id + 1000, lla=est.lla)
    m2 = map_metrics(renum, tru)
    assert m2["map_matched"] == 25
    assert m2["map_rmse_m"] == pytest.approx(math.sqrt(5.25), abs=1e-4)


def test_bias_scoring(truth):
    n = len(truth)
    true = {"gyro_bias_dph": [1.0, -2.0, 0.5], "accel_bias_mg": [0.3, 0.2, -0.1]}
    dph = math.pi / 180 / 3600
    mg = 9.80665e-3
    gb = np.tile(np.array([1.0, -2.0, 0.5 + 0.3]) * dph, (n, 1))
    ab = np.tile(np.array([0.3 + 0.4, 0.2, -0.1]) * mg, (n, 1))
    est = truth.replace(gyro_bias=gb, accel_bias=ab)
    m = run_metrics(synth.make_log(truth, imu_errors_truth=true), synth.result(est))
    assert m["gyro_bias_err_dph"] == pytest.approx(0.3, abs=1e-9)
    assert m["gyro_bias_err_z_dph"] == pytest.approx(0.3, abs=1e-9)
    assert m["accel_bias_err_mg"] == pytest.approx(0.4, abs=1e-9)


def test_extra_trajectories_are_scored(truth):
    est = synth.offset_estimate(truth, dp_n=(1.0, 0, 0))
    smoothed = synth.offset_estimate(truth, dp_n=(0, 0.5, 0))
    r = synth.result(est, "isam2", extra_trajectories={"smoothed": smoothed})
    m = run_metrics(synth.make_log(truth), r)
    assert m["pos_h_rmse_m"] == pytest.approx(1.0, abs=1e-6)
    assert m["smoothed/pos_h_rmse_m"] == pytest.approx(0.5, abs=1e-6)


def test_roll_pitch_errors_from_euler(truth):
    # a body-frame roll offset of 2 degrees at all epochs
    from slamnav.frames import dcm_to_quat
    R = truth.R_nb @ euler_to_dcm(np.array([math.radians(2.0), 0, 0]))
    est = truth.replace(q_nb=dcm_to_quat(R))
    m = run_metrics(synth.make_log(truth), synth.result(est))
    assert m["roll_rmse_deg"] == pytest.approx(2.0, abs=1e-6)
    assert m["att_rmse_deg"] == pytest.approx(2.0, abs=1e-6)


def test_nees_with_a_singular_covariance_epoch(truth):
    from slamnav.eval.consistency import nees_series
    est = synth.offset_estimate(truth, dp_n=(1.0, 2.0, 0.0), dv_n=(0.5, 0.0, 0.0))
    err = nav_errors(est, truth)
    P = np.tile(np.eye(9), (len(truth), 1, 1))
    P[5, 2, 2] = 0.0  # no down-position variance at one epoch (and no down error there)
    ns = nees_series(err, truth.t, P)
    np.testing.assert_allclose(ns.nees, 1.0 + 4.0 + 0.25, atol=1e-6)
    np.testing.assert_allclose(ns.nees_pos, 5.0, atol=1e-6)


def test_truth_gaps_are_not_bridged(truth):
    # truth missing between 20 s and 30 s: an estimate there cannot be scored
    keep = (truth.t < 20.0) | (truth.t > 30.0)
    holey = truth.select(keep)
    est = synth.offset_estimate(truth, dp_n=(1.0, 0.0, 0.0))
    m = run_metrics(synth.make_log(holey), synth.result(est))
    # the bracketing truth samples are 19.9 s and 30.1 s: the 101 epochs 20.0 ... 30.0 go
    assert m["n_epochs"] == len(truth) - 101
    assert m["pos_h_rmse_m"] == pytest.approx(1.0, abs=1e-6)


def test_level_flight_bias_is_what_the_simulated_imu_reads_in_level_flight():
    """The level-flight effective bias equals the simulator's own measured-minus-ideal output for a
    level, non-rotating body (f_b = (0, 0, -g0)): the simulator's error model, applied by
    ``sim.imu_errors.apply``, is the independent reference."""
    from slamnav import sim
    from slamnav.eval.metrics import level_flight_bias
    from slamnav.sim import imu_errors
    sc = sim.load_scenario(sim.scenario_path("paper_uav"))
    mag = imu_errors.magnitudes(sc.imu)
    drawn = imu_errors.draw(mag, np.random.default_rng(7))
    truth = imu_errors.truth_dict(sc.imu, mag, drawn)
    f_b = np.array([[0.0, 0.0, -9.80665]])
    z = np.zeros((1, 3))
    gyro, accel = imu_errors.apply(z, f_b, drawn, drawn.b_g[None], drawn.b_a[None], z, z)
    g_dph, a_mg = level_flight_bias(truth)
    dph = math.pi / 180 / 3600
    np.testing.assert_allclose(g_dph, gyro[0] / dph, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a_mg, (accel[0] - f_b[0]) / 9.80665e-3, rtol=1e-9, atol=1e-9)
    # the terms matter: the level-flight bias differs from the constant part by more than 0.1 mg
    assert np.max(np.abs(a_mg - np.asarray(truth["accel_bias_mg"]))) > 0.1


def test_bias_scoring_includes_the_in_run_part_of_the_truth(truth):
    """A truth trajectory with a drifting bias (constant + in-run): an estimate that follows the
    total bias scores zero error; one that holds the constant part scores the in-run drift."""
    n = len(truth)
    dph = math.pi / 180 / 3600
    mg = 9.80665e-3
    const = {"gyro_bias_dph": [1.0, -2.0, 0.5], "accel_bias_mg": [0.3, 0.2, -0.1]}
    ramp = np.linspace(0.0, 1.0, n)[:, None]
    g_tot = (np.array(const["gyro_bias_dph"]) + ramp * np.array([0.0, 0.0, 0.4])) * dph
    a_tot = (np.array(const["accel_bias_mg"]) + ramp * np.array([0.2, 0.0, 0.0])) * mg
    tr = truth.replace(gyro_bias=g_tot, accel_bias=a_tot)
    log = synth.make_log(tr, imu_errors_truth=const)
    m = run_metrics(log, synth.result(tr.replace(label="est")))
    assert m["gyro_bias_err_dph"] == pytest.approx(0.0, abs=1e-9)
    assert m["accel_bias_err_mg"] == pytest.approx(0.0, abs=1e-9)
    held = tr.replace(gyro_bias=np.tile(g_tot[0], (n, 1)), accel_bias=np.tile(a_tot[0], (n, 1)))
    m2 = run_metrics(log, synth.result(held))
    tail = ramp[-max(1, n // 10):, 0].mean()
    assert m2["gyro_bias_err_z_dph"] == pytest.approx(-0.4 * tail, rel=1e-6)
    assert m2["accel_bias_err_x_mg"] == pytest.approx(-0.2 * tail, rel=1e-6)
