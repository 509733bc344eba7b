"""The EKF on simulated flights: noiseless accuracy, outage coasting, RTS, covariance health,
the paper's convergence claims (reduced), and hostile input."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ekf_simkit import nav_errors, paper_log, truth_init_config
from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.estimator import REGISTRY, get_estimator
from slamnav.types import GnssFixes


def _finite(traj):
    for f in ("lla", "vel_n", "q_nb", "pos_sigma_n", "vel_sigma_n", "att_sigma", "gyro_bias",
              "accel_bias", "gyro_bias_sigma", "accel_bias_sigma", "nav_cov"):
        v = getattr(traj, f)
        assert v is not None and np.isfinite(v).all(), f


def test_registry_and_api():
    assert REGISTRY["ekf"] == "slamnav.ekf.estimator:make_estimator"
    est = get_estimator("ekf-rts")
    assert est.name == "ekf-rts"


def test_noiseless_flight_near_zero_error():
    """Perfect IMU and near-noiseless GNSS (1.5 cm, 0.5 mm/s; the filter floors the sigmas at
    2 cm and 2 cm/s), initial state from the truth: it stays at the truth through the climb
    and the turns."""
    log = paper_log(seed=3, duration_s=90.0, perfect=True, gnss_sigma_scale=0.01)
    res = make_estimator("ekf").run(log.without_truth(), truth_init_config(log))
    dp, dv, da = nav_errors(res.trajectory, log.truth)
    assert np.abs(dp).max() < 0.03
    assert np.abs(dv).max() < 0.01
    settled = res.trajectory.t > 10.0  # after the initial 0.05 deg attitude sigma has settled
    assert np.degrees(np.abs(da[settled, :2]).max()) < 0.005  # tilt
    # heading is weakly observable between manoeuvres: inside its sigma, and small
    yaw_sig = res.trajectory.att_sigma[settled, 2]
    assert np.all(np.abs(da[settled, 2]) < 3 * yaw_sig) and np.degrees(np.abs(da[:, 2]).max()) < 0.05
    assert res.diagnostics.counters["gnss_rejected"] == 0


@pytest.fixture(scope="module")
def paper_runs():
    log = paper_log(seed=11)
    res = make_estimator("ekf-rts").run(log.without_truth(), SlamnavConfig())
    return log, res


def test_forward_only_run_is_the_smoothers_forward_pass(paper_runs):
    """``ekf`` keeps no smoother stacks (run_forward(smoother=False)): its trajectory, sigmas,
    biases and navigation covariances are exactly those of ekf-rts's forward pass."""
    log, res = paper_runs
    tr = make_estimator("ekf").run(log.without_truth(), SlamnavConfig()).trajectory
    fwd = res.extra_trajectories["forward"]
    for name in ("t", "lla", "vel_n", "q_nb", "pos_sigma_n", "att_sigma", "gyro_bias",
                 "accel_bias_sigma", "cov_t", "nav_cov"):
        assert np.array_equal(getattr(tr, name), getattr(fwd, name)), name


def test_outputs_complete_and_finite(paper_runs):
    log, res = paper_runs
    tr, fwd = res.trajectory, res.extra_trajectories["forward"]
    for traj in (tr, fwd):
        _finite(traj)
        assert traj.t.size == log.imu.t.size  # every IMU sample (the log starts with a fix)
        assert np.all(np.diff(traj.cov_t) > 0.99) and np.all(np.diff(traj.cov_t) < 1.01)
        for P in traj.nav_cov[::10]:
            assert np.allclose(P, P.T) and np.linalg.eigvalsh(P).min() > 0
    d = res.diagnostics
    for name in ("gnss_nis", "gnss_innovation_pos", "gnss_innovation_vel", "gnss_gated", "eps_mode"):
        assert name in d.series
    assert d.series["gnss_innovation_pos"].values.shape[1] == 3
    assert d.counters["gnss_used"] + d.counters["gnss_rejected"] == len(log.gnss)
    assert d.values["n_states"] == 25 and d.values["n_noise_inputs"] == 21
    assert d.values["n_consider_states"] == 6  # the gyro non-orthogonality (Schmidt)


def test_paper_claims_reduced(paper_runs):
    """The paper: coordinates and velocity at GNSS level within seconds; the instrument errors
    settle (the gyro-bias estimate's sigma has shrunk and it has stopped moving by ~140 s)."""
    log, res = paper_runs
    tr = res.extra_trajectories["forward"]
    dp, dv, _ = nav_errors(tr, log.truth)
    after = tr.t >= 5.0
    sig_gnss = np.array([1.5, 1.5, 3.0])
    assert np.all(np.abs(dp[after & (tr.t < 200)]) < 3 * sig_gnss)
    assert np.all(np.abs(dv[after & (tr.t < 200), :2]) < 0.2)
    k140, k190 = np.searchsorted(tr.t, [140.0, 190.0])
    drift = np.degrees(np.abs(tr.gyro_bias[k190] - tr.gyro_bias[k140])) * 3600
    # deg/h, against a 1 deg/h prior; the vertical gyro (heading channel) is the least observable
    assert np.all(drift[:2] < 0.3) and drift[2] < 1.0
    # the horizontal gyro drifts become observable (their sigma shrinks); the vertical one
    # only weakly in this mostly level flight
    assert np.all(tr.gyro_bias_sigma[k140, :2] < 0.8 * tr.gyro_bias_sigma[0, :2])


def test_outage_coasting_and_rts(paper_runs):
    """Through the 60 s GNSS outage the forward filter coasts (sigma grows, no fixes used) and
    the RTS smoother's error is several times smaller and inside its own sigma."""
    log, res = paper_runs
    fwd, sm = res.extra_trajectories["forward"], res.trajectory
    inside = (fwd.t > 200.0) & (fwd.t < 260.0)
    assert not np.any((log.gnss.t > 200.5) & (log.gnss.t < 259.5))
    dpf = np.hypot(*nav_errors(fwd, log.truth)[0][:, :2].T)
    dps = np.hypot(*nav_errors(sm, log.truth)[0][:, :2].T)
    assert fwd.pos_sigma_n[inside][-1, 0] > 5 * fwd.pos_sigma_n[inside][0, 0]
    assert dps[inside].max() < 0.5 * dpf[inside].max()
    assert np.all(dps[inside] < 3 * np.hypot(sm.pos_sigma_n[inside, 0], sm.pos_sigma_n[inside, 1]) + 0.2)
    assert sm.pos_sigma_n[inside].max() < fwd.pos_sigma_n[inside].max()


def _hostile_log(log):
    """The log's raw arrays with NaN/Inf samples, a sample going backwards, duplicates, a
    0.5 s gap, GNSS outliers (500 m) and float/single-quality fixes; duck-typed, since a
    FlightLog refuses such data at construction."""
    t = log.imu.t.copy()
    g = log.imu.gyro.copy()
    a = log.imu.accel.copy()
    g[1000, 1] = np.nan
    a[2000, 2] = np.inf
    g[2500] = np.nan
    gap = (t > 30.0) & (t < 30.5)
    keep = ~gap
    t, g, a = t[keep], g[keep], a[keep]
    t = np.insert(t, 4000, t[3990])  # goes backwards
    g = np.insert(g, 4000, g[3990], axis=0)
    a = np.insert(a, 4000, a[3990], axis=0)
    for k in (5000, 6000, 7000):  # duplicates
        t = np.insert(t, k, t[k])
        g = np.insert(g, k, g[k], axis=0)
        a = np.insert(a, k, a[k], axis=0)
    imu = SimpleNamespace(t=t, gyro=g, accel=a)
    gn = log.gnss
    lla = gn.lla.copy()
    for j in (100, 250, 400):
        lla[j] = geo.ned_offset_to_lla(lla[j], [500.0, -300.0, 50.0])
    q = gn.quality.copy()
    q[150:200] = 2
    q[300:320] = 5
    gnss = GnssFixes(gn.t, lla, gn.pos_sigma_n, gn.vel_n, gn.vel_sigma_n, q)
    return SimpleNamespace(meta=log.meta, imu=imu, gnss=gnss)


def test_hostile_input_counted_and_survived():
    log = paper_log(seed=5, duration_s=120.0)
    bad = _hostile_log(log)
    res = make_estimator("ekf-rts").run(bad, SlamnavConfig())
    c = res.diagnostics.counters
    assert c["imu_nonfinite_dropped"] == 3
    assert c["imu_backwards_dropped"] == 1
    assert c["imu_duplicates_dropped"] == 3
    assert c["imu_gaps"] == 1
    assert c["gnss_rejected"] >= 3
    gated = res.diagnostics.series["gnss_gated"]
    for j in (100, 250, 400):
        k = np.searchsorted(gated.t, log.gnss.t[j])
        assert gated.values[k] == 0.0
    _finite(res.trajectory)
    _finite(res.extra_trajectories["forward"])
    dp, _, _ = nav_errors(res.trajectory, log.truth)
    assert np.abs(dp[:, :2]).max() < 10.0  # outliers did not pull the solution


def test_position_only_fixes_and_layout_presets():
    log = paper_log(seed=6, duration_s=60.0)
    gn = log.gnss
    vel = gn.vel_n.copy()
    vs = gn.vel_sigma_n.copy()
    vel[::2] = np.nan
    vs[::2] = np.nan
    log2 = log.replace(gnss=GnssFixes(gn.t, gn.lla, gn.pos_sigma_n, vel, vs, gn.quality))
    for states, n in (("ins15", 15), ("kfgins21", 21), ("paper25a", 25)):
        cfg = SlamnavConfig(ekf=EkfConfig(states=states))
        res = make_estimator("ekf").run(log2.without_truth(), cfg)
        c = res.diagnostics.counters
        assert res.diagnostics.values["n_states"] == n
        assert c["gnss_position_only"] >= len(gn) // 2 - c["gnss_rejected"]
        assert c["gnss_velocity_used"] > 0
        dp, dv, _ = nav_errors(res.trajectory, log.truth)
        assert np.abs(dp[res.trajectory.t > 10]).max() < 6.0


def test_short_monte_carlo_nees():
    """A small Monte-Carlo (6 flights, 120 s): the run-averaged NEES of the position and
    velocity errors is of the order of its dimension (the full >= 50-run check, all 9 states,
    is scripts/ekf_montecarlo.py)."""
    vals = []
    for seed in range(6):
        log = paper_log(seed=100 + seed, duration_s=120.0)
        tr = make_estimator("ekf").run(log.without_truth(), SlamnavConfig()).trajectory
        k = np.searchsorted(log.truth.t, tr.cov_t)
        kt = np.searchsorted(tr.t, tr.cov_t)
        e = np.concatenate([geo.lla_diff_to_ned(tr.lla[kt], log.truth.lla[k]),
                            tr.vel_n[kt] - log.truth.vel_n[k]], axis=1)
        P = tr.nav_cov[:, :6, :6]
        nees = np.einsum("ni,ni->n", e, np.linalg.solve(P, e[..., None])[..., 0])
        vals.append(nees[tr.cov_t >= 30.0])
    m = np.mean(vals)
    assert 6 * 0.5 < m < 6 * 1.6


def test_eps_guard_engages_on_inconsistent_gnss_and_is_recorded():
    """GNSS errors 5x their stated sigma for 40 s (a receiver that is over-confident): the
    windowed NIS leaves its chi-square bound, the guard engages, and it is recorded in the
    counters, the events and the eps_mode series; with the guard off nothing is recorded."""
    log = paper_log(seed=8, duration_s=120.0)
    gn = log.gnss
    rng = np.random.default_rng(4)
    bad = (gn.t > 40.0) & (gn.t < 80.0)
    off = rng.normal(size=(len(gn), 3)) * gn.pos_sigma_n * 4.0 * bad[:, None]
    lla = geo.ned_offset_to_lla(gn.lla, off)
    log2 = log.replace(gnss=GnssFixes(gn.t, lla, gn.pos_sigma_n, gn.vel_n, gn.vel_sigma_n, gn.quality))
    res = make_estimator("ekf").run(log2.without_truth(), SlamnavConfig())
    d = res.diagnostics
    assert d.counters["eps_mode_engagements"] >= 1
    times = [t for t, e in d.events if e.startswith("eps-mode engaged")]
    # engaged during the bad period (and possibly while recovering after it), never before
    assert sum(40.0 < t < 90.0 for t in times) >= 3 and min(times) > 40.0
    eps = d.series["eps_mode"]
    assert eps.values[(eps.t > 40) & (eps.t < 90)].max() == 1.0 and eps.values[eps.t < 40].max() == 0.0
    _finite(res.trajectory)
    off_res = make_estimator("ekf").run(log2.without_truth(), SlamnavConfig(ekf=EkfConfig(eps_mode=False)))
    assert off_res.diagnostics.counters["eps_mode_engagements"] == 0
