#!/usr/bin/env python
"""Navigation fault sweep on the real walk log: GNSS spikes, a spiked burst, clipped
accelerometer rows, a GNSS time-tag jump; per estimator the maximum horizontal antenna error
(against the log's own RTK-fixed epochs, unspiked) within +-5 s of each fault, against the clean
run's maximum in the same windows; plus the run's outlier / saturation / warning diagnostics.

    .venv/bin/python scripts/nav_faults.py [--walk DIR] [--est batch isam2 ...] [--faults ...]
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

from slamnav.config import default_config
from slamnav.estimator import get_estimator
from slamnav.eval.errors import antenna_errors
from slamnav.io.manifest import load_manifest
from slamnav.resources import walk_manifest
from slamnav.sim import nav_faults as nf

WINDOW_S = 5.0


def faulted(name: str, lg, seed: int):
    """(log, fault times) of one fault variant."""
    g, imu = lg.gnss, lg.imu
    rng = np.random.default_rng(seed)
    span = (g.t[0] + 10.0, g.t[-1] - 10.0)
    # faults where RTK-fixed reference epochs surround them (+-5 s)
    q1 = np.flatnonzero(g.quality == 1)
    cand = q1[(g.t[q1] > span[0]) & (g.t[q1] < span[1])]
    cand = cand[[np.all(g.quality[max(i - 20, 0):i + 21] == 1) for i in cand]]
    if name.startswith("spikes"):
        mag = float(name[6:] or 25)
        g2, idx = nf.random_spikes(g, rng, 10, mag, cand)
        return lg.replace(gnss=g2), g.t[idx]
    if name == "burst":
        i0 = int(rng.choice(cand))
        az = rng.uniform(0, 2 * np.pi)
        off = 25.0 * np.array([np.cos(az), np.sin(az), 0.0])
        return lg.replace(gnss=nf.spike_gnss(g, np.arange(i0, i0 + 5), off)), g.t[i0:i0 + 5]
    if name == "clip":
        i0 = int(np.searchsorted(imu.t, g.t[rng.choice(cand)]))
        return lg.replace(imu=nf.clip_accel(imu, i0, 50, 156.9)), imu.t[i0:i0 + 50]
    if name == "timejump":
        t = float(g.t[rng.choice(cand)])
        return lg.replace(gnss=nf.shift_gnss_time(g, t, 1.0)), np.array([t])
    raise SystemExit(f"unknown fault {name}")


def window_max(tr, lg, times) -> float:
    g = lg.gnss
    ref = g.quality == 1
    t, e = antenna_errors(tr, g.t[ref], g.lla[ref], lg.meta.lever_arm_b)
    h = np.hypot(e[:, 0], e[:, 1])
    m = np.zeros(t.size, bool)
    for tf in times:
        m |= np.abs(t - tf) <= WINDOW_S
    return float(h[m].max()) if m.any() else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walk", type=Path, default=walk_manifest().parent)
    ap.add_argument("--est", nargs="+", default=["batch", "isam2", "fixed-lag", "ekf"])
    ap.add_argument("--faults", nargs="+", default=["spikes25", "spikes50", "burst", "clip", "timejump"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    lg = load_manifest(a.walk / "flight.toml")
    cfg = default_config()
    clean = {e: get_estimator(e).run(lg, cfg).trajectory for e in a.est}
    rows = []
    for fault in a.faults:
        for seed in a.seeds:
            flg, times = faulted(fault, lg, seed)
            for e in a.est:
                res = get_estimator(e).run(flg, cfg)
                d = res.diagnostics
                row = {"fault": fault, "seed": seed, "est": e,
                       "max_h_m": window_max(res.trajectory, lg, times),
                       "clean_max_h_m": window_max(clean[e], lg, times),
                       "counters": {k: v for k, v in d.counters.items()
                                    if "outlier" in k or "satur" in k or "reject" in k},
                       "warnings": list(d.warnings)}
                rows.append(row)
                print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
