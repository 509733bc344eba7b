"""Per-run series: errors, sigmas and NEES of an estimate built with known offsets from the
truth, and the on-disk round trip."""

import numpy as np
import pytest

from slamnav.errors import SlamnavError
from slamnav.estimator import RunDiagnostics, RunResult, TimeSeries
from slamnav.frames import dcm_to_quat, euler_to_dcm, so3_exp
from slamnav.geo import ned_offset_to_lla
from slamnav.fleet.runseries import read_run_series, run_series, write_run_series
from slamnav.types import Trajectory

DP = np.array([1.0, -2.0, 0.5])
DV = np.array([0.1, 0.2, -0.1])
DTH = np.array([0.01, -0.02, 0.03])
SIG = np.array([2.0, 2.0, 3.0, 0.2, 0.2, 0.3, 0.02, 0.02, 0.05])


def _truth(n=1001, rate=100.0):
    t = np.arange(n) / rate
    lat0, lon0 = np.radians(55.0), np.radians(37.0)
    lla = np.column_stack([lat0 + 1e-6 * t, np.full(n, lon0), 300.0 + 2.0 * t])
    vel = np.tile([6.4, 0.0, -2.0], (n, 1))
    R = euler_to_dcm(np.column_stack([0.1 * np.sin(t), np.full(n, 0.05), 0.3 * t]))
    return Trajectory(t=t, lla=lla, vel_n=vel, q_nb=dcm_to_quat(R), label="truth")


def _estimate(truth, with_cov=True):
    lla = ned_offset_to_lla(truth.lla, np.broadcast_to(DP, truth.lla.shape))
    R = so3_exp(DTH) @ euler_to_dcm(np.column_stack([0.1 * np.sin(truth.t),
                                                      np.full(len(truth), 0.05), 0.3 * truth.t]))
    kw = {}
    if with_cov:
        cov_t = truth.t[::2]
        kw = dict(cov_t=cov_t, nav_cov=np.broadcast_to(np.diag(SIG ** 2), (cov_t.size, 9, 9)))
    else:
        kw = dict(pos_sigma_n=np.broadcast_to(SIG[:3], (len(truth), 3)))
    return Trajectory(t=truth.t, lla=lla, vel_n=truth.vel_n + DV, q_nb=dcm_to_quat(R), **kw)


def _result(est, nis=True):
    series = {}
    if nis:
        tn = np.arange(0.0, 10.0, 1.0)
        series["gnss_nis"] = TimeSeries(t=tn, values=np.column_stack([tn + 1, np.full(tn.size, 6)]),
                                        columns=("nis", "dof"))
    return RunResult(estimator="x", trajectory=est, diagnostics=RunDiagnostics(series=series))


def test_errors_sigmas_and_nees_match_the_construction():
    truth = _truth()
    rs = run_series(truth, _result(_estimate(truth)), max_rate_hz=10.0)
    assert rs.t.size == 101
    np.testing.assert_allclose(np.diff(rs.t), 0.1, atol=1e-9)
    e = np.r_[DP, DV, DTH]
    np.testing.assert_allclose(rs.err, np.broadcast_to(e, rs.err.shape), atol=2e-6)
    np.testing.assert_allclose(rs.sigma, np.broadcast_to(SIG, rs.sigma.shape))
    z2 = (e / SIG) ** 2
    np.testing.assert_allclose(rs.nees, z2.sum(), rtol=1e-5)
    np.testing.assert_allclose(rs.nees_pos, z2[:3].sum(), rtol=1e-5)
    np.testing.assert_allclose(rs.nees_vel, z2[3:6].sum(), rtol=1e-5)
    np.testing.assert_allclose(rs.nees_att, z2[6:].sum(), rtol=1e-5)
    np.testing.assert_allclose(rs.nis, np.arange(10) + 1.0)
    assert (rs.nis_dof == 6).all()


def test_without_covariance_the_nees_is_nan_and_sigmas_come_from_the_trajectory():
    truth = _truth()
    rs = run_series(truth, _result(_estimate(truth, with_cov=False), nis=False))
    assert not rs.has_cov
    np.testing.assert_allclose(rs.sigma[:, :3], np.broadcast_to(SIG[:3], (rs.t.size, 3)))
    assert np.isnan(rs.sigma[:, 3:]).all()
    assert rs.nis.size == 0


def test_nis_dimension_from_the_innovation_series():
    """The EKF's layout: NIS alone, plus position/velocity innovations (NaN where unused)."""
    truth = _truth(101)
    tn = np.arange(4) * 0.2
    inn_v = np.array([[0.1, 0.2, 0.3], [np.nan] * 3, [0.1, 0.1, 0.1], [np.nan] * 3])
    res = RunResult(estimator="x", trajectory=_estimate(truth), diagnostics=RunDiagnostics(
        series={"gnss_nis": TimeSeries(t=tn, values=np.array([5.0, 2.0, 7.0, 3.0]),
                                       columns=("nis",)),
                "gnss_innovation_pos": TimeSeries(t=tn, values=np.ones((4, 3))),
                "gnss_innovation_vel": TimeSeries(t=tn, values=inn_v)}))
    rs = run_series(truth, res)
    np.testing.assert_array_equal(rs.nis_dof, [6, 3, 6, 3])
    np.testing.assert_array_equal(rs.nis, [5.0, 2.0, 7.0, 3.0])


def test_nis_without_any_dimension_is_left_out(caplog):
    truth = _truth(101)
    res = RunResult(estimator="x", trajectory=_estimate(truth), diagnostics=RunDiagnostics(
        series={"gnss_nis": TimeSeries(t=np.arange(3.0) * 0.1, values=np.ones(3))}))
    rs = run_series(truth, res)
    assert rs.nis.size == 0 and "NIS left out" in caplog.text
    assert np.isfinite(rs.nees).all()


def test_round_trip_on_disk(tmp_path):
    truth = _truth(201)
    rs = run_series(truth, _result(_estimate(truth)))
    p = write_run_series(rs, tmp_path / "consistency.npz")
    back = read_run_series(p)
    for name in ("t", "err", "sigma", "nees", "nees_att", "nis_t", "nis", "nis_dof"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rs, name))
    (tmp_path / "bad.npz").write_bytes(b"not an npz")
    with pytest.raises(SlamnavError, match="unreadable"):
        read_run_series(tmp_path / "bad.npz")


def test_errors_equal_the_interpolated_full_evaluation():
    """Comparing only the estimate epochs around each evaluation epoch with the truth gives
    the same series as evaluating every epoch (nav_errors) and interpolating, also with
    evaluation epochs between estimate epochs and a gap in the truth."""
    from slamnav.eval.errors import nav_errors
    full_truth = _truth(3001, 100.0)
    truth = full_truth.select(np.r_[0:1200, 1400:3001])  # a 2 s truth gap
    rng = np.random.default_rng(3)
    est = _estimate(full_truth)  # has epochs inside the truth's gap
    lla = est.lla + 1e-7 * rng.normal(size=est.lla.shape)
    cov_t = np.sort(rng.uniform(est.t[0], est.t[-1], 700))  # off the estimate's epochs
    est = Trajectory(t=est.t, lla=lla, vel_n=est.vel_n + 0.1 * rng.normal(size=est.vel_n.shape),
                     q_nb=est.q_nb, cov_t=cov_t,
                     nav_cov=np.broadcast_to(np.diag(SIG ** 2), (cov_t.size, 9, 9)))
    rs = run_series(truth, _result(est), max_rate_hz=25.0)
    full = nav_errors(est, truth)
    E = np.hstack([full.dp_n, full.dv_n, full.dtheta_n])
    expect = np.column_stack([np.interp(rs.t, full.t, E[:, j]) for j in range(9)])
    np.testing.assert_allclose(rs.err, expect, rtol=0, atol=1e-12)
    assert rs.t.size > 100 and full.t.size < len(est)  # the gap's epochs were left out
