"""KITTI check of the graph backend on the gtsam wheel's real car data, scored in the same run
against gtsam's own ``IMUKittiExampleGPS`` (the copy shipped in the wheel, run with QR).

The files are read through ``slamnav/io/readers/kitti.py`` and the example's protocol (which fixes
are given, which are held out, the IMU noise) is ``slamnav/eval/kitti_example.py``; see its
docstring for ``--selection``. Score: 3D RMS of the estimate against the held-out fixes, for
the car's configuration (``CAR_GRAPH``: the non-holonomic constraint) and, in the same run, the
plain one (``--plain``: without it) and gtsam's example (batch 0.658 m car, 0.766 m plain, the
example 0.809 m: docs/graph.md).

    .venv/bin/python scripts/kitti_gtsam.py [--estimator batch|isam2|fixed-lag] [--skip 10]
        [--selection example|offset1] [--no-reference] [--no-plain] [--graph KEY=VALUE ...]

The case is read from the files ``slamnav run`` reads (the manifest, the given fixes, the config:
``slamnav/eval/kitti_example.py write_example_files``), so the CLI gives the same figure:

    .venv/bin/python scripts/kitti_gtsam.py --cli-case DIR      # writes them, prints the commands
    .venv/bin/python -m slamnav run DIR/kitti_example.toml --estimator batch --config DIR/car.toml --out DIR/run_car
    .venv/bin/python scripts/kitti_gtsam.py --cli-case DIR --score-run DIR/run_car
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

from slamnav.eval.kitti_example import (SELECTIONS, KittiCase, example_config, held_out_rms,
                                        load_case, score_run, write_example_config,
                                        write_example_files)
from slamnav.graph.estimator import make_estimator
from slamnav.graph.kitti_reference import example_data_files, run_reference
from slamnav.progress import Progress


def cli_case(out_dir: Path, skip: int, selection: str, overrides: dict | None,
             runs: list[Path]) -> None:
    """Write the case and both configurations for ``slamnav run`` into ``out_dir`` and print the
    commands; score the finished ``runs`` (their trajectory.csv, and trajectory_smoothed.csv
    where there is one) on the held-out fixes."""
    f = write_example_files(out_dir, *example_data_files(), skip, selection)
    for car in (True, False):
        name = "car" if car else "plain"
        cfg = write_example_config(out_dir / f"{name}.toml", overrides, car)
        print(f"{name}: python -m slamnav run {f.manifest} --estimator batch --config {cfg} "
              f"--out {out_dir / ('run_' + name)}")
    for run in runs:
        for csv in sorted(p.name for p in run.glob("trajectory*.csv")):
            rms, n = score_run(run, f, csv)
            print(f"{run / csv}: 3D RMS vs {n} held-out fixes = {rms:.3f} m")


def load(skip: int = 10, selection: str = "example") -> KittiCase:
    """The example's case on the files shipped in the gtsam wheel."""
    return load_case(*example_data_files(), skip, selection)


def score(case: KittiCase, estimator: str, cfg, name: str) -> None:
    """Run ``estimator`` on the case and print its held-out 3D RMS (every trajectory it gives)."""
    t0 = time.perf_counter()
    r = make_estimator(estimator).run(case.log, cfg, Progress())
    wall = time.perf_counter() - t0
    for label, tr in [("main", r.trajectory)] + list(r.extra_trajectories.items()):
        rms, n = held_out_rms(tr.t, tr.lla, case.t_held, case.lla_held)
        print(f"{name} {estimator}[{label}]: 3D RMS vs {n} held-out fixes = {rms:.3f} m")
    d = r.diagnostics
    print(f"  wall {wall:.2f} s; factorization {d.values.get('factorization')}; fallbacks "
          f"{d.counters.get('solver_fallbacks')}; unobservable '{d.values.get('unobservable')}'; "
          f"keyframes {d.counters.get('keyframes')}, GNSS factors {d.counters.get('gnss_factors')}, "
          f"NHC factors {d.counters.get('nhc_factors', 0)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--estimator", default="batch")
    ap.add_argument("--skip", type=int, default=10)
    ap.add_argument("--selection", default="example", choices=SELECTIONS)
    ap.add_argument("--no-reference", action="store_true", help="do not run gtsam's example")
    ap.add_argument("--no-plain", action="store_true",
                    help="do not run the plain configuration (without the car's constraint)")
    ap.add_argument("--graph", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override [graph] config fields (values parsed as TOML)")
    ap.add_argument("--cli-case", type=Path, metavar="DIR",
                    help="write the case's files for slamnav run into DIR (no estimator runs here)")
    ap.add_argument("--score-run", type=Path, nargs="*", default=[], metavar="RUN_DIR",
                    help="with --cli-case: score these finished slamnav runs")
    a = ap.parse_args()
    overrides = tomllib.loads("\n".join(a.graph)) if a.graph else None
    if a.cli_case is not None:
        cli_case(a.cli_case, a.skip, a.selection, overrides, a.score_run)
        return
    case = load(a.skip, a.selection)
    for car in (True,) if a.no_plain else (True, False):
        score(case, a.estimator, example_config(overrides=overrides, car=car), "car" if car else "plain")
    if a.selection == "example" and not a.no_reference:
        ref, ref_wall = run_reference(a.skip, case.rows_held)
        print(f"gtsam IMUKittiExampleGPS (QR): 3D RMS vs {case.rows_held.size} held-out fixes = "
              f"{ref:.3f} m (wall {ref_wall:.2f} s)")


if __name__ == "__main__":
    main()
