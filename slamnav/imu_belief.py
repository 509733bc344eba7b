"""What an estimator believes about its IMU where the noise spec is silent: the rules derived
from the spec, written once for the EKF (``slamnav/ekf/consider.py``) and the graph
(``slamnav/graph/problem.py``). SI units (rad); the configured overrides are in mrad, None = unset.
"""

from __future__ import annotations

import math

#: a misalignment derived from the scale-factor sigma is this many times it ...
MISALIGN_PER_SCALE = 3.0
#: ... and at most this much, rad (0.5 mrad)
MAX_DERIVED_MISALIGN_RAD = 0.5e-3


def misalign_sigma(configured_mrad: float | None, scale_sigma: float,
                   spec_sigma: float = math.nan) -> float:
    """Misalignment 1-sigma (rad): the configured mrad when set; else the noise spec's
    misalignment sigma ``spec_sigma`` when it knows one (finite); else 3 x the scale-factor
    sigma ``scale_sigma`` (unitless), at most 0.5 mrad."""
    if configured_mrad is not None:
        return configured_mrad * 1e-3
    if math.isfinite(spec_sigma):
        return spec_sigma
    return min(MISALIGN_PER_SCALE * scale_sigma, MAX_DERIVED_MISALIGN_RAD)
