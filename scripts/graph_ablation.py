"""Ablation of the graph's physics on real data: the batch with each feature switched off (or,
for the opt-in IMU error model, on) one at a time, against the product's configuration, on the
walk log (``full``: every fix given; ``outages``: the three windows of
``slamnav.eval.real_data.WALK_OUTAGES`` withheld, scored at the withheld RTK-fixed epochs) and on
KITTI (gtsam's example's selection, scored at the 422 held-out fixes, with the car's
configuration ``slamnav.eval.kitti_example.CAR_GRAPH``). Table and reading: docs/graph.md.

    .venv/bin/python scripts/graph_ablation.py [--features NAME ...] [--datasets walk kitti]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from slamnav.config import default_config
from slamnav.eval.kitti_example import example_config, held_out_rms, load_case
from slamnav.eval.real_data import regression_scenarios, score
from slamnav.graph.estimator import make_estimator
from slamnav.graph.kitti_reference import example_data_files
from slamnav.io.manifest import load_manifest
from slamnav.progress import Progress
from slamnav.resources import walk_manifest

#: variant -> (its row label, its [graph] overrides). Not a row: the lever arm (zero in both logs'
#: manifests: the walk's says 0, KITTI's files say nothing and gtsam's example uses none)
FEATURES: dict[str, tuple[str, dict]] = {
    "product": ("product configuration", {}),
    "earth_rotation": ("no Earth rotation in the preintegration", {"earth_rotation": False}),
    "gnss_velocity": ("no GNSS velocity factors", {"use_gnss_velocity": False}),
    "velocity_gate": ("no gate of the GNSS velocity factors", {"gnss_velocity_gate_prob": 0.0}),
    "robust_kernel": ("no robust kernel (GNSS)", {"gnss_robust": "none"}),
    "standstills": ("no standstill factors", {"standstill_factors": False}),
    "nhc": ("no non-holonomic constraint (KITTI's car)", {"nhc": False}),
    "imu_error_model": ("+ IMU scale/misalignment estimated", {"estimate_imu_scale_misalignment": True}),
}


def walk_row(name: str) -> dict:
    lg = load_manifest(walk_manifest())
    g = lg.gnss
    ref = g.quality == 1
    out = {}
    for scen, slog, withheld, outs in regression_scenarios("walk", lg):
        if scen not in ("full", "outages"):
            continue
        c = default_config()
        cfg = dataclasses.replace(c, graph=dataclasses.replace(c.graph, **FEATURES[name][1]))
        t0 = time.perf_counter()
        r = make_estimator("batch").run(slog, cfg, Progress())
        out[f"walk {scen} wall s"] = time.perf_counter() - t0
        sc = score(r.trajectory, g.t[ref], g.lla[ref], lg.meta.lever_arm_b, withheld, outs)
        if scen == "full":
            out["walk full h RMSE m"] = sc["h_rmse_all_m"]
        else:
            out["walk outages withheld h RMSE m"] = sc["h_rmse_withheld_m"]
            out["walk outage max-h RMS m"] = sc["outage_max_h_rms_m"]
            out["walk outage max-h worst m"] = sc["outage_max_h_max_m"]
    return out


def kitti_row(name: str) -> dict:
    case = load_case(*example_data_files(), 10, "example")
    t0 = time.perf_counter()
    r = make_estimator("batch").run(case.log, example_config(overrides=FEATURES[name][1]), Progress())
    wall = time.perf_counter() - t0
    rms, _ = held_out_rms(r.trajectory.t, r.trajectory.lla, case.t_held, case.lla_held)
    return {"KITTI held-out 3D RMS m": rms, "KITTI wall s": wall}


def table(rows: dict[str, dict]) -> str:
    cols = list(dict.fromkeys(k for r in rows.values() for k in r))
    lines = ["| variant | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for name, r in rows.items():
        cells = [f"{r[c]:.3f}" if c in r and np.isfinite(r[c]) else "" for c in cols]
        lines.append(f"| {FEATURES[name][0]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--features", nargs="+", default=list(FEATURES), choices=list(FEATURES))
    ap.add_argument("--datasets", nargs="+", default=["walk", "kitti"], choices=["walk", "kitti"])
    a = ap.parse_args()
    rows = {}
    for name in a.features:
        row = {}
        if "walk" in a.datasets:
            row.update(walk_row(name))
        if "kitti" in a.datasets:
            row.update(kitti_row(name))
        rows[name] = row
        print(f"{FEATURES[name][0]}: " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()), flush=True)
    print(table(rows))


if __name__ == "__main__":
    main()
