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

``--kfgins BIN`` also times the C++ KF-GINS (i2Nav-WHU, GPL-3; built outside the repository)
on the same log, written in its input formats by :mod:`slamnav.io.kfgins` (IMU increments, GNSS
positions, a YAML configuration with the manifest's noise preset and the truth's initial state),
its runs interleaved with slamnav's ``ekf`` ones, and prints the ratio. Every contender's
trajectory is checked against the simulator's truth (horizontal RMSE, final position error).

``--floor`` times the fixed start-up costs a run cannot go below, each in its own process
(CPU, as the load of a shared machine stretches wall time): the interpreter, numpy, numba with
one cached kernel call, the CLI framework, pyarrow, gtsam.

    .venv/bin/python scripts/bench_process.py [--repeat 5] [--estimators ekf,batch] [--baseline ../main]
        [--kfgins PATH/TO/KF-GINS] [--cold] [--floor]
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
#: GPS seconds of the log's first sample (slamnav.sim.textlog_case.GPS_START_S; not imported,
#: so that this process stays small)
GPS_START_S = 1_440_288_000


def write_log(folder: Path, kfgins: bool) -> Path:
    """The benchmark log (and its truth, and with ``kfgins`` the same log in KF-GINS's formats),
    written by a child process: this process stays small, since a child's peak RSS (``wait4``)
    starts from the size of the process it was forked from."""
    code = ("import sys; from pathlib import Path; from slamnav.sim.textlog_case import "
            "write_car_size_case; print(write_car_size_case(Path(sys.argv[1]), "
            "kfgins=sys.argv[2] == '1'))")
    out = subprocess.run([sys.executable, "-c", code, str(folder), str(int(kfgins))], check=True,
                         capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return Path(out.stdout.strip().splitlines()[-1])


def timed(cmd: list[str], cwd: Path, env: dict) -> tuple[float, float, float]:
    """(wall s, CPU s, peak RSS MB) of one whole process (``os.wait4``)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (in {cwd})")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0


def run_once(tree: Tree, manifest: Path, est: str, out: Path) -> tuple[float, float, float]:
    """(wall s, CPU s, peak RSS MB) of one whole ``slamnav run`` process."""
    cmd = [sys.executable, "-m", "slamnav", "-q", "run", str(manifest), "-e", est, "--out", str(out)]
    return timed(cmd, tree.code, tree.env)


def phases(out: Path) -> str:
    run = json.loads((out / "run.json").read_text())
    t = run.get("timings_s")
    if not t:
        return f"estimate {run['wall_time_s']:.2f} (no timings_s)"
    out = "  ".join(f"{k} {v:.2f}" for k, v in t.items())
    peaks = run.get("peak_memory_mb_by_phase")
    if peaks and None not in peaks.values():
        out += "; peak RSS at their ends " + " / ".join(f"{v:.0f}" for v in peaks.values()) + " MB"
    return out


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


class SlamnavRun:
    """One estimator of one tree: ``python -m slamnav -q run flight.toml -e EST``."""

    def __init__(self, tree: Tree, manifest: Path, est: str, work: Path):
        self.tree, self.manifest, self.est = tree, manifest, est
        self.label, self.out = tree.label, work / f"{tree.label}-{est}"

    def run(self) -> tuple[float, float, float]:
        return run_once(self.tree, self.manifest, self.est, self.out)

    def phases(self) -> str:
        return phases(self.out)

    def positions(self):
        """(GPS s, lat deg, lon deg, h m) of trajectory.csv."""
        import numpy as np

        rows = np.loadtxt(self.out / "trajectory.csv", delimiter=",", skiprows=1, usecols=(0, 1, 2, 3))
        return rows.T


class KfGinsRun:
    """KF-GINS (``--kfgins``) on the same log, in its formats (``slamnav.io.kfgins``): its whole
    process ``KF-GINS kf-gins.yaml``, timed as slamnav's are; set against slamnav's ``ekf``."""

    label, est = "KF-GINS", "ekf"

    def __init__(self, binary: Path, folder: Path):
        self.binary, self.folder = binary, folder

    def run(self) -> tuple[float, float, float]:
        return timed([str(self.binary), str(self.folder / "kf-gins.yaml")], self.folder, dict(os.environ))

    def phases(self) -> str:
        return "(C++, 21 states; outputs: navigation, IMU errors and sigmas at the IMU rate)"

    def positions(self):
        """(GPS s, lat deg, lon deg, h m) of its navigation result (GPS week, seconds of week)."""
        import numpy as np

        nav = np.loadtxt(self.folder / "output" / "KF_GINS_Navresult.nav", usecols=(1, 2, 3, 4))
        week_start = GPS_START_S - GPS_START_S % 604_800
        return nav[:, 0] + week_start, nav[:, 1], nav[:, 2], nav[:, 3]


def accuracy(contender, truth_npz: Path) -> str:
    """Horizontal RMSE and final position error (NED, m) against the simulator's truth."""
    import numpy as np
    import pymap3d

    truth = np.load(truth_npz)
    t, lat, lon, h = contender.positions()
    ref = [np.interp(t, truth["t"], truth["lla"][:, j]) for j in range(3)]
    e = np.array(pymap3d.geodetic2ned(lat, lon, h, np.degrees(ref[0]), np.degrees(ref[1]), ref[2])).T
    hrmse = float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2)))
    return f"horizontal RMSE {hrmse:.2f} m, final error {np.linalg.norm(e[-1]):.2f} m"


def bench(contenders, repeat: int) -> dict:
    """Runs interleaved (a, b, a, b, ...) so that the machine's load hits all alike, after one
    untimed warm-up run each (numba cache, OS cache); returns {label: [(wall, cpu, rss), ...]}."""
    rows = {c.label: [] for c in contenders}
    for c in contenders:
        c.run()
    for _ in range(repeat):
        for c in contenders:
            rows[c.label].append(c.run())
    return rows


def report(contenders, rows: dict, truth_npz: Path) -> dict:
    """One line per contender; returns {label: (wall median, CPU median)}."""
    medians = {}
    for c in contenders:
        wall, cpu, rss = zip(*rows[c.label])
        med = statistics.median(wall)
        medians[c.label] = (med, statistics.median(cpu))
        bar = TARGETS_S.get(c.est) if isinstance(c, SlamnavRun) else None
        verdict = "" if bar is None else (f"  target <= {bar:.1f} s: {'ok' if med <= bar else 'MISSED'}"
                                          f", RSS {'ok' if max(rss) <= TARGET_RSS_MB else 'MISSED'}")
        print(f"{c.label:9s} {c.est:6s} wall median {med:5.2f} s [{min(wall):.2f}..{max(wall):.2f}]  "
              f"CPU median {medians[c.label][1]:5.2f} s  peak RSS {max(rss):4.0f} MB{verdict}")
        print(f"{'':16s} phases (last run): {c.phases()}")
        print(f"{'':16s} accuracy: {accuracy(c, truth_npz)}")
    return medians


def ratios(medians: dict) -> None:
    ref = medians.get("KF-GINS")
    for label, (wall, cpu) in medians.items():
        if ref is not None and label != "KF-GINS":
            print(f"{label:9s} ekf / KF-GINS: wall {wall / ref[0]:.2f}x, CPU {cpu / ref[1]:.2f}x")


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
    ("click (the CLI framework)", "import click"),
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
                    help="also time the fixed start-up costs (numpy, numba, click, pyarrow, gtsam)")
    ap.add_argument("--no-bytecode", action="store_true",
                    help="keep the caller's PYTHONDONTWRITEBYTECODE (sources compiled every run)")
    ap.add_argument("--kfgins", type=Path, default=None, metavar="BIN",
                    help="also time the C++ KF-GINS binary against ekf, on the same log in its formats")
    args = ap.parse_args(argv)
    if args.kfgins is not None and not os.access(args.kfgins, os.X_OK):
        ap.error(f"--kfgins {args.kfgins}: not an executable file")
    if args.kfgins is not None:
        args.kfgins = args.kfgins.resolve()
    estimators = args.estimators.split(",")
    trees = [("this", ROOT)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    with tempfile.TemporaryDirectory(prefix="bench_process_") as tmp:
        work = Path(tmp)
        manifest = write_log(work / "log", args.kfgins is not None)
        print(f"log: {manifest.parent} ({(manifest.parent / 'imu.csv').stat().st_size / 1e6:.1f} MB "
              f"IMU CSV); python {sys.executable}; load average {os.getloadavg()[0]:.1f}")
        trees = [Tree(label, code, work, not args.no_bytecode) for label, code in trees]
        for t in trees if args.cold else ():
            cold_first_run(t, manifest, work)
        timed = []
        for est in estimators:
            contenders = [SlamnavRun(t, manifest, est, work) for t in trees]
            if est == "ekf" and args.kfgins is not None:
                contenders.append(KfGinsRun(args.kfgins, manifest.parent / "kfgins"))
            timed.append((contenders, bench(contenders, args.repeat)))
        if args.floor:  # before the table: its accuracy check imports numpy into this process
            floor(trees[0], work, args.repeat)
        print(f"\n{args.repeat} runs each, interleaved; load average now {os.getloadavg()[0]:.1f}")
        for contenders, rows in timed:
            ratios(report(contenders, rows, manifest.parent / "truth.npz"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
