"""Monte-Carlo averaging against χ² bounds, checked with synthetic runs whose statistics are
known by construction (errors drawn from the covariance the 'filter' claims)."""

import numpy as np
import pytest

from slamnav.errors import SlamnavError
from slamnav.fleet.aggregate import aggregate, epoch_table, mean_chi2_bounds
from slamnav.eval.consistency import nees_quadratic as block_nees
from slamnav.fleet.runseries import RunSeries, thin_epochs


def _runs(rng, n_runs, K, scale=1.0, nis_dof=None):
    """Runs whose errors are drawn from N(0, (scale^2) P) while the filter reports P."""
    t = np.arange(K) * 0.1
    A = rng.normal(size=(9, 9))
    P = A @ A.T + 9 * np.eye(9)
    L = np.linalg.cholesky(P)
    runs = []
    for _ in range(n_runs):
        e = scale * rng.normal(size=(K, 9)) @ L.T
        Ps = np.broadcast_to(P, (K, 9, 9))
        nees = block_nees(e, Ps)
        blocks = [block_nees(e[:, s], Ps[:, s, s]) for s in (slice(0, 3), slice(3, 6), slice(6, 9))]
        if nis_dof is None:
            nis_t, nis, dof = np.zeros(0), np.zeros(0), np.zeros(0, np.int64)
        else:
            nis_t = t[::5]
            dof = np.full(nis_t.size, nis_dof)
            nis = scale ** 2 * rng.chisquare(nis_dof, nis_t.size)
        runs.append(RunSeries(t=t, err=e, sigma=np.sqrt(np.broadcast_to(np.diag(P), (K, 9))),
                              nees=nees, nees_pos=blocks[0], nees_vel=blocks[1],
                              nees_att=blocks[2], nis_t=nis_t, nis=nis, nis_dof=dof))
    return runs, P


def test_mean_chi2_bounds_match_sampled_quantiles():
    rng = np.random.default_rng(1)
    n, d = 20, 9
    means = rng.chisquare(d, size=(200_000, n)).mean(axis=1)
    lo, hi = mean_chi2_bounds(n * d, n, 0.95)
    emp_lo, emp_hi = np.quantile(means, [0.025, 0.975])
    assert lo == pytest.approx(emp_lo, rel=0.01)
    assert hi == pytest.approx(emp_hi, rel=0.01)


def test_block_nees_equals_explicit_inverse():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(5, 4, 4))
    P = A @ np.swapaxes(A, 1, 2) + np.eye(4)
    e = rng.normal(size=(5, 4))
    expect = [ei @ np.linalg.inv(Pi) @ ei for ei, Pi in zip(e, P)]
    np.testing.assert_allclose(block_nees(e, P), expect, rtol=1e-10)


def test_consistent_runs_stay_inside_about_95_percent():
    rng = np.random.default_rng(3)
    runs, P = _runs(rng, 25, 2000, nis_dof=6)
    mc = aggregate("x", runs, probability=0.95)
    assert mc.nees_fraction_inside() == pytest.approx(0.95, abs=0.02)
    for b in ("pos", "vel", "att"):
        assert mc.nees_fraction_inside(b) == pytest.approx(0.95, abs=0.02)
    assert mc.nis_fraction_inside() == pytest.approx(0.95, abs=0.04)
    assert mc.nees_mean() == pytest.approx(9.0, rel=0.02)
    assert mc.nis_mean_normalised() == pytest.approx(1.0, rel=0.03)
    # the RMS error over runs matches the filter's sigma (the data were drawn from P)
    ratio = mc.err_rms / mc.sigma_rms
    assert np.median(ratio) == pytest.approx(1.0, abs=0.03)
    np.testing.assert_allclose(mc.sigma_rms[0], np.sqrt(np.diag(P)))


def test_overconfident_runs_are_flagged():
    rng = np.random.default_rng(4)
    runs, _ = _runs(rng, 10, 500, scale=1.5, nis_dof=3)
    mc = aggregate("x", runs)
    assert mc.nees_mean() == pytest.approx(9 * 1.5 ** 2, rel=0.05)
    assert mc.nees_fraction_inside() < 0.05
    assert mc.nis_fraction_inside() < 0.3


def test_settle_time_excludes_early_epochs():
    rng = np.random.default_rng(5)
    runs, _ = _runs(rng, 10, 400)
    bad = [RunSeries(**{**r.__dict__, "nees": np.where(r.t < 10.0, 1e3, r.nees)}) for r in runs]
    assert aggregate("x", bad, settle_s=0.0).nees_fraction_inside() < 0.8
    assert aggregate("x", bad, settle_s=10.0).nees_fraction_inside() > 0.85


def test_runs_are_matched_on_common_epochs():
    rng = np.random.default_rng(6)
    runs, _ = _runs(rng, 3, 100)
    r0 = runs[0]
    keep = np.arange(10, 100)
    short = RunSeries(**{k: (v[keep] if k in ("t", "err", "sigma", "nees", "nees_pos",
                                               "nees_vel", "nees_att") else v)
                         for k, v in r0.__dict__.items()})
    mc = aggregate("x", [short] + runs[1:])
    np.testing.assert_allclose(mc.t, r0.t[keep])
    expect = (short.nees + runs[1].nees[keep] + runs[2].nees[keep]) / 3
    np.testing.assert_allclose(mc.anees, expect)


def test_variable_nis_dimension_uses_summed_dof():
    rng = np.random.default_rng(7)
    runs, _ = _runs(rng, 2, 50, nis_dof=3)
    runs[1] = RunSeries(**{**runs[1].__dict__, "nis_dof": np.full(runs[1].nis_t.size, 6)})
    mc = aggregate("x", runs)
    lo, hi = mean_chi2_bounds(9, 2)
    assert mc.nis_lo[0] == pytest.approx(lo) and mc.nis_hi[0] == pytest.approx(hi)


def test_no_common_epoch_is_an_error():
    rng = np.random.default_rng(8)
    runs, _ = _runs(rng, 2, 20)
    shifted = RunSeries(**{**runs[1].__dict__, "t": runs[1].t + 1000.0})
    with pytest.raises(SlamnavError, match="share no evaluation epoch"):
        aggregate("x", [runs[0], shifted])
    with pytest.raises(SlamnavError, match="no finished run"):
        aggregate("x", [])


def test_epoch_table_units():
    rng = np.random.default_rng(9)
    runs, _ = _runs(rng, 4, 30)
    mc = aggregate("x", runs)
    cols, data = epoch_table(mc)
    assert data.shape == (30, len(cols))
    j = cols.index("rms_dth_d_deg")
    np.testing.assert_allclose(data[:, j], np.degrees(mc.err_rms[:, 8]))
    np.testing.assert_allclose(data[:, cols.index("mean_dp_n_m")], mc.err_mean[:, 0])


def test_thin_epochs_keeps_one_per_bin():
    t = np.arange(0, 10, 0.005)  # 200 Hz
    idx = thin_epochs(t, 10.0)
    assert idx.size == 100
    np.testing.assert_allclose(np.diff(t[idx]), 0.1, atol=1e-9)
    assert thin_epochs(t, 0).size == t.size


def test_plot_lines_break_across_outages():
    from slamnav.fleet.plots import _broken
    t = np.r_[np.arange(0, 10, 0.2), np.arange(70, 80, 0.2)]
    tb, yb = _broken(t, np.ones_like(t))
    assert tb.size == t.size + 1 and np.isnan(yb).sum() == 1
    assert np.isnan(tb[50]) and tb[51] == pytest.approx(70.0)


def test_streaming_sums_equal_the_stacked_statistics():
    """The accumulator (runs folded in one at a time, in any order, with different epoch
    sets) gives the statistics computed directly on the stacked common epochs."""
    from slamnav.fleet.aggregate import McAccumulator
    rng = np.random.default_rng(11)
    runs, _ = _runs(rng, 6, 300, nis_dof=3)
    cut = [RunSeries(**{k: (v[5 * i:300 - 3 * i] if k in ("t", "err", "sigma", "nees",
                                                              "nees_pos", "nees_vel", "nees_att")
                            else v) for k, v in r.__dict__.items()}) for i, r in enumerate(runs)]
    cut = [RunSeries(**{**r.__dict__, "sigma": r.sigma * (1 + 0.1 * i)}) for i, r in enumerate(cut)]
    acc = McAccumulator("x")
    for i in (3, 0, 5, 1, 4, 2):
        acc.add(cut[i])
    mc = acc.result(settle_s=1.0)
    common = np.arange(25, 285)  # 5*5 .. 300-3*5
    t = runs[0].t[common]
    E = np.stack([r.err[common] for r in runs])
    S = np.stack([c.sigma[common - 5 * i] for i, c in enumerate(cut)])
    np.testing.assert_allclose(mc.t, t)
    np.testing.assert_allclose(mc.err_mean, E.mean(0), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(mc.err_std, E.std(0, ddof=1), rtol=1e-10)
    np.testing.assert_allclose(mc.err_rms, np.sqrt((E ** 2).mean(0)), rtol=1e-12)
    np.testing.assert_allclose(mc.sigma_rms, np.sqrt((S ** 2).mean(0)), rtol=1e-12)
    np.testing.assert_allclose(mc.anees, np.mean([r.nees[common] for r in runs], 0), rtol=1e-12)
    np.testing.assert_allclose(mc.anees_blocks["att"],
                               np.mean([r.nees_att[common] for r in runs], 0), rtol=1e-12)
    np.testing.assert_allclose(mc.anis, np.mean([r.nis for r in runs], 0), rtol=1e-12)
    assert mc.n_runs == 6 and mc.settle_s == 1.0 and acc.t_max == pytest.approx(runs[0].t[299])  # run 0 is uncut
