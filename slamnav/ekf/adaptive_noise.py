"""The GNSS velocity's noise as the filter sees it: covariance matching of the innovations.

A receiver's velocity sigma is often optimistic: RTKLIB's kinematic velocity is a state of its
own filter (smoothed, lagging a walker's steps), u-blox's speed accuracy leaves out multipath.
The innovations say how large the error really is: over a window of accepted fixes their mean
square is ``H P H' + R`` (Mehra's covariance matching), so ``R = mean(nu^2) - H P H'`` per axis,
with ``H P H'`` the prior velocity variance (H = I on the velocity; the lever-arm term is
small). The sigma used is the larger of the claimed one and that estimate: the claim is never
tightened, only widened where the data contradict it. Gated fixes do not enter the window (an
outlier must not widen the noise that would reject the next one)."""

from __future__ import annotations

from collections import deque

import numpy as np

WINDOW = 20  #: accepted fixes with velocity in the window
MIN_FIXES = 10  #: before this many, the claimed sigma stands


class InnovationNoise:
    def __init__(self, window: int = WINDOW):
        self._nu2: deque = deque(maxlen=window)
        self._hph: deque = deque(maxlen=window)

    def sigma(self, claimed: np.ndarray) -> np.ndarray:
        """(3,) the 1-sigma to use for the next fix, at least ``claimed``."""
        if len(self._nu2) < MIN_FIXES:
            return claimed
        r = np.mean(self._nu2, axis=0) - np.mean(self._hph, axis=0)
        return np.sqrt(np.maximum(claimed ** 2, r))

    def push(self, nu: np.ndarray, hph: np.ndarray) -> None:
        """One accepted fix: its velocity innovation (3,) and prior velocity variance (3,)."""
        self._nu2.append(np.asarray(nu, float) ** 2)
        self._hph.append(np.asarray(hph, float))
