"""The aiding-update protocol of the forward filter (slamnav/ekf/filter.py ``run_forward``).

An aid is any measurement other than GNSS that the filter fuses at scheduled IMU samples:
ZUPT/ZARU (``standstill_updates.StandstillUpdater``), the car's non-holonomic constraint
(``nhc.NhcUpdater``), and new sensors. ``run_forward`` calls ``update`` at every index of ``k``,
after the GNSS fixes of that sample, in the order the aids are given; the update changes the
navigation state ``nav``, the parameters ``par`` and the covariance ``P`` in place, adds its
closed-loop correction to ``dx_ep`` (for the RTS smoother) and counts what it did in
``counters`` (``<name>_used``, ``<name>_rejected``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Aid(Protocol):
    k: np.ndarray  #: (K,) sorted IMU sample indices at which ``update`` is called

    def update(self, b: int, nav: np.ndarray, par: np.ndarray, P: np.ndarray,
               dx_ep: np.ndarray, counters: dict) -> None:
        ...
