"""Monte-Carlo consistency of the EKF: NEES of the 9 navigation states and NIS of the GNSS
updates averaged over independent simulated flights, against their 95% chi-square bounds.

Usage::

    .venv/bin/python scripts/ekf_montecarlo.py [--runs 50] [--scenario paper_uav]
        [--estimator ekf] [--states paper25] [--after 30] [--duration S] [--blocks]
        [--seed0 1000] [--consider-states gyro_misalign] [--legacy-belief] [--set key=value ...]
        [--truth key=value ...]

The filter is told the log's noise spec, which for simulated flights is the simulator's belief
(``slamnav.sim.imu_errors.belief``): turn-on bias sigma, in-run instability, correlation time and
the misalignment sigmas of the grade (class-typical figures, never the drawn values).
``--legacy-belief`` replaces it by what the simulator told estimators before the noise spec had
turn-on and misalignment fields (:func:`legacy_belief`: the turn-on sigma as the one
Gauss-Markov bias sigma, misalignments unknown), for before/after comparisons.

``--truth KEY=VALUE`` overrides one of the simulator's ``[imu.errors]`` magnitudes (e.g.
``gyro_misalignment_mrad=0.0``) for an ablation: which simulated error source a NEES deficit
comes from. The belief follows (the filter is told the changed magnitude).

Run i uses seed ``seed0 + i``. Each run simulates the scenario with its own seed (new instrument errors, noise, GNSS errors)
and runs the estimator on the log without truth. At every covariance epoch the NEES
``e^T P^-1 e`` of ``e = [dp_n, dv_n, dtheta_n]`` (estimate minus truth, the project's attitude
convention) is averaged over the runs; the average of M runs of a consistent 9-state filter lies
inside ``chi2.ppf([0.025, 0.975], 9 M) / M`` at 95% of the epochs. Likewise the NIS (dof 6 with
velocity). Reported: the fraction of epochs after ``--after`` seconds inside the bounds (the
quality bar is >= 90%), and the mean NEES/NIS. ``--blocks`` adds the diagnosis table: the
M-run mean NEES of each block (horizontal / vertical position and velocity, tilt, heading; each
block's own marginal covariance, so the blocks do not sum exactly to the total) in time windows.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.stats import chi2

from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.configtools import parse_overrides
from slamnav.ekf.estimator import make_estimator
from slamnav.eval.consistency import nees_quadratic
from slamnav.eval.errors import errors_at_cov_epochs
from slamnav.sim.ablation import legacy_belief, with_imu_errors


#: diagnosis blocks of the 9 navigation states [dp_n, dv_n, dtheta_n]
BLOCKS = {"posH": [0, 1], "posV": [2], "velH": [3, 4], "velV": [5], "tilt": [6, 7], "head": [8]}
WINDOWS = (30, 60, 80, 120, 140, 170, 200, 230, 260, 280, 300, 320, 345)


def nees(e, P, idx=None):
    """NEES of the states ``idx`` (all 9 by default) per epoch."""
    if idx is not None:
        e, P = e[..., idx], P[..., idx, :][..., idx]
    return nees_quadratic(e, P)


def ekf_overrides(states, consider_states=None, sets=()) -> dict:
    """The [ekf] fields of the command line: ``--states``, ``--consider-states`` and
    ``--set KEY=VALUE`` (TOML values)."""
    over = {"states": states}
    if consider_states is not None:
        over["consider_states"] = consider_states
    return {**over, **parse_overrides(sets)}


def run_one(sc, seed, cfg, estimator, duration, legacy=False):
    import dataclasses
    from slamnav.sim import simulate
    log = simulate(sc, seed=seed, duration_s=duration)
    run_log = log.without_truth()
    if legacy:
        run_log = run_log.replace(meta=dataclasses.replace(
            run_log.meta, imu_noise=legacy_belief(run_log.meta.imu_noise)))
    res = make_estimator(estimator).run(run_log, cfg)
    tr = res.trajectory
    nis = res.diagnostics.series["gnss_nis"]
    e = errors_at_cov_epochs(tr, log.truth)
    blocks = {b: nees(e, tr.nav_cov, i) for b, i in BLOCKS.items()}
    return tr.cov_t, nees(e, tr.nav_cov), nis.t, np.asarray(nis.values, float), blocks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--scenario", default="paper_uav")
    ap.add_argument("--estimator", default="ekf")
    ap.add_argument("--states", default="paper25")
    ap.add_argument("--after", type=float, default=30.0, help="convergence time excluded, s")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--blocks", action="store_true", help="per-block NEES in time windows")
    ap.add_argument("--seed0", type=int, nargs="+", default=[1000],
                    help="seed of the first run; several: one set of --runs runs each, "
                         "reported per set and pooled")
    ap.add_argument("--consider-states", default=None,
                    help="ekf.consider_states (default: the EkfConfig default)")
    ap.add_argument("--legacy-belief", action="store_true",
                    help="tell the filter the pre-turn-on noise spec (legacy_belief)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="any other [ekf] field, value parsed as TOML (repeatable)")
    ap.add_argument("--truth", action="append", default=[], metavar="KEY=VALUE",
                    help="override a simulated [imu.errors] magnitude (ablation; repeatable)")
    args = ap.parse_args()
    from slamnav.sim import load_scenario, scenario_path
    sc = with_imu_errors(load_scenario(scenario_path(args.scenario)), parse_overrides(args.truth))
    over = ekf_overrides(args.states, args.consider_states, args.set)
    cfg = SlamnavConfig(ekf=EkfConfig(**over))
    t0 = time.perf_counter()
    sets = [run_set(sc, s0, args, cfg) for s0 in args.seed0]
    wall = time.perf_counter() - t0
    print(f"scenario {args.scenario}, estimator {args.estimator}, states {args.states}, "
          f"consider states {cfg.ekf.consider_states!r}, {args.runs} runs per set, "
          f"{len(sets)} set(s), {wall:.0f} s wall")
    if len(over) > 1:
        print(f"[ekf] overrides: {over}")
    if args.truth:
        print(f"simulated [imu.errors] overrides: {args.truth}")
    if args.legacy_belief:
        print("noise spec: legacy belief (turn-on sigma as the Gauss-Markov sigma)")
    for s0, st in zip(args.seed0, sets):
        report(st, f"seeds {s0}-{s0 + args.runs - 1}", args)
    if len(sets) > 1:
        pooled = {k: np.concatenate([trim(st[k], min(x[k].shape[1] for x in sets))
                                     for st in sets]) for k in ("nees", "nis")}
        m = pooled["nees"].shape[1]
        pooled["blk"] = {b: np.concatenate([st["blk"][b][:, :m] for st in sets]) for b in BLOCKS}
        pooled["ct"], pooled["nt"] = sets[0]["ct"][:m], sets[0]["nt"][:pooled["nis"].shape[1]]
        report(pooled, f"pooled, {len(sets)} sets", args)


def trim(a, m):
    return a[:, :m]


def run_set(sc, seed0, args, cfg) -> dict:
    """NEES / NIS series of ``args.runs`` runs from ``seed0``: arrays (runs, epochs)."""
    nees, nis = [], []
    blk = {b: [] for b in BLOCKS}
    ct = nt = None
    for s in range(args.runs):
        ct_s, ne, nt_s, ni, bl = run_one(sc, seed0 + s, cfg, args.estimator, args.duration,
                                        args.legacy_belief)
        if ct is None:
            ct, nt = ct_s, nt_s
        nees.append(ne)
        nis.append(ni)
        for b in BLOCKS:
            blk[b].append(bl[b])
    m = min(a.size for a in nees)
    k = min(a.size for a in nis)
    return {"nees": np.array([a[:m] for a in nees]), "nis": np.array([a[:k] for a in nis]),
            "blk": {b: np.array([a[:m] for a in v]) for b, v in blk.items()},
            "ct": ct[:m], "nt": nt[:k]}


def report(st, title, args) -> None:
    """The bar's statistics of one set (or of pooled sets) and, with --blocks, the diagnosis."""
    A, B, ct, nt = st["nees"], st["nis"], st["ct"], st["nt"]
    M = A.shape[0]
    lo9, hi9 = chi2.ppf([0.025, 0.975], 9 * M) / M
    lo6, hi6 = chi2.ppf([0.025, 0.975], 6 * M) / M
    an, bn = A.mean(0), B.mean(0)
    sel_n, sel_i = ct >= args.after, nt >= args.after
    in_n = np.mean((an[sel_n] >= lo9) & (an[sel_n] <= hi9))
    in_i = np.mean((bn[sel_i] >= lo6) & (bn[sel_i] <= hi6))
    print(f"\n{title}: {M} runs")
    print(f"{'statistic':10s} {'dof':>4s} {'mean':>8s} {'95% bounds of the M-run mean':>30s} "
          f"{'epochs inside':>14s}")
    print(f"{'NEES nav':10s} {9:4d} {an[sel_n].mean():8.2f} {f'[{lo9:.2f}, {hi9:.2f}]':>30s} "
          f"{100 * in_n:13.1f}%")
    print(f"{'NIS gnss':10s} {6:4d} {bn[sel_i].mean():8.2f} {f'[{lo6:.2f}, {hi6:.2f}]':>30s} "
          f"{100 * in_i:13.1f}%")
    print(f"NEES epochs above the upper bound: {100 * np.mean(an[sel_n] > hi9):.1f}%, below the "
          f"lower: {100 * np.mean(an[sel_n] < lo9):.1f}%")
    if args.blocks:
        bm = {b: v.mean(0) for b, v in st["blk"].items()}
        print("mean NEES per block (dof " + ", ".join(f"{b} {len(i)}" for b, i in BLOCKS.items())
              + ") and of all 9, in time windows (s):")
        print(f"{'window':>9s} " + " ".join(f"{b:>6s}" for b in BLOCKS) + f" {'all':>6s}")
        for a0, a1 in zip(WINDOWS[:-1], WINDOWS[1:]):
            w = (ct >= a0) & (ct < a1)
            if w.any():
                print(f"{a0:4d}-{a1:<4d} " + " ".join(f"{bm[b][w].mean():6.2f}" for b in BLOCKS)
                      + f" {an[w].mean():6.2f}")

if __name__ == "__main__":
    main()
