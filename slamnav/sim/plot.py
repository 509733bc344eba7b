"""Pictures of scenarios: ground track (with GNSS outages, landmarks, terminal point) and the
altitude profile. ``python -m slamnav.sim.plot [NAME ...] [--out docs/img]`` writes
``scenario_<name>.png`` for each shipped scenario (matplotlib, Agg backend)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .. import geo
from ..resources import scenario_names
from ..types import FlightLog
from .dynamics import start_lla as _start
from .gnss import outage_windows
from .landmarks import terrain_height
from .scenario import Scenario
from .scenario_io import load_scenario, scenario_path
from .simulate import simulate


def plot_flight(sc: Scenario, log: FlightLog, path: str | Path) -> Path:
    """Write a two-panel PNG of the simulated flight ``log`` of scenario ``sc``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = log.truth
    step = max(1, len(tr) // 20000)
    t = tr.t[::step]
    origin = tr.lla[0]
    ned = geo.lla_to_ned(tr.lla[::step], origin)
    t_end = float(tr.t[-1])
    wins = outage_windows(sc.gnss, t_end) if sc.gnss.enabled else []
    out = np.zeros(t.size, bool)
    for a, b in wins:
        out |= (t >= a) & (t < b)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.2, 1]})
    if log.landmarks_truth is not None:
        lm = geo.lla_to_ned(log.landmarks_truth.lla, origin)
        ax1.scatter(lm[:, 1] / 1e3, lm[:, 0] / 1e3, s=2, c="0.7", label="landmarks", zorder=1)
    e, n = ned[:, 1] / 1e3, ned[:, 0] / 1e3
    ax1.plot(e, n, "-", c="tab:blue", lw=1.2, label="track (GNSS)", zorder=2)
    if out.any():
        ax1.plot(np.where(out, e, np.nan), np.where(out, n, np.nan), "-", c="tab:red", lw=2.0,
                 label="GNSS outage", zorder=3)
    ax1.plot(e[0], n[0], "o", c="k", label="start", zorder=4)
    if sc.segment and sc.segment[-1].kind == "terminal":
        s = sc.segment[-1]
        ax1.plot(s.east_m / 1e3, s.north_m / 1e3, "x", c="tab:green", ms=10, mew=2,
                 label=f"terminal point ({s.flight_path_deg:g} deg)", zorder=5)
    ax1.set_xlabel("east [km]")
    ax1.set_ylabel("north [km]")
    ax1.set_aspect("equal", adjustable="datalim")
    ax1.grid(alpha=0.3)
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(f"{sc.name}: ground track")
    h = tr.lla[::step, 2]
    ax2.plot(t, h, c="tab:blue", lw=1.2, label="height (ellipsoidal)")
    ned0 = geo.lla_to_ned(tr.lla[::step], _start(sc))
    ax2.plot(t, terrain_height(sc.terrain, ned0[:, 0], ned0[:, 1]), c="tab:brown", lw=1.0,
             label="terrain below")
    for k, (a, b) in enumerate(wins):
        ax2.axvspan(a, min(b, t_end), color="tab:red", alpha=0.15,
                    label="GNSS outage" if k == 0 else None)
    for k, (a, b) in enumerate(sc.gnss.float_periods if sc.gnss.enabled else ()):
        ax2.axvspan(a, b, color="tab:orange", alpha=0.15, label="GNSS float" if k == 0 else None)
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("height [m]")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="best", fontsize=8)
    ax2.set_title(f"{t_end:.0f} s, IMU {sc.imu.grade} at {sc.imu.rate_hz:g} Hz")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="write docs/img/scenario_<name>.png")
    ap.add_argument("names", nargs="*")
    ap.add_argument("--out", default="docs/img")
    args = ap.parse_args(argv)
    names = args.names or scenario_names()
    for name in names:
        sc = load_scenario(scenario_path(name))
        plot_flight(sc, simulate(sc), Path(args.out) / f"scenario_{sc.name}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
