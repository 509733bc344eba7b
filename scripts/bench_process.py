#!/usr/bin/env python
"""Whole-process speed of ``slamnav run`` on a real car log's size (issue 13).

The log (written once by :func:`slamnav.sim.textlog_case.write_car_size_log`): 510 s of a
consumer-MEMS IMU at 100 Hz as an EuRoC CSV, 4 Hz RTKLIB ``.pos`` fixes with velocity, and a
manifest. Each estimator runs as a whole process ``python -m slamnav -q run flight.toml -e NAME``
``--repeat`` times; the script prints the median wall and CPU time, the peak RSS (``os.wait4``
of each child) and the phases run.json records (``timings_s``). Targets: ekf <= 2.0 s, batch <= 3.0 s,
peak RSS <= 200 MB.

``--baseline DIR`` also times the slamnav of another checkout (e.g. a clone of main) on the same
files in the same run (its ``slamnav`` comes first on PYTHONPATH), the runs of the two
interleaved so that a shared machine's load hits both alike. ``--cold`` first times one ekf
run with an empty numba cache (the first run after an install). Each tree gets its own numba and
bytecode caches in the temporary work folder (nothing is written into the checkouts).

``--floor`` times the fixed start-up costs a run cannot go below, each in its own process
(CPU, as the load of a shared machine stretches wall time): the interpreter, numpy, numba with
one cached kernel call, the CLI framework, pyarrow, gtsam.

    .venv/bin/python scripts/bench_process.py [--repeat 5] [--baseline ../main] [--cold] [--floor]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS_S = {"ekf": 2.0, "batch": 3.0}
TARGET_RSS_MB = 200.0


def write_log(folder: Path) -> Path:
    """The benchmark log, written by a child process: this process stays small, since a child's
    peak RSS (``wait4``) starts from the size of the process it was forked from."""
    code = ("import sys; from pathlib import Path; from slamnav.sim.textlog_case import "
            "write_car_size_log; print(write_car_size_log(Path(sys.argv[1])))")
    out = subprocess.run([sys.executable, "-c", code, str(folder)], check=True,
                         capture_output=True, text=True)
    return Path(out.stdout.strip().splitlines()[-1])


def run_once(tree: Tree, manifest: Path, est: str, out: Path) -> tuple[float, float, float]:
    """(wall s, CPU s, peak RSS MB) of one whole ``slamnav run`` process."""
    cmd = [sys.executable, "-m", "slamnav", "-q", "run", str(manifest), "-e", est, "--out", str(out)]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=tree.code, env=tree.env, stdout=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (in {tree.code})")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0


def phases(out: Path) -> str:
    run = json.loads((out / "run.json").read_text())
    t = run.get("timings_s")
    if not t:
        return f"estimate {run['wall_time_s']:.2f} (no timings_s)"
    return "  ".join(f"{k} {v:.2f}" for k, v in t.items())


class Tree:
    """A checkout to time: its own numba cache and its own bytecode cache in the work folder (as
    an install has its ``.pyc`` files: ``PYTHONDONTWRITEBYTECODE`` in the caller's environment
    would otherwise make every run compile slamnav's sources, ~0.3 s; ``--no-bytecode`` keeps
    that condition)."""

    def __init__(self, label: str, code: Path, work: Path, bytecode: bool = True):
        self.label, self.code = label, code
        self.env = dict(os.environ, PYTHONPATH=str(code), NUMBA_CACHE_DIR=str(work / f"numba-{label}"))
        if bytecode:
            self.env.pop("PYTHONDONTWRITEBYTECODE", None)
            self.env["PYTHONPYCACHEPREFIX"] = str(work / f"pyc-{label}")


def bench(trees, manifest: Path, est: str, repeat: int, work: Path) -> None:
    """Runs of the trees interleaved (a, b, a, b, ...) so that the machine's load hits all alike."""
    rows = {t.label: [] for t in trees}
    for t in trees:
        run_once(t, manifest, est, work / f"{t.label}-{est}")  # warm-up: numba cache, OS cache
    for _ in range(repeat):
        for t in trees:
            rows[t.label].append(run_once(t, manifest, est, work / f"{t.label}-{est}"))
    for t in trees:
        wall, cpu, rss = zip(*rows[t.label])
        med = statistics.median(wall)
        bar = TARGETS_S.get(est)
        verdict = "" if bar is None else f"  (target <= {bar:.1f} s: {'ok' if med <= bar else 'MISSED'})"
        print(f"{t.label:9s} {est:6s} wall median {med:5.2f} s [{min(wall):.2f}..{max(wall):.2f}]  "
              f"CPU median {statistics.median(cpu):5.2f} s  peak RSS {max(rss):4.0f} MB{verdict}")
        print(f"{'':16s} phases (last run): {phases(work / f'{t.label}-{est}')}")


def cold_first_run(tree: Tree, manifest: Path, work: Path) -> None:
    wall, cpu, rss = run_once(tree, manifest, "ekf", work / f"{tree.label}-cold")
    print(f"{tree.label:9s} ekf    first run, empty numba cache: wall {wall:5.2f} s  CPU {cpu:5.2f} s  "
          f"peak RSS {rss:.0f} MB  (target <= 10 s: {'ok' if wall <= 10.0 else 'MISSED'})")


#: the fixed start-up costs a run cannot go below: (label, code); each one a whole process
FLOOR_STEPS = (
    ("python (interpreter, site)", "pass"),
    ("+ numpy", "import numpy"),
    ("+ numba, one cached kernel with a BLAS product called",
     "import numpy as np, floor_kernel; floor_kernel.product(np.eye(31), np.eye(31))"),
    ("typer + pydantic (the CLI framework)", "import typer, pydantic"),
    ("pyarrow + its CSV module", "import pyarrow, pyarrow.csv"),
    ("gtsam", "import gtsam"),
)
FLOOR_KERNEL = """from slamnav.ins._blas import preload_cython_blas
preload_cython_blas()
from numba import njit
@njit(cache=True)
def product(a, b):
    return a @ b
"""


def floor(tree: Tree, work: Path, repeat: int) -> None:
    """Median CPU (user + sys) and peak RSS of each FLOOR_STEPS process (the kernel compiled and
    cached by an untimed first run)."""
    code = work / "floor"
    code.mkdir(exist_ok=True)
    (code / "floor_kernel.py").write_text(FLOOR_KERNEL)
    env = dict(tree.env, PYTHONPATH=f"{code}{os.pathsep}{tree.code}")
    for label, snippet in FLOOR_STEPS:
        runs = []
        for _ in range(repeat + 1):
            p = subprocess.Popen([sys.executable, "-c", snippet], cwd=code, env=env)
            _, status, ru = os.wait4(p.pid, 0)
            if os.waitstatus_to_exitcode(status) != 0:
                raise SystemExit(f"floor step {label!r} failed")
            runs.append((ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0))
        cpu, rss = zip(*runs[1:])
        print(f"floor  {label:55s} CPU median {statistics.median(cpu):5.2f} s  "
              f"peak RSS {statistics.median(rss):4.0f} MB")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--estimators", default="ekf,batch,isam2")
    ap.add_argument("--baseline", type=Path, default=None, help="another checkout to time too")
    ap.add_argument("--cold", action="store_true", help="also time a first run, empty numba cache")
    ap.add_argument("--floor", action="store_true",
                    help="also time the fixed start-up costs (numpy, numba, typer, pyarrow, gtsam)")
    ap.add_argument("--no-bytecode", action="store_true",
                    help="keep the caller's PYTHONDONTWRITEBYTECODE (sources compiled every run)")
    args = ap.parse_args(argv)
    estimators = args.estimators.split(",")
    trees = [("this", ROOT)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    with tempfile.TemporaryDirectory(prefix="bench_process_") as tmp:
        work = Path(tmp)
        manifest = write_log(work / "log")
        print(f"log: {manifest.parent} ({(manifest.parent / 'imu.csv').stat().st_size / 1e6:.1f} MB "
              f"IMU CSV); python {sys.executable}")
        trees = [Tree(label, code, work, not args.no_bytecode) for label, code in trees]
        for t in trees if args.cold else ():
            cold_first_run(t, manifest, work)
        for est in estimators:
            bench(trees, manifest, est, args.repeat, work)
        if args.floor:
            floor(trees[0], work, args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
