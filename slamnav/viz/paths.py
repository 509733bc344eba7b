"""Entity paths and colours of slamnav recordings (one place, so tests and docs agree).

3-D content lives under ``world`` in a local ENU frame (x east, y north, z up, metres, about the
recording's origin: the first true position, else the first estimate); map content under
``map`` (WGS-84 GeoPoints / GeoLineStrings); time series under ``plots``. The timeline is
``time`` (a duration: seconds relative to the log's ``time_ref_s``).
"""

from __future__ import annotations

import re

TIMELINE = "time"
WORLD = "world"
MAP = "map"
PLOTS = "plots"
EVENTS = "events"

TRUTH = "truth"
#: the autopilot's own estimate (FlightLog.onboard), overlaid; a run's differences from it are
#: the error series of ``<run>_minus_onboard``
ONBOARD = "onboard"


def traj(name: str) -> str:
    """Root of one trajectory (``truth``, an estimator, or ``<estimator>/<extra>``)."""
    return f"{WORLD}/{seg(name)}"


def traj_path(name: str) -> str:
    return f"{traj(name)}/path"


def traj_vehicle(name: str) -> str:
    return f"{traj(name)}/vehicle"


GNSS_FIXES = f"{WORLD}/gnss/fixes"
GNSS_REJECTED = f"{WORLD}/gnss/rejected"
GNSS_OUTAGES = f"{WORLD}/gnss/outages"
LANDMARKS_TRUTH = f"{WORLD}/landmarks/truth"


def landmarks(name: str) -> str:
    return f"{WORLD}/landmarks/{seg(name)}"


def landmark_ellipsoids(name: str) -> str:
    return f"{landmarks(name)}/ellipsoids"


OBS_RAYS = f"{WORLD}/observations/rays"

MAP_GNSS = f"{MAP}/gnss"
MAP_LANDMARKS = f"{MAP}/landmarks"


def map_track(name: str) -> str:
    return f"{MAP}/{seg(name)}"


#: error plot groups: key -> (title, component labels, unit)
ERROR_GROUPS = {
    "pos": ("position error", ("north", "east", "down"), "m"),
    "vel": ("velocity error", ("north", "east", "down"), "m/s"),
    "att": ("attitude error", ("roll", "pitch", "yaw"), "deg"),
}


def error_series(group: str, comp: str, name: str) -> str:
    return f"{PLOTS}/errors/{group}/{comp}/{seg(name)}"


def error_bounds(group: str, comp: str, name: str) -> str:
    return f"{PLOTS}/errors/{group}/{comp}/{seg(name)}_3sigma"


def nees_series(name: str) -> str:
    return f"{PLOTS}/nees/{seg(name)}"


def diag_series(name: str, series: str) -> str:
    return f"{PLOTS}/diagnostics/{seg(name)}/{'/'.join(seg(p) for p in series.split('/'))}"


def bias_series(kind: str, name: str) -> str:
    return f"{PLOTS}/biases/{kind}/{seg(name)}"


GNSS_AVAILABLE = f"{PLOTS}/gnss/available"


def events(name: str) -> str:
    return f"{EVENTS}/{seg(name)}"


def seg(name: str) -> str:
    """A safe entity-path segment."""
    s = re.sub(r"[^A-Za-z0-9_\-]+", "_", str(name)).strip("_")
    return s or "unnamed"


#: RGB colours per trajectory name (others cycle through PALETTE)
COLORS = {
    TRUTH: (235, 235, 235),
    "ekf": (31, 119, 180),
    "ekf-rts": (44, 160, 44),
    "batch": (214, 39, 40),
    "isam2": (148, 103, 189),
    "fixed-lag": (255, 127, 14),
}
PALETTE = ((23, 190, 207), (188, 189, 34), (227, 119, 194), (140, 86, 75), (127, 127, 127))


def color(name: str, k: int = 0) -> tuple[int, int, int]:
    base = name.split("/")[0]
    c = COLORS.get(name) or COLORS.get(base) or PALETTE[k % len(PALETTE)]
    if name != base and name not in COLORS:  # extra trajectories: a lighter shade of the parent
        c = tuple(int(0.55 * v + 0.45 * 255) for v in c)
    return c
