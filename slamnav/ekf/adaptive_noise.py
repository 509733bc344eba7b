"""The GNSS velocity's noise as the filter sees it: covariance matching of the innovations.

A receiver's velocity sigma is often optimistic: RTKLIB's kinematic velocity is a state of its
own filter (smoothed, lagging a walker's steps), u-blox's speed accuracy leaves out multipath.
The innovations say how large the error really is: over a window of accepted fixes their mean
square is ``H P H' + R`` (Mehra's covariance matching), so ``R = mean(nu^2) - H P H'`` per axis,
with ``H P H'`` the prior velocity variance (H = I on the velocity; the lever-arm term is
small). The claim is never tightened, and widened to that estimate only where the window's
mean square is beyond what the claim explains at the 99 % level (the max of a claim and a noisy
estimate would widen a true claim half the time). Gated fixes do not enter the window (an
outlier must not widen the noise that would reject the next one)."""

from __future__ import annotations

import numpy as np

from ..chi2 import chi2_ppf

WINDOW = 20  #: accepted fixes with velocity in the window
MIN_FIXES = 10  #: before this many, the claimed sigma stands
SIGNIFICANCE = 0.99  #: the claim is kept unless the innovations contradict it at this level


class InnovationNoise:
    """The window: two (window, 3) arrays, oldest row first (the order a deque of the rows had:
    ``np.mean`` of the same rows in the same order, to the bit), with no per-fix conversion of a
    deque of arrays (~60 us per fix, 0.1 s of a 2 000-fix run)."""

    def __init__(self, window: int = WINDOW):
        self._nu2 = np.zeros((window, 3))
        self._hph = np.zeros((window, 3))
        self._n = 0

    def sigma(self, claimed: np.ndarray) -> np.ndarray:
        """(3,) the 1-sigma to use for the next fix: the claim, or, on an axis whose innovations'
        mean square exceeds the predicted ``H P H' + R`` beyond chance (the chi-square's
        ``SIGNIFICANCE`` quantile over the window: a noisy window must not widen a true claim),
        the matched one."""
        n = self._n
        if n < MIN_FIXES:
            return claimed
        ms, hph = self._nu2[:n].mean(axis=0), self._hph[:n].mean(axis=0)
        bound = (hph + claimed ** 2) * chi2_ppf(SIGNIFICANCE, n) / n
        return np.where(ms > bound, np.sqrt(np.maximum(claimed ** 2, ms - hph)), claimed)

    def push(self, nu: np.ndarray, hph: np.ndarray) -> None:
        """One accepted fix: its velocity innovation (3,) and prior velocity variance (3,); the
        oldest drops out of a full window."""
        if self._n == self._nu2.shape[0]:
            self._nu2[:-1], self._hph[:-1] = self._nu2[1:].copy(), self._hph[1:].copy()
            self._n -= 1
        self._nu2[self._n] = np.asarray(nu, float) ** 2
        self._hph[self._n] = np.asarray(hph, float)
        self._n += 1
