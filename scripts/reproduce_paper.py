"""Reproduce the paper's results (Doronin et al. 2012) on the paper_uav flight.

Usage::

    .venv/bin/python scripts/reproduce_paper.py [--seed 1] [--states paper25]
        [--fig docs/img/paper_fig1.png]

Prints three tables and draws Fig. 1:

1. **Convergence of coordinates and velocity**: the first time after which the errors stay at
   GNSS level (|dp| < 3 sigma of the GNSS position, |dv| < 3 sigma of the GNSS velocity) until the
   outage; with the data-driven initialisation (which starts at a GNSS fix) and from an initial
   state deliberately off by 30 m, 2 m/s, 1 deg of tilt and 5 deg of heading.
2. **Settling of the instrument-error estimates**: for every estimated instrument error the time
   after which the estimate stays within 20% of its prior 1-sigma of its value at the end of the
   first GNSS session (t = 200 s), and the sigma reduction at that time.
3. **Systematic errors with and without GNSS** (the paper's "about tenfold with >= 150 s of
   GNSS"): over the 60 s GNSS outage (200-260 s), free-inertial navigation started from the
   filter's state at 200 s, (a) uncorrected ("unaided": the raw instrument errors) and (b) with
   the instrument errors the filter estimated during the preceding 200 s of GNSS (what its closed
   loop feeds back); same IMU data and the same initial state, so the difference is the
   systematic (instrument) error left. Ratio = unaided / aided drift at 260 s. The same from the
   true state at 200 s is printed too (a lower bound, see the note it prints). Both again on
   the flight's noise-free twin (the same seed without the IMU's white noise: the same drawn
   instrument errors), which isolates the systematic part: the angle random walk's drift is
   the same with or without calibration. ``--seeds N`` prints the RMS over N flights, with the
   filter's own predicted drift and the angle random walk's share.

Fig. 1: the latitude error and the north velocity error (the paper's x axis) of the forward
filter against time, with its +-3 sigma bounds; the outage is shaded.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from slamnav import frames, geo
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.configtools import parse_overrides
from slamnav.ekf.estimator import forward_filter
from slamnav.eval.outage_drift import (AIDED, UNAIDED, ensemble_drifts, free_inertial, noise_free,
                                       outage_drifts, outage_samples, params_at, rms_ratio)
from slamnav.ins.mechanization import NavState
from slamnav.sim.ablation import legacy_belief, with_imu_errors
from slamnav.units import RATIO_TO_PPM, RPS_TO_DPH

ROOT = Path(__file__).resolve().parents[1]

T_OUT0, T_OUT1 = 200.0, 260.0
PARAM_NAMES = [f"{b}_{a}" for b in ("gyro_bias", "gyro_scale", "accel_bias", "accel_scale",
                                     "accel_misalign", "gyro_gdep") for a in "xyz"]
PARAM_UNITS = {"gyro_bias": (RPS_TO_DPH, "deg/h"), "gyro_scale": (RATIO_TO_PPM, "ppm"),
               "accel_bias": (1 / 9.80665e-3, "mg"), "accel_scale": (RATIO_TO_PPM, "ppm"),
               "accel_misalign": (1e3, "mrad"), "gyro_gdep": (RPS_TO_DPH, "deg/h/g")}


def first_time_staying(t, ok, t_end):
    """First t after which ``ok`` holds at every sample up to t_end (nan if never)."""
    sel = t < t_end
    bad = np.flatnonzero(sel & ~ok)
    if bad.size == 0:
        return float(t[0])
    k = bad[-1] + 1
    return float(t[k]) if k < sel.sum() else math.nan


def arw_drift_rms(sc, T):
    """RMS horizontal position error the gyro's angle random walk alone causes over T s of free
    inertial flight (tilt random walk ARW W(t), position g ARW int int W: variance
    g^2 ARW^2 T^5 / 20 per horizontal axis), m."""
    from slamnav.sim import imu_errors
    arw = imu_errors.magnitudes(sc.imu).gyro_arw_deg_per_sqrt_h * math.pi / 180.0 / 60.0
    return math.sqrt(2.0) * 9.81 * arw * T ** 2.5 / math.sqrt(20.0)


def drift_attribution(sc, cfg, seeds) -> None:
    """Attribution of the aided outage drift of section 3: the free-inertial drift over the 60 s
    outage with the filter's instrument-error estimates at 200 s, started from the filter's
    state, from it with the true yaw, with the true attitude, and with the true attitude and
    velocity; per seed and the RMS over the seeds."""
    from slamnav.sim import simulate
    res = {k: [] for k in ("filter", "true_yaw", "true_att", "true_att_vel")}
    for seed in seeds:
        log = simulate(sc, seed=seed)
        t, fwd, _layout, _align = run_filter(log, cfg)
        tr = log.truth
        k200, k260 = outage_samples(t, (T_OUT0, T_OUT1))
        par, nav = params_at(fwd, t, k200), fwd.nav[k200]
        q_f = nav[6:10]
        e_f, e_t = frames.quat_to_euler(q_f), frames.quat_to_euler(tr.q_nb[k200])
        q_yaw = frames.euler_to_quat(np.array([e_f[0], e_f[1], e_t[2]]))
        variants = {"filter": (nav[0:3], nav[3:6], q_f), "true_yaw": (nav[0:3], nav[3:6], q_yaw),
                    "true_att": (nav[0:3], nav[3:6], tr.q_nb[k200]),
                    "true_att_vel": (nav[0:3], tr.vel_n[k200], tr.q_nb[k200])}
        for k, (lla, v, q) in variants.items():
            p, _v, _ = free_inertial(log, k200, k260, par, cfg.ekf.rate_integration,
                                     NavState(lla, v, q))
            res[k].append(np.hypot(p[-1, 0], p[-1, 1]))
        yaw_err = np.degrees(frames.attitude_error_n(frames.quat_to_dcm(q_f[None]),
                                                     tr.R_nb[k200:k200 + 1]))[0].round(3)
        print(seed, " ".join(f"{k}={res[k][-1]:.2f}" for k in res), "yaw err deg", yaw_err,
              flush=True)
    for k in res:
        print(k, "RMS horiz drift", np.sqrt(np.mean(np.square(res[k]))).round(2))


def ensemble(args, sc, cfg) -> None:
    """Section 3 over ``args.seeds`` flights (seeds ``args.seed`` ...): the RMS over the flights
    of the unaided and of the aided drift and their ratio — the ensemble form of "the systematic
    errors are reduced about tenfold" (one flight's ratio is a single draw: when the raw errors of
    a flight happen to cancel over the outage its unaided drift is small and its ratio too).
    Twice: on the recorded IMU data (all errors, white noise included), and on its noise-free
    twin (the same drawn instrument errors without ARW/VRW: the systematic part alone, which is
    what GNSS calibration can reduce; the white noise's drift is the same aided or not)."""
    rows, pred = ensemble_drifts(sc, cfg, range(args.seed, args.seed + args.seeds), (T_OUT0, T_OUT1))
    print(f"3. Systematic INS errors over {args.seeds} flights (seeds {args.seed}-"
          f"{args.seed + args.seeds - 1}): free-inertial drift over the 60 s outage "
          f"({T_OUT0:.0f}-{T_OUT1:.0f} s; 'filter@200s' = the filter's state at its start)")
    print(f"{'IMU data':16s} {'start state':12s} {'':32s} {'horiz pos m':>11s} {'vert pos m':>10s} "
          f"{'horiz vel m/s':>13s}")
    for (kind, sname), pairs in rows.items():
        un = np.array([a for a, _ in pairs])
        ai = np.array([b for _, b in pairs])
        rms_u, rms_a = np.sqrt(np.mean(un ** 2, 0)), np.sqrt(np.mean(ai ** 2, 0))
        per = un / ai
        for label, vals, f in ((f"RMS {UNAIDED}", rms_u, ".2f"), (f"RMS {AIDED}", rms_a, ".2f"),
                               ("ratio of the RMS", rms_ratio(pairs), ".1f"),
                               ("per-flight ratio: median", np.median(per, 0), ".1f"),
                               ("per-flight ratio: minimum", per.min(0), ".1f"),
                               ("flights with ratio >= 10", (per >= 10).sum(0), ".0f")):
            print(f"{kind:16s} {sname:12s} {label[:32]:32s} {vals[0]:11{f}} {vals[1]:10{f}} "
                  f"{vals[2]:13{f}}")
    print(f"the filter's own prediction of the aided horizontal drift (RMS over the flights of "
          f"its position sigma at {T_OUT1:.0f} s): {math.sqrt(np.mean(pred)):.2f} m; the gyro's angle "
          f"random walk alone gives {arw_drift_rms(sc, T_OUT1 - T_OUT0):.2f} m RMS over 60 s")


def sensitivity_scenario(sc, args):
    """paper_uav with the --gnss-vel-sigma and --longer-calibration changes (the outage times
    T_OUT0 / T_OUT1 move with the latter)."""
    import dataclasses
    global T_OUT0, T_OUT1
    if args.gnss_vel_sigma:
        sc = dataclasses.replace(sc, gnss=dataclasses.replace(
            sc.gnss, vel_sigma_mps=tuple(args.gnss_vel_sigma)))
    if args.longer_calibration:
        if not args.seeds:
            raise SystemExit("--longer-calibration needs --seeds")
        seg = list(sc.segment)
        first = seg[0]
        seg[0] = dataclasses.replace(first, duration_s=first.duration_s + args.longer_calibration)
        seg[-1] = dataclasses.replace(first, duration_s=80.0)
        T_OUT0, T_OUT1 = T_OUT0 + args.longer_calibration, T_OUT1 + args.longer_calibration
        sc = dataclasses.replace(sc, segment=tuple(seg), gnss=dataclasses.replace(
            sc.gnss, outages=((T_OUT0, T_OUT1),)))
    if args.truth or args.gnss_vel_sigma or args.longer_calibration:
        print(f"sensitivity run: --truth {args.truth} --gnss-vel-sigma {args.gnss_vel_sigma} "
              f"--longer-calibration {args.longer_calibration}; outage {T_OUT0:.0f}-{T_OUT1:.0f} s")
    return sc


def run_filter(log, cfg):
    """The forward filter of ``slamnav run -e ekf`` on the log without its truth."""
    inp, fwd = forward_filter(log.without_truth(), cfg.ekf, cfg.aircraft)
    return inp.t, fwd, inp.layout, inp.align


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--states", default="paper25")
    ap.add_argument("--fig", default=str(ROOT / "docs" / "img" / "paper_fig1.png"))
    ap.add_argument("--legacy-belief", action="store_true",
                    help="tell the filter the pre-turn-on noise spec "
                         "(slamnav.sim.ablation.legacy_belief)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="any other [ekf] field, value parsed as TOML (repeatable)")
    ap.add_argument("--drift-attribution", type=int, default=0, metavar="N",
                    help="only the attribution of the aided outage drift (section 3) over N "
                         "flights from --seed (docs/ekf.md; 20 from seed 1 there)")
    ap.add_argument("--seeds", type=int, default=0,
                    help="only section 3, over this many flights from --seed: RMS over the flights")
    ap.add_argument("--truth", action="append", default=[], metavar="KEY=VALUE",
                    help="override a simulated [imu.errors] magnitude, e.g. "
                         "gyro_arw_deg_per_sqrt_h=0.0625 (sensitivity; repeatable)")
    ap.add_argument("--gnss-vel-sigma", type=float, nargs=3, default=None, metavar="MPS",
                    help="simulated GNSS velocity sigma N E D (sensitivity)")
    ap.add_argument("--longer-calibration", type=float, default=0.0, metavar="S",
                    help="with --seeds: S s more straight flight before the outage (the first "
                         "segment lengthened, the outage shifted by S, the terminal phase "
                         "replaced by 80 s of straight flight so the plan stays flyable)")
    args = ap.parse_args()
    from slamnav.sim import load_scenario, scenario_path, simulate
    sc = sensitivity_scenario(with_imu_errors(load_scenario(scenario_path("paper_uav")),
                                              parse_overrides(args.truth)), args)
    log = simulate(sc, seed=args.seed)
    if args.legacy_belief:
        import dataclasses
        log = log.replace(meta=dataclasses.replace(
            log.meta, imu_noise=legacy_belief(log.meta.imu_noise)))
        print("noise spec: legacy belief (turn-on sigma as the Gauss-Markov sigma)")
    over = {"states": args.states, **parse_overrides(args.set)}
    cfg = SlamnavConfig(ekf=EkfConfig(**over))
    if len(over) > 1:
        print(f"[ekf] overrides: {over}")
    if args.seeds:
        ensemble(args, sc, cfg)
        return
    if args.drift_attribution:
        drift_attribution(sc, cfg, range(args.seed, args.seed + args.drift_attribution))
        return
    t, fwd, layout, align = run_filter(log, cfg)
    tr = log.truth
    nav = fwd.nav
    dp = geo.lla_diff_to_ned(nav[:, 0:3], tr.lla)
    dv = nav[:, 3:6] - tr.vel_n
    print(f"paper_uav, seed {args.seed}, {layout.n} states ({'+'.join(layout.names()[3:])}), "
          f"{layout.n_noise} noise inputs; IMU {log.meta.imu_noise.preset}; alignment: {align.method}")
    # ---- 1. convergence
    sp = np.array(sc.gnss.pos_sigma_m)
    sv = np.array(sc.gnss.vel_sigma_mps)
    # a second run from a deliberately wrong initial state (the paper's random alignment and
    # initial-condition errors): 30 m, 2 m/s, 1 deg tilt, 5 deg heading
    rpy0 = np.degrees(frames.quat_to_euler(tr.q_nb[0])) + np.array([1.0, -1.0, 5.0])
    lla0 = geo.ned_offset_to_lla(tr.lla[0], np.array([30.0, -20.0, 10.0]))
    cfg_bad = SlamnavConfig(ekf=EkfConfig(
        states=args.states, init_mode="config",
        init_lla_deg=(math.degrees(lla0[0]), math.degrees(lla0[1]), float(lla0[2])),
        init_vel_n=tuple(float(x) for x in tr.vel_n[0] + np.array([2.0, -1.5, 0.5])),
        init_rpy_deg=tuple(float(x) for x in rpy0), init_pos_sigma_m=30.0, init_vel_sigma_mps=2.0,
        init_att_sigma_deg=(1.0, 1.0, 5.0)))
    tb, fwd_b, _, _ = run_filter(log, cfg_bad)
    dp_b = geo.lla_diff_to_ned(fwd_b.nav[:, 0:3], tr.lla)
    dv_b = fwd_b.nav[:, 3:6] - tr.vel_n
    print("\n1. Convergence of coordinates and velocity: first time after which the errors stay "
          "below 3 sigma of the GNSS until the outage")
    print(f"{'quantity':12s} {'GNSS 3 sigma':>13s} {'data-driven init':>17s} "
          f"{'init off by 30 m, 2 m/s, 1/5 deg':>33s} {'RMS 10-200 s':>13s}")
    sel = (t >= 10) & (t < T_OUT0)
    for i, nm in enumerate(("north", "east", "down")):
        tc = first_time_staying(t, np.abs(dp[:, i]) < 3 * sp[i], T_OUT0)
        tcb = first_time_staying(tb, np.abs(dp_b[:, i]) < 3 * sp[i], T_OUT0)
        print(f"{'pos ' + nm:12s} {3 * sp[i]:11.2f} m {tc:15.1f} s {tcb:31.1f} s "
              f"{np.sqrt(np.mean(dp[sel, i] ** 2)):11.2f} m")
    for i, nm in enumerate(("north", "east", "down")):
        tc = first_time_staying(t, np.abs(dv[:, i]) < 3 * sv[i], T_OUT0)
        tcb = first_time_staying(tb, np.abs(dv_b[:, i]) < 3 * sv[i], T_OUT0)
        print(f"{'vel ' + nm:12s} {3 * sv[i]:9.2f} m/s {tc:15.1f} s {tcb:31.1f} s "
              f"{np.sqrt(np.mean(dv[sel, i] ** 2)):9.3f} m/s")
    da_b = np.degrees(frames.attitude_error_n(frames.quat_to_dcm(fwd_b.nav[:, 6:10]), tr.R_nb))
    print("(the first fix, at t = 0, already pulls position and velocity to GNSS level; the "
          "attitude of the run with the wrong initial state converges over the manoeuvres:)")
    print(f"{'t, s':>8s} " + " ".join(f"{x:>7.0f}" for x in (0, 5, 10, 30, 60, 120, 190)))
    kk = np.searchsorted(tb, [0, 5, 10, 30, 60, 120, 190])
    print(f"{'tilt deg':>8s} " + " ".join(f"{np.hypot(*da_b[k, :2]):7.3f}" for k in kk))
    print(f"{'yaw deg':>8s} " + " ".join(f"{abs(da_b[k, 2]):7.3f}" for k in kk))
    # ---- 2. settling of the instrument-error estimates
    print("\n2. Settling of the instrument-error estimates (stay within 0.2 prior-sigma of the "
          "value at 200 s)")
    print(f"{'state':22s} {'estimate@200s':>14s} {'settled at':>11s} {'sigma@140s/prior':>17s}")
    ks = np.searchsorted(fwd.par_k, np.arange(t.size), side="right") - 1
    par_t = fwd.par_hist[ks]
    k200 = int(np.searchsorted(t, T_OUT0, side="right")) - 1  # the last fix before the outage
    e140 = np.searchsorted(t[fwd.ep_k], 140.0)
    settle = []
    for s, j in enumerate(layout.par_index):
        col = 9 + s
        name = PARAM_NAMES[j]
        scale, unit = PARAM_UNITS[name.rsplit("_", 1)[0]]
        prior = layout.sigma0[col]
        ok = np.abs(par_t[:, j] - par_t[k200, j]) < 0.2 * prior
        ts = first_time_staying(t, ok, T_OUT0)
        settle.append(ts)
        red = math.sqrt(fwd.P_plus[e140][col, col]) / prior
        print(f"{name:22s} {par_t[k200, j] * scale:9.3f} {unit:<5s}{ts:8.1f} s {red:15.2f}")
    obs = np.array([math.sqrt(fwd.P_plus[e140][9 + s, 9 + s]) / layout.sigma0[9 + s] < 0.8
                    for s in range(layout.par_index.size)])
    print(f"median settling time of the observable states (sigma@140s < 0.8 prior): "
          f"{np.nanmedian(np.array(settle)[obs]):.0f} s")
    # ---- 3. systematic errors with and without GNSS calibration
    k260 = int(np.searchsorted(t, T_OUT1))
    print("\n3. Systematic INS errors: free-inertial drift over the 60 s outage (200-260 s), same IMU "
          "data, raw vs estimated instrument errors")
    print(f"{'start state':12s} {'instrument errors':34s} {'horiz pos m':>11s} {'vert pos m':>10s} "
          f"{'horiz vel m/s':>13s}")
    imu0 = simulate(noise_free(sc), seed=args.seed).imu
    for imu in (None, imu0):
        if imu is not None:
            print("same flight, same drawn instrument errors, IMU white noise removed:")
        for sname, drift in outage_drifts(log, t, fwd, cfg, k200, k260, imu).items():
            for label, d in drift.items():
                print(f"{sname:12s} {label:34s} {d[0]:11.2f} {d[1]:10.2f} {d[2]:13.3f}")
            r = [a_ / b_ for a_, b_ in zip(*drift.values())]
            print(f"{sname:12s} {'ratio unaided / aided':34s} {r[0]:11.1f} {r[1]:10.1f} "
                  f"{r[2]:13.1f}")
    print("(from the filter's own state the estimated instrument errors and the state's correlated "
          "tilt/velocity errors compensate each other, as in the closed loop; from the true state "
          "that compensation is broken, so the ratio there is a lower bound)")
    if args.fig:
        draw_fig1(t, dp, dv, fwd, nav, args.fig)
        print(f"\nFig. 1 written to {args.fig}")


def draw_fig1(t, dp, dv, fwd, nav, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    r_m, _ = geo.radii(nav[:, 0])
    to_arcsec = 180 / math.pi * 3600 / (r_m + nav[:, 2])
    k0 = fwd.k0
    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    dphi = dp[k0:, 0] * to_arcsec[k0:]
    s_phi = 3 * fwd.sig[k0:, 0] * to_arcsec[k0:]
    for a_, y, s, lab, unit in ((ax[0], dphi, s_phi, r"$\Delta\varphi$", "arcsec"),
                                 (ax[1], dv[k0:, 0], 3 * fwd.sig[k0:, 3], r"$\Delta V_x$ (north)", "m/s")):
        a_.fill_between(t[k0:], -s, s, color="tab:blue", alpha=0.2, label=r"$\pm 3\sigma$ (filter)")
        a_.plot(t[k0:], y, color="tab:red", lw=0.8, label="error (estimate - truth)")
        a_.axvspan(T_OUT0, T_OUT1, color="0.85", zorder=0, label="GNSS outage")
        a_.set_ylabel(f"{lab}, {unit}")
        a_.grid(alpha=0.3)
        lim = np.percentile(np.abs(s[t[k0:] > 5]), 99.5) * 1.3
        a_.set_ylim(-lim, lim)
    ax[0].legend(loc="upper left", fontsize=8)
    ax[0].set_title("paper_uav: errors of the loosely coupled INS/GNSS EKF (cf. Fig. 1 of the paper)")
    ax[1].set_xlabel("flight time, s")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
