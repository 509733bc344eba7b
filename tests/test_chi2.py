"""slamnav.chi2 against published chi-square tables and against scipy.stats."""

import math

import pytest
from scipy.stats import chi2 as scipy_chi2

from slamnav.chi2 import chi2_cdf, chi2_ppf, chi2_sf, gamma_p

# Upper-tail critical values chi2_{1-p}(dof), as printed (3 decimals) in the NIST/SEMATECH
# e-Handbook of Statistical Methods, table 1.3.6.7.4, and Abramowitz & Stegun table 26.8.
TABLE = [  # (dof, p = P(X <= x), x)
    (1, 0.90, 2.706), (1, 0.95, 3.841), (1, 0.99, 6.635), (1, 0.999, 10.828),
    (2, 0.95, 5.991), (3, 0.95, 7.815), (3, 0.99, 11.345), (6, 0.95, 12.592),
    (6, 0.99, 16.812), (10, 0.95, 18.307), (10, 0.999, 29.588), (30, 0.95, 43.773),
    (100, 0.95, 124.342), (100, 0.99, 135.807),
    (1, 0.05, 0.004), (3, 0.05, 0.352), (6, 0.01, 0.872), (10, 0.025, 3.247),
    (100, 0.05, 77.929),
]


@pytest.mark.parametrize("dof,p,x", TABLE)
def test_quantile_matches_the_printed_table(dof, p, x):
    assert chi2_ppf(p, dof) == pytest.approx(x, abs=5e-4)


@pytest.mark.parametrize("dof", [0.5, 1, 2, 3, 6, 9, 25, 100, 1000, 30000])
@pytest.mark.parametrize("p", [1e-12, 1e-4, 0.025, 0.5, 0.95, 0.9999, 1 - 1e-9])
def test_quantile_matches_scipy_to_full_precision(dof, p):
    assert chi2_ppf(p, dof) == pytest.approx(scipy_chi2.ppf(p, dof), rel=1e-11)


@pytest.mark.parametrize("dof", [1, 3, 6, 40, 5000])
@pytest.mark.parametrize("x_over_dof", [0.01, 0.3, 1.0, 2.0, 6.0])
def test_cdf_and_sf_match_scipy(dof, x_over_dof):
    x = x_over_dof * dof
    assert chi2_cdf(x, dof) == pytest.approx(scipy_chi2.cdf(x, dof), rel=1e-11, abs=1e-300)
    assert chi2_sf(x, dof) == pytest.approx(scipy_chi2.sf(x, dof), rel=1e-11, abs=1e-300)


def test_closed_forms():
    # 2 dof: the exponential distribution, P = 1 - exp(-x/2); P(1, x) = 1 - exp(-x)
    for x in (0.1, 1.0, 7.0):
        assert chi2_cdf(x, 2) == pytest.approx(-math.expm1(-x / 2), rel=1e-14)
        assert gamma_p(1.0, x) == pytest.approx(-math.expm1(-x), rel=1e-14)
    # 1 dof: P(X <= x) = erf(sqrt(x/2))
    assert chi2_cdf(2.0, 1) == pytest.approx(math.erf(1.0), rel=1e-14)
    assert chi2_ppf(math.erf(1.0), 1) == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("p,dof", [(0.0, 3), (1.0, 3), (-0.1, 3), (0.5, 0), (0.5, float("nan"))])
def test_bad_arguments_are_refused(p, dof):
    with pytest.raises(ValueError):
        chi2_ppf(p, dof)


def test_the_run_path_does_not_import_scipy_stats():
    """scipy.stats costs 1-3 s to import (issue 13): the estimators' gates use slamnav.chi2."""
    import subprocess
    import sys
    code = ("import sys, slamnav.cli, slamnav.pipeline, slamnav.ekf.estimator, "
            "slamnav.graph.estimator, slamnav.graph.incremental, slamnav.live.runner; "
            "print('scipy.stats' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
