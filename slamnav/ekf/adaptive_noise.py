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

from collections import deque

import numpy as np

from ..chi2 import chi2_ppf

WINDOW = 20  #: accepted fixes with velocity in the window
MIN_FIXES = 10  #: before this many, the claimed sigma stands
SIGNIFICANCE = 0.99  #: the claim is kept unless the innovations contradict it at this level


class InnovationNoise:
    def __init__(self, window: int = WINDOW):
        self._nu2: deque = deque(maxlen=window)
        self._hph: deque = deque(maxlen=window)

    def sigma(self, claimed: np.ndarray) -> np.ndarray:
        """(3,) the 1-sigma to use for the next fix: the claim, or, on an axis whose innovations'
        mean square exceeds the predicted ``H P H' + R`` beyond chance (the chi-square's
        ``SIGNIFICANCE`` quantile over the window: a noisy window must not widen a true claim),
        the matched one."""
        n = len(self._nu2)
        if n < MIN_FIXES:
            return claimed
        ms, hph = np.mean(self._nu2, axis=0), np.mean(self._hph, axis=0)
        bound = (hph + claimed ** 2) * chi2_ppf(SIGNIFICANCE, n) / n
        return np.where(ms > bound, np.sqrt(np.maximum(claimed ** 2, ms - hph)), claimed)

    def push(self, nu: np.ndarray, hph: np.ndarray) -> None:
        """One accepted fix: its velocity innovation (3,) and prior velocity variance (3,)."""
        self._nu2.append(np.asarray(nu, float) ** 2)
        self._hph.append(np.asarray(hph, float))
