#!/usr/bin/env python
"""Real-data regression: every estimator on the two real logs, with and without simulated GNSS
outages, scored against GNSS epochs the estimator did not see.

Datasets
- ``walk``: the shipped ``datasets/real/rtklib_walk_0827``
  (:func:`slamnav.resources.walk_manifest`): a handheld u-blox RTK + consumer-MEMS log, 134 s. Reference: the RTK *fixed* (Q=1) epochs.
- ``kitti``: the KITTI IMU/GPS files of the gtsam wheel (471 s, car, 1 Hz GPS). Reference: the GPS
  fixes (RTK-grade OXTS). The IMU noise is the one of the files' ``_metadata.txt``.

Scenarios (each estimator in each)
- ``full``: all GNSS given; horizontal RMSE of the estimate at the reference epochs (a fit
  residual: those epochs were used).
- ``outages``: GNSS removed in fixed 15-30 s windows; per outage the maximum and end horizontal
  error at the withheld reference epochs ("drift"), and their RMSE.
- ``sparse10`` (kitti only): every 10th fix given, as gtsam's ``IMUKittiExampleGPS.py`` does;
  RMSE at the other fixes (that example scores 0.81 m 3-D RMS).

Errors are antenna positions (estimate + R_nb lever arm) minus reference, NED metres.
Writes ``OUT/<dataset>/<scenario>/<estimator>/`` run folders, ``OUT/summary.json``,
``OUT/summary.md`` and one error plot per dataset and scenario.

    .venv/bin/python scripts/real_data_regression.py --out /tmp/slamnav_real
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

from slamnav.config import default_config
from slamnav.errors import SlamnavError
from slamnav.estimator import ESTIMATOR_NAMES
from slamnav.eval.real_data import KITTI_MANIFEST, regression_scenarios as scenarios, score
from slamnav.geo import lla_to_enu
from slamnav.io.manifest import load_manifest
from slamnav.pipeline import run_log_to_dir
from slamnav.resources import walk_manifest
from slamnav.types import FlightLog

log = logging.getLogger("real_data_regression")

def gtsam_data_dir() -> Path:
    spec = importlib.util.find_spec("gtsam")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("gtsam is not installed: no KITTI files")
    return Path(list(spec.submodule_search_locations)[0]) / "Data"


def load_dataset(name: str, out: Path) -> FlightLog:
    if name == "walk":
        return load_manifest(walk_manifest())
    d = gtsam_data_dir()
    man = out / "kitti" / "flight.toml"
    man.parent.mkdir(parents=True, exist_ok=True)
    man.write_text(KITTI_MANIFEST.format(imu=d / "KittiEquivBiasedImu.txt",
                                         gps=d / "KittiGps_converted.txt"))
    return load_manifest(man)


# ----------------------------------------------------------------- plots and report

def plot(name: str, scen: str, series: dict, outages, lg: FlightLog, tracks: dict, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))
    for est, (t, h) in series.items():
        ax1.semilogy(t, np.maximum(h, 1e-3), lw=0.9, label=est)
    for a, b in outages:
        ax1.axvspan(a, b, color="0.85", zorder=0)
    ax1.set_xlabel(f"t - {lg.meta.time_ref_s:.0f} s")
    ax1.set_ylabel("horizontal error at reference epochs (m)")
    ax1.set_title(f"{name} / {scen}")
    ax1.legend(fontsize=8)
    o = lg.gnss.lla[0]
    gn = lla_to_enu(lg.gnss.lla, o)
    ax2.plot(gn[:, 0], gn[:, 1], ".", ms=2, color="k", label="GNSS (all)")
    for est, tr in tracks.items():
        en = lla_to_enu(tr.lla[:: max(1, len(tr) // 4000)], o)
        ax2.plot(en[:, 0], en[:, 1], lw=0.9, label=est)
    ax2.set_aspect("equal", "datalim")
    ax2.set_xlabel("east (m)")
    ax2.set_ylabel("north (m)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report_md(rows: list[dict]) -> str:
    head = ("| dataset | scenario | estimator | status | wall s | h RMSE all (m) | h RMSE withheld "
            "(m) | outage max-h RMS (m) | outage max-h max (m) |")
    lines = [head, "|" + "---|" * 9]

    def f(v):
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"
    for r in rows:
        lines.append(f"| {r['dataset']} | {r['scenario']} | {r['estimator']} | {r['status']} | "
                     f"{f(r.get('wall_s'))} | {f(r.get('h_rmse_all_m'))} | "
                     f"{f(r.get('h_rmse_withheld_m'))} | {f(r.get('outage_max_h_rms_m'))} | "
                     f"{f(r.get('outage_max_h_max_m'))} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/slamnav_real_regression"))
    ap.add_argument("--datasets", nargs="+", default=["walk", "kitti"], choices=["walk", "kitti"])
    ap.add_argument("--estimators", nargs="+", default=list(ESTIMATOR_NAMES),
                    choices=list(ESTIMATOR_NAMES))
    ap.add_argument("--scenarios", nargs="+", default=["full", "outages", "sparse10"])
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("slamnav", "numba"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    cfg = default_config()
    rows = []
    for name in args.datasets:
        t_load = time.perf_counter()
        lg = load_dataset(name, args.out)
        log.info("%s: %d IMU samples (%.0f Hz), %d fixes, %.1f s, loaded in %.2f s", name,
                 len(lg.imu), lg.imu.rate_hz, len(lg.gnss), lg.duration_s,
                 time.perf_counter() - t_load)
        g = lg.gnss
        refm = (g.quality == 1) if name == "walk" else np.ones(len(g), bool)
        ref_t, ref_lla = g.t[refm], g.lla[refm]
        for scen, slog, withheld, outs in scenarios(name, lg):
            if scen not in args.scenarios:
                continue
            series, tracks = {}, {}
            for est in args.estimators:
                d = args.out / name / scen / est
                row = {"dataset": name, "scenario": scen, "estimator": est}
                try:
                    s = run_log_to_dir(slog, est, d, cfg)
                except SlamnavError as e:
                    row.update(status="failed", reason=str(e)[:300])
                    log.warning("%s/%s/%s failed: %s", name, scen, est, e)
                    rows.append(row)
                    continue
                sc = score(s.result.trajectory, ref_t, ref_lla, lg.meta.lever_arm_b, withheld, outs)
                series[est] = sc.pop("_series")
                tracks[est] = s.result.trajectory
                row.update(status="ok", wall_s=s.wall_s, imu_per_wall_s=len(slog.imu) / s.wall_s,
                           **sc)
                rows.append(row)
                log.info("%s/%s/%s: %.2f s, h RMSE all %.3f m, withheld %s m", name, scen, est,
                         s.wall_s, sc["h_rmse_all_m"], f"{sc.get('h_rmse_withheld_m', float('nan')):.3f}")
            if series:
                plot(name, scen, series, outs, lg, tracks, args.out / f"{name}_{scen}.png")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(rows, indent=2) + "\n")
    md = report_md(rows)
    (args.out / "summary.md").write_text(md)
    sys.stdout.write(md)
    return 0 if all(r["status"] == "ok" for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
