"""Benchmarks of the GTSAM backend (never timed tests).

    .venv/bin/python scripts/bench_graph.py compare paper_uav [--seed 0] [--est ekf batch isam2]
    .venv/bin/python scripts/bench_graph.py speed [--duration 3600] [--gnss-hz 10] [--scenario NAME]
        (e.g. --scenario survey_grid --est isam2 fixed-lag: the online solvers with landmarks)
        [--config A.toml B.toml]: each configuration in turn on the same log (before/after)
    .venv/bin/python scripts/bench_graph.py walk [--outage 20] [--count 3] [--est ekf batch isam2]

``compare`` simulates a scenario and prints, per estimator, wall time, 3D RMS position error and
the maximum error inside each GNSS outage (gaps > 1 s between fixes), with ratios to the first
estimator. ``speed`` runs batch, isam2 and fixed-lag on a long flight (default: a generated
200 Hz racetrack of ``--duration`` seconds with GNSS at ``--gnss-hz``) and prints wall time, real-time factor, update latency median/p95/max
and, for fixed-lag, the resident memory sampled over the run. ``walk`` runs the shipped real
walk log (datasets/real/rtklib_walk_0827, consumer MEMS, 4 Hz RTK) with simulated outages and prints the
per-outage maximum horizontal error against the withheld RTK-fixed positions.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import threading
import time
from pathlib import Path

import numpy as np

from slamnav import geo
from slamnav.config import default_config, load_config
from slamnav.estimator import get_estimator
from slamnav.progress import Progress
from slamnav.resources import walk_manifest
from slamnav.sim import load_scenario, scenario_path, simulate


def _errors(tr, truth):
    idx = np.clip(np.searchsorted(truth.t, tr.t), 0, truth.t.size - 1)
    ok = np.abs(truth.t[idx] - tr.t) < 1e-6
    e = geo.lla_diff_to_ned(tr.lla[ok], truth.lla[idx[ok]])
    return tr.t[ok], np.linalg.norm(e, axis=1)


def _nees3(tr, truth):
    """Mean position NEES per degree of freedom against truth, from the output's north/east/
    down sigmas (rows with sigmas; the NED cross-covariances are not in the trajectory)."""
    if tr.pos_sigma_n is None:
        return float("nan")
    idx = np.clip(np.searchsorted(truth.t, tr.t), 0, truth.t.size - 1)
    ok = (np.abs(truth.t[idx] - tr.t) < 1e-6) & np.isfinite(tr.pos_sigma_n).all(axis=1)
    e = geo.lla_diff_to_ned(tr.lla[ok], truth.lla[idx[ok]])
    return float(np.mean(np.sum((e / tr.pos_sigma_n[ok]) ** 2, axis=1)) / 3.0)


def _outages(log):
    g = log.gnss.t
    d = np.diff(g)
    return [(float(g[i]), float(g[i + 1])) for i in np.flatnonzero(d > 1.0)]


def compare(a):
    log = simulate(load_scenario(scenario_path(a.scenario)), seed=a.seed,
                   duration_s=a.duration)
    outs = _outages(log)
    print(f"{a.scenario}: {log.duration_s:.0f} s, IMU {log.imu.rate_hz:.0f} Hz "
          f"({log.meta.imu_noise.preset}), {len(log.gnss)} fixes, outages {outs}")
    rows = []
    runs = [(name, True) for name in a.est]
    if a.without_landmarks:
        runs += [(name, False) for name in a.est if name != "ekf"]
    for name, use_lm in runs:
        cfg = default_config()
        cfg = dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, use_landmarks=use_lm))
        t0 = time.perf_counter()
        r = get_estimator(name).run(log, cfg, Progress())
        wall = time.perf_counter() - t0
        tag = "" if use_lm else "-nolm"
        if r.landmark_map is not None and log.landmarks_truth is not None:
            m, tru = r.landmark_map, log.landmarks_truth
            idx = np.searchsorted(tru.landmark_id, m.landmark_id)
            d = geo.lla_diff_to_ned(m.lla, tru.lla[idx])
            msg = f"  {name}{tag}: map of {len(m)} landmarks, RMSE {np.sqrt(np.mean(np.sum(d**2, 1))):.3f} m"
            if m.sigma_n is not None:
                msg += f", NEES/3 {np.mean(np.sum((d / m.sigma_n) ** 2, 1)) / 3:.2f}"
            print(msg, flush=True)
        for label, tr in [(name + tag, r.trajectory)] + [(f"{name}{tag}[{k}]", v) for k, v in r.extra_trajectories.items()]:
            t, n = _errors(tr, log.truth)
            omax = [float(n[(t > o0) & (t < o1)].max()) for o0, o1 in outs]
            rows.append((label, wall, float(np.sqrt(np.mean(n**2))), omax))
    base = rows[0]
    for label, wall, rms, omax in rows:
        om = ", ".join(f"{x:.2f}" for x in omax)
        ratio = ", ".join(f"{b / x:.1f}x" for b, x in zip(base[3], omax))
        print(f"  {label:18s} wall {wall:6.1f} s  rms3d {rms:7.3f} m ({base[2] / rms:5.1f}x)  "
              f"outage max [{om}] m ({ratio} vs {base[0]})", flush=True)


def _cpu_s() -> float:
    """User + system CPU seconds of this process (less sensitive than wall time to the other
    jobs sharing the machine's cores)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def long_flight_toml(duration_s: float, gnss_hz: float) -> str:
    """A racetrack flight of ``duration_s`` (straight 60 s / 180 deg turn at 3 deg/s), 200 Hz
    tactical IMU, GNSS at ``gnss_hz`` with 60 s outages every 15 minutes."""
    n = int(np.ceil(duration_s / 120.0))
    seg = "".join('[[segment]]\nkind = "straight"\nduration_s = 60.0\n\n'
                  f'[[segment]]\nkind = "turn"\nturn_deg = {180.0 if i % 2 == 0 else -180.0}\n'
                  'rate_dps = 3.0\n\n' for i in range(n))
    outs = ", ".join(f"[{t:.1f}, {t + 60.0:.1f}]" for t in np.arange(600.0, duration_s - 100, 900.0))
    return f"""name = "bench_long"
description = "benchmark racetrack"
[start]
lat_deg = 55.75
lon_deg = 37.62
h_m = 600.0
speed_mps = 40.0
heading_deg = 45.0
flight_path_deg = 0.0
[airframe]
max_load_g = 3.0
max_bank_deg = 50.0
min_speed_mps = 25.0
max_speed_mps = 70.0
{seg}
[imu]
rate_hz = 200.0
grade = "tactical"
[gnss]
rate_hz = {gnss_hz}
lever_arm_m = [0.4, 0.0, -0.3]
pos_sigma_m = [1.5, 1.5, 3.0]
vel_sigma_mps = [0.05, 0.05, 0.1]
outages = [{outs}]
"""


def speed(a):
    if a.scenario == "racetrack":
        from slamnav.sim import loads_scenario
        a.duration = a.duration or 3600.0
        sc = loads_scenario(long_flight_toml(a.duration, a.gnss_hz))
    else:  # a shipped scenario: its own length unless --duration cuts it
        sc = load_scenario(scenario_path(a.scenario))
    log = simulate(sc, seed=a.seed, duration_s=a.duration)
    outs = _outages(log)
    print(f"{a.scenario}: {log.duration_s:.0f} s, IMU {log.imu.rate_hz:.0f} Hz, {len(log.gnss)} fixes "
          f"({len(log.gnss) / log.duration_s:.1f} Hz)")
    configs = [(Path(c).stem, load_config(c)) for c in a.config] or [("default", default_config())]
    for name, (tag, cfg) in ((n, c) for n in a.est for c in configs):
        samples: list[float] = []
        stop = threading.Event()

        def sample():
            while not stop.is_set():
                samples.append(_rss_mb())
                stop.wait(1.0)

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        t0, c0 = time.perf_counter(), _cpu_s()
        r = get_estimator(name).run(log, cfg, Progress())
        wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
        stop.set()
        th.join()
        lat = r.diagnostics.latencies_s
        msg = (f"  {name:10s} [{tag}] wall {wall:7.1f} s  ({log.duration_s / wall:6.1f}x real time; CPU "
               f"{cpu:.1f} s, {log.duration_s / cpu:.1f}x)  load {os.getloadavg()[0]:.1f}")
        if lat is not None:
            msg += (f"  latency median {np.median(lat) * 1e3:.2f} ms p95 "
                    f"{np.percentile(lat, 95) * 1e3:.2f} ms max {lat.max() * 1e3:.1f} ms")
        if samples:
            q = len(samples) // 4 or 1
            msg += (f"  RSS first quarter {np.mean(samples[:q]):.0f} MB, last quarter "
                    f"{np.mean(samples[-q:]):.0f} MB")
        for label, tr in [("", r.trajectory)] + [(f"[{k}] ", v) for k, v in r.extra_trajectories.items()]:
            t, n = _errors(tr, log.truth)
            omax = ", ".join(f"{n[(t > o0) & (t < o1)].max():.2f}" for o0, o1 in outs)
            msg += (f"\n    {label}rms3d {np.sqrt(np.mean(n**2)):.3f} m, outage max [{omax}] m, "
                    f"position NEES/3 {_nees3(tr, log.truth):.2f}")
        if r.diagnostics.counters.get("landmarks"):
            msg += (f"\n    landmarks {r.diagnostics.counters['landmarks']}, factors "
                    f"{r.diagnostics.counters['landmark_factors']}, sightings over the online cap "
                    f"{r.diagnostics.counters.get('landmark_obs_over_online_cap', 0)}")
        phases = [(k[5:-2], v) for k, v in r.diagnostics.values.items()
                  if k.startswith("time_") and k.endswith("_s")]
        if phases:
            msg += "\n    phases: " + ", ".join(f"{k} {v:.1f} s" for k, v in phases)
        print(msg, flush=True)
    print(f"  peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


MANIFEST = str(walk_manifest())


def walk(a):
    """The shipped real walk log with simulated outages: fixes inside ``--count`` windows of
    ``--outage`` s are withheld; the withheld RTK-fixed (Q=1) positions are the reference."""
    from slamnav.io.manifest import load_manifest
    log = load_manifest(a.manifest)
    g = log.gnss
    t0, t1 = float(g.t[0]) + 15.0, float(g.t[-1]) - 5.0
    starts = np.linspace(t0, t1 - a.outage, a.count)
    outs = [(s, s + a.outage) for s in starts]
    held = np.zeros(len(g), bool)
    for o0, o1 in outs:
        held |= (g.t > o0) & (g.t < o1)
    run_log = log.replace(gnss=g.select(~held))
    ref = held & (g.quality == 1)
    print(f"{log.meta.name}: {log.duration_s:.0f} s, IMU {log.imu.rate_hz:.0f} Hz, "
          f"{len(g)} fixes, {a.count} outages of {a.outage:.0f} s, {ref.sum()} Q=1 reference fixes")
    for name in a.est:
        t_start = time.perf_counter()
        r = get_estimator(name).run(run_log, default_config(), Progress())
        wall = time.perf_counter() - t_start
        for label, tr in [(name, r.trajectory)] + [(f"{name}[{k}]", v) for k, v in r.extra_trajectories.items()]:
            m = ref & (g.t >= tr.t[0]) & (g.t <= tr.t[-1])
            est = np.stack([np.interp(g.t[m], tr.t, tr.lla[:, i]) for i in range(3)], -1)
            e = geo.lla_diff_to_ned(est, g.lla[m])
            eh = np.hypot(e[:, 0], e[:, 1])
            per = []
            for o0, o1 in outs:
                k = (g.t[m] > o0) & (g.t[m] < o1)
                per.append(float(eh[k].max()) if k.any() else float("nan"))
            per = np.array(per)
            print(f"  {label:16s} wall {wall:5.1f} s  per-outage max horizontal "
                  f"[{', '.join(f'{x:.2f}' for x in per)}] m, RMS of maxima "
                  f"{np.sqrt(np.nanmean(per**2)):.2f} m")



def main() -> None:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare")
    c.add_argument("scenario")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--duration", type=float, default=None)
    c.add_argument("--est", nargs="+", default=["ekf", "batch", "isam2", "fixed-lag"])
    c.add_argument("--without-landmarks", action="store_true",
                   help="also run the graph estimators with use_landmarks = false")
    s = sub.add_parser("speed")
    s.add_argument("--scenario", default="racetrack")
    s.add_argument("--gnss-hz", type=float, default=10.0)
    s.add_argument("--duration", type=float, default=None,
                   help="racetrack length (default 3600 s); cuts a shipped scenario")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--est", nargs="+", default=["batch", "isam2", "fixed-lag"])
    s.add_argument("--config", nargs="+", default=[],
                   help="slamnav TOML files, each run in turn on the same log (default: the "
                        "default configuration)")
    w = sub.add_parser("walk")
    w.add_argument("--manifest", default=MANIFEST)
    w.add_argument("--outage", type=float, default=20.0)
    w.add_argument("--count", type=int, default=3)
    w.add_argument("--est", nargs="+", default=["ekf", "batch", "isam2"])
    a = ap.parse_args()
    {"compare": compare, "speed": speed, "walk": walk}[a.cmd](a)


if __name__ == "__main__":
    main()
