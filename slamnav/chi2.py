"""The chi-square distribution's CDF and quantile, without scipy (``import scipy.stats`` costs
1-3 s of start-up, for one number per gate).

- CDF: the regularized lower incomplete gamma ``P(k/2, x/2)``, by its power series below
  ``x/2 < k/2 + 1`` and by the Lentz continued fraction of ``Q = 1 - P`` above (the classic pair,
  e.g. Numerical Recipes 3rd ed. section 6.2), with ``math.lgamma``;
- quantile: the Wilson-Hilferty cube-root normal approximation as the start, then safeguarded
  Newton steps on the CDF (bisection whenever a step leaves the bracket) to a relative 1e-13,
  on the upper tail ``1 - CDF`` for ``p > 0.5`` so that quantiles near 1 keep their digits.

Checked against published chi-square tables and scipy in ``tests/test_chi2.py``.
"""

from __future__ import annotations

import functools
import math
from statistics import NormalDist

_EPS = 1e-16
_TINY = 1e-300
_MAX_TERMS = 100_000


def _check_dof(dof: float) -> float:
    k = float(dof)
    if not (math.isfinite(k) and k > 0):
        raise ValueError(f"degrees of freedom must be finite and > 0, got {dof!r}")
    return k


def _lower_series(a: float, x: float) -> float:
    term = total = 1.0 / a
    ap = a
    for _ in range(_MAX_TERMS):
        ap += 1.0
        term *= x / ap
        total += term
        if abs(term) < abs(total) * _EPS:
            return total * math.exp(-x + a * math.log(x) - math.lgamma(a))
    raise ArithmeticError(f"incomplete gamma series did not converge (a={a}, x={x})")


def _upper_fraction(a: float, x: float) -> float:
    b = x + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    for i in range(1, _MAX_TERMS):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = _TINY if abs(d) < _TINY else d
        c = b + an / c
        c = _TINY if abs(c) < _TINY else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            return math.exp(-x + a * math.log(x) - math.lgamma(a)) * h
    raise ArithmeticError(f"incomplete gamma fraction did not converge (a={a}, x={x})")


def gamma_p(a: float, x: float) -> float:
    """Regularized lower incomplete gamma function ``P(a, x)``, ``a > 0``, ``x >= 0``."""
    if x <= 0.0:
        return 0.0
    if x < a + 1.0:
        return _lower_series(a, x)
    return 1.0 - _upper_fraction(a, x)


def gamma_q(a: float, x: float) -> float:
    """``Q(a, x) = 1 - P(a, x)``, accurate in the upper tail."""
    if x <= 0.0:
        return 1.0
    if x < a + 1.0:
        return 1.0 - _lower_series(a, x)
    return _upper_fraction(a, x)


def chi2_cdf(x: float, dof: float) -> float:
    """``P(X <= x)`` for a chi-square variable with ``dof`` degrees of freedom."""
    k = _check_dof(dof)
    return gamma_p(0.5 * k, 0.5 * x) if x > 0 else 0.0


def chi2_sf(x: float, dof: float) -> float:
    """``P(X > x)``, accurate far in the upper tail."""
    k = _check_dof(dof)
    return gamma_q(0.5 * k, 0.5 * x) if x > 0 else 1.0


def _pdf(x: float, k: float) -> float:
    a = 0.5 * k
    return math.exp((a - 1.0) * math.log(x) - 0.5 * x - a * math.log(2.0) - math.lgamma(a))


def _start(p: float, k: float) -> float:
    """Wilson-Hilferty; for tiny lower tails the leading term of the series instead."""
    z = NormalDist().inv_cdf(p)
    c = 2.0 / (9.0 * k)
    wh = k * (1.0 - c + z * math.sqrt(c)) ** 3
    small = math.exp((math.log(p) + math.lgamma(0.5 * k + 1.0)) / (0.5 * k) + math.log(2.0))
    return small if wh <= small or wh <= 0.0 else wh


@functools.lru_cache(maxsize=256)  # the gates ask for the same few quantiles per fix
def chi2_ppf(p: float, dof: float) -> float:
    """The ``p`` quantile (``0 < p < 1``) of the chi-square distribution with ``dof`` degrees.
    Memoised: a pure function of its arguments."""
    k = _check_dof(dof)
    if not 0.0 < p < 1.0:
        raise ValueError(f"probability must be in (0, 1), got {p!r}")
    x = _start(p, k)
    lo, hi = 0.0, math.inf
    upper = p > 0.5  # work on the smaller tail (1 - p is exact there)
    for _ in range(200):
        err = (1.0 - p) - chi2_sf(x, k) if upper else chi2_cdf(x, k) - p
        if err > 0:
            hi = x
        else:
            lo = x
        f = _pdf(x, k)
        step = err / f if f > 0 else math.inf
        nxt = x - step
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * x
        if abs(nxt - x) <= 1e-13 * max(x, _TINY):
            return nxt
        x = nxt
    raise ArithmeticError(f"chi-square quantile did not converge (p={p}, dof={dof})")
