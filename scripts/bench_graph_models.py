"""Cost of a graph model setting against a baseline, in whole ``slamnav run`` processes.

    .venv/bin/python scripts/bench_graph_models.py [--scenarios paper_uav gnss_outages]
        [--est batch isam2] [--repeat 3] [--seed 0] [--duration S]
        [--base estimate_imu_scale_misalignment=false] [--new estimate_imu_scale_misalignment=true]

Each scenario is simulated once (``slamnav simulate``); then, ``--repeat`` times, for each
estimator, the baseline and the new setting run one after the other (interleaved, so a change of
the machine's load hits both), each as its own ``slamnav -q run`` process. Printed per scenario
and estimator: the median whole-process wall time and CPU time (user + system of the child), the
median estimator CPU time (run.json ``cpu_time_s``), and the ratios new / baseline, with the
load average at the start and the end. ``--base`` / ``--new``: ``[graph]`` keys as
``key=value`` (TOML values), written to a configuration file per side.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from slamnav.io.run_files import read_json


def _config(path: Path, settings: list[str]) -> Path:
    path.write_text("[graph]\n" + "".join(f"{s.split('=', 1)[0]} = {s.split('=', 1)[1]}\n"
                                          for s in settings))
    return path


def _slamnav(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "slamnav", "-q", *args], check=True,
                   stdout=subprocess.DEVNULL)


def _timed_run(log: Path, est: str, cfg: Path, out: Path) -> tuple[float, float, float]:
    """(wall s, process CPU s, estimator CPU s) of one ``slamnav run``."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    _slamnav("run", str(log), "-e", est, "--out", str(out), "--config", str(cfg))
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, float(read_json(out / "run.json")["cpu_time_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=["paper_uav", "gnss_outages"])
    ap.add_argument("--est", nargs="+", default=["batch", "isam2"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--base", nargs="+", default=["estimate_imu_scale_misalignment=false"])
    ap.add_argument("--new", nargs="+", default=["estimate_imu_scale_misalignment=true"])
    a = ap.parse_args()
    print(f"load average at start {os.getloadavg()}; base {a.base}, new {a.new}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        cfgs = {"base": _config(d / "base.toml", a.base), "new": _config(d / "new.toml", a.new)}
        for sc in a.scenarios:
            log = d / sc
            extra = ["--duration", str(a.duration)] if a.duration else []
            _slamnav("simulate", sc, "--out", str(log), "--seed", str(a.seed), *extra)
            runs: dict[tuple[str, str], list] = {}
            for _ in range(a.repeat):
                for est in a.est:
                    for side, cfg in cfgs.items():
                        runs.setdefault((est, side), []).append(
                            _timed_run(log, est, cfg, d / f"out-{sc}-{est}-{side}"))
            for est in a.est:
                b, n = (np.median(np.array(runs[(est, s)]), axis=0) for s in ("base", "new"))
                print(f"{sc:14s} {est:9s} wall {b[0]:6.2f} -> {n[0]:6.2f} s ({n[0] / b[0]:.2f}x)  "
                      f"process CPU {b[1]:6.2f} -> {n[1]:6.2f} s ({n[1] / b[1]:.2f}x)  "
                      f"estimator CPU {b[2]:6.2f} -> {n[2]:6.2f} s ({n[2] / b[2]:.2f}x)", flush=True)
    print(f"load average at end {os.getloadavg()}")


if __name__ == "__main__":
    main()
