"""iSAM2: the newest keyframes relinearised in full at each relinearisation check.

iSAM2 checks relinearisation every ``relinearizeSkip`` updates on its deltas, which the
wildfire threshold leaves stale below the re-eliminated top of the tree. On a weakly observable
heading (``paper_uav``: yaw 1-sigma ~18 deg over 30 s) the causal estimate then hangs on which of
those stale decisions round-off flips: a live stream's float32 / degE7 values moved it by up to
0.45 deg from the offline run, while the causal optimum (Levenberg-Marquardt on the factors so
far) moves by 0.004 deg. After each check one more update relinearises every variable of the
newest ``isam2_recent_relinearization_keyframes`` keyframes (gtsam's ``forceFullSolve`` with
``force_relinearize``: a full back-substitution, then every variable not in ``noRelinKeys``;
the older keyframes and the other variables, landmarks among them, are held there and keep the
thresholded check). That update is whole-tree in gtsam (the full back-substitution, the
relinearise-all check over every delta, the held list), so it runs only while it is needed:
while the causal heading 1-sigma (the online covariance epochs, :meth:`observe`) is above
``heading_sigma_max_rad`` (``isam2_recent_relinearization_heading_ratio`` times the attitude
relinearisation threshold): once the heading is observed, the cost is no longer flat along it,
below-threshold deltas move the estimate by less than the threshold and the causal estimate is
the causal optimum without it (docs/graph.md "Solvers").
"""

from __future__ import annotations

from collections import deque

import gtsam
import numpy as np

from .keys import STATE_CHRS


class RecentRelinearization:
    """Which keys the extra update holds: every key, except the states of the newest ``n``
    keyframes; fed the values of each update, in keyframe order."""

    def __init__(self, n: int, skip: int, heading_sigma_max_rad: float = 0.0):
        self.n, self.skip = n, skip
        self.heading_sigma_max_rad = heading_sigma_max_rad
        self.calls = 0  #: iSAM2 updates so far (gtsam's own count, extra ones included)
        self.extra = 0  #: extra updates run
        #: the heading 1-sigma of the newest covariance epoch (rad; inf before the first)
        self.heading_sigma_rad = np.inf
        self.held = gtsam.KeyList()
        self._recent: deque = deque()  #: (index, keys) of the newest keyframes

    def add(self, values: gtsam.Values) -> None:
        """Register the new variables of an update."""
        states: dict[int, list[int]] = {}
        for key in values.keys():
            sym = gtsam.Symbol(key)
            if sym.chr() in STATE_CHRS:
                states.setdefault(sym.index(), []).append(key)
            else:
                self.held.push_back(key)
        for idx in sorted(states):
            self._recent.append((idx, states[idx]))
        while len(self._recent) > self.n:
            for key in self._recent.popleft()[1]:
                self.held.push_back(key)

    def observe(self, R_nb: np.ndarray, cov_theta_b: np.ndarray) -> None:
        """A covariance epoch: the attitude block of the newest pose (gtsam's body-frame
        tangent) taken to the navigation frame; its vertical axis is the heading."""
        cov_theta_n = R_nb @ cov_theta_b @ R_nb.T
        self.heading_sigma_rad = float(np.sqrt(max(cov_theta_n[2, 2], 0.0)))

    def due(self) -> bool:
        """Count one update; True when it was a relinearisation check while the heading is
        weakly observed."""
        self.calls += 1
        return (self.n > 0 and self.calls % self.skip == 0 and bool(self._recent)
                and self.heading_sigma_rad > self.heading_sigma_max_rad)

    def update(self, isam: gtsam.ISAM2) -> gtsam.ISAM2Result:
        """The extra update (counted as an iSAM2 update)."""
        up = gtsam.ISAM2UpdateParams()
        up.forceFullSolve = True
        up.force_relinearize = True
        up.noRelinKeys = self.held
        self.calls += 1
        self.extra += 1
        return isam.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), up)
