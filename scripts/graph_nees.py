"""Consistency of the graph estimators on a simulated scenario: mean NEES per block (9-dof full,
position, velocity, attitude; attitude also per NED axis) at the covariance epochs, and 3D RMS,
over several seeds, for the graph's models of the IMU scale factors / misalignments
(``--models``): ``off`` (not modelled), ``widen`` (``graph.unmodelled_imu_errors``), ``estimate``
(``graph.estimate_imu_scale_misalignment``).

    .venv/bin/python scripts/graph_nees.py [--scenario paper_uav] [--seeds 0 1 2 3 4]
        [--est batch isam2] [--models off widen estimate] [--zero-errors KEY ...]
        [--duration S]

``--duration`` shortens the flight (s; keep the scenario's outages in: ``gnss_outages`` has
its 60 s outages at 180-240 s and every 180 s after).

``--zero-errors`` sets simulator error magnitudes to 0 (keys of ``ImuErrorsSpec``, e.g.
``gyro_scale_ppm gyro_misalignment_mrad``) to attribute an over-confidence to an error term.
A consistent estimator has full NEES ~9, position/velocity/attitude ~3, each attitude axis ~1.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from slamnav.chi2 import chi2_ppf
from slamnav.config import default_config
from slamnav.estimator import get_estimator
from slamnav.eval.errors import nav_errors
from slamnav.progress import Progress
from slamnav.sim import load_scenario, scenario_path, simulate

MODELS = {"off": {"estimate_imu_scale_misalignment": False},
          "widen": {"estimate_imu_scale_misalignment": False, "unmodelled_imu_errors": True},
          "estimate": {"estimate_imu_scale_misalignment": True}}
BLOCKS = {"full": slice(0, 9), "pos": slice(0, 3), "vel": slice(3, 6), "att": slice(6, 9)}


def block_nees(tr, truth) -> dict[str, float]:
    err = nav_errors(tr, truth)
    E = np.hstack([err.dp_n, err.dv_n, err.dtheta_n])
    k = (tr.cov_t >= err.t[0]) & (tr.cov_t <= err.t[-1])
    P = tr.nav_cov[k]
    e = np.column_stack([np.interp(tr.cov_t[k], err.t, E[:, j]) for j in range(9)])
    out = {}
    for name, sl in BLOCKS.items():
        x = np.linalg.solve(P[:, sl, sl], e[:, sl][..., None])[..., 0]
        out[name] = float(np.mean(np.sum(e[:, sl] * x, axis=1)))
    for i, ax in enumerate("NED"):
        out[f"att{ax}"] = float(np.mean(e[:, 6 + i] ** 2 / P[:, 6 + i, 6 + i]))
    full = np.sum(e * np.linalg.solve(P, e[..., None])[..., 0], axis=1)
    lo, hi = chi2_ppf(0.025, 9), chi2_ppf(0.975, 9)
    out["in95"] = float(np.mean((full >= lo) & (full <= hi)))  # share of epochs in the 95 % band
    out["rms3d"] = float(np.sqrt(np.mean(np.sum(err.dp_n**2, axis=1))))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="paper_uav")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--est", nargs="+", default=["batch", "isam2"])
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=list(MODELS))
    ap.add_argument("--zero-errors", nargs="*", default=[])
    ap.add_argument("--duration", type=float, default=None, help="flight length, s (default: the scenario's)")
    a = ap.parse_args()
    sc = load_scenario(scenario_path(a.scenario))
    if a.zero_errors:
        errs = dataclasses.replace(sc.imu.errors, **{k: 0.0 for k in a.zero_errors})
        sc = dataclasses.replace(sc, imu=dataclasses.replace(sc.imu, errors=errs))
    rows: dict[tuple[str, str], list[dict]] = {}
    walls: dict[tuple[str, str], list[float]] = {}
    for seed in a.seeds:
        log = simulate(sc, seed=seed, duration_s=a.duration)
        for flag in a.models:
            c = default_config()
            cfg = dataclasses.replace(c, graph=dataclasses.replace(c.graph, **MODELS[flag]))
            for name in a.est:
                t0 = time.perf_counter()
                r = get_estimator(name).run(log, cfg, Progress())
                walls.setdefault((name, flag), []).append(time.perf_counter() - t0)
                for label, tr in [(name, r.trajectory)] + list(r.extra_trajectories.items()):
                    if tr.cov_t is not None:
                        rows.setdefault((f"{name}[{label}]", flag), []).append(block_nees(tr, log.truth))
    print(f"{a.scenario} ({a.duration or 'full'} s), seeds {a.seeds}, zeroed {a.zero_errors or 'none'}: "
          "mean over seeds")
    for (label, flag), vals in rows.items():
        keys = vals[0].keys()
        wall = np.mean(walls[(label.split("[")[0], flag)])
        print(f"  {label:18s} {flag:8s} " + "  ".join(
            f"{k} {np.mean([v[k] for v in vals]):.2f}" for k in keys) + f"  wall {wall:.1f} s", flush=True)


if __name__ == "__main__":
    main()
