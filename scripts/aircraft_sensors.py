"""The aircraft-sensor bar (docs/aircraft.md): on ``gnss_denied``, the maxima of the horizontal,
vertical and yaw errors inside the 180 s GNSS denial, per seed and estimator, with all sensors
and with ``--ignore-sensor baro --ignore-sensor mag --ignore-sensor airspeed`` (IMU only).
Writes the markdown table (stdout and ``--out``/aircraft_sensors.md), the figures as JSON and the
error plot of the first seed.

    .venv/bin/python scripts/aircraft_sensors.py [--seeds 0 1 2 3 4] [--estimators ekf batch]
        [--out docs/img]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from slamnav.config import SlamnavConfig
from slamnav.eval.denial import denial_errors, denial_maxima
from slamnav.estimator import get_estimator
from slamnav.sensor_selection import without_sensors
from slamnav.sim import load_scenario, scenario_path, simulate

DENIAL = (200.0, 380.05)
IMU_ONLY = ("baro", "mag", "airspeed")


def run_case(log, estimator: str, ignore):
    res = get_estimator(estimator).run(without_sensors(log, ignore).without_truth(), SlamnavConfig())
    return res.trajectory


def plot(series: dict, path: Path, seed: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for (label, style), (t, h, v, y) in series.items():
        for a, e in zip(ax, (h, v, y)):
            a.plot(t, e, style, label=label)
    for a, u in zip(ax, ("horizontal error, m", "vertical error, m", "yaw error, deg")):
        a.set_ylabel(u)
        a.set_yscale("log")
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[2].set_xlabel("time, s (GNSS denied from 200 s to the end)")
    fig.suptitle(f"gnss_denied, seed {seed}: errors in the GNSS denial")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--estimators", nargs="+", default=["ekf", "batch"])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    args = ap.parse_args()
    sc = load_scenario(scenario_path("gnss_denied"))
    rows, series, figures = [], {}, []
    for seed in args.seeds:
        log = simulate(sc, seed=seed)
        for est in args.estimators:
            m = {}
            for case, ignore in (("all", ()), ("imu", IMU_ONLY)):
                tr = run_case(log, est, ignore)
                m[case] = denial_maxima(tr, log.truth, *DENIAL)
                if seed == args.seeds[0]:
                    style = {"all": "-", "imu": "--"}[case]
                    series[(f"{est} {'all sensors' if case == 'all' else 'IMU only'}", style)] = \
                        denial_errors(tr, log.truth, *DENIAL)
            a, i = m["all"], m["imu"]
            ok = (a.vertical_m <= 3.0 and i.vertical_m > 3.0 and a.yaw_deg <= 1.0
                  and a.horizontal_m <= i.horizontal_m / 3.0)
            rows.append(f"| {seed} | {est} | {a.vertical_m:.2f} | {i.vertical_m:.1f} | "
                        f"{a.yaw_deg:.2f} | {i.yaw_deg:.2f} | {a.horizontal_m:.1f} | "
                        f"{i.horizontal_m:.1f} | {a.horizontal_m / i.horizontal_m:.3f} | "
                        f"{'yes' if ok else 'NO'} |")
            figures.append({"seed": seed, "estimator": est, "all": a.__dict__, "imu_only": i.__dict__,
                            "bar_met": ok})
            print(rows[-1], flush=True)
    head = ("| seed | estimator | max vertical, all (m) | max vertical, IMU only (m) | "
            "max yaw, all (deg) | max yaw, IMU only (deg) | max horizontal, all (m) | "
            "max horizontal, IMU only (m) | ratio | bar met |\n|" + "---|" * 10)
    table = head + "\n" + "\n".join(rows) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "aircraft_sensors.md").write_text(table)
    (args.out / "aircraft_sensors.json").write_text(json.dumps(figures, indent=2) + "\n")
    plot(series, args.out / "aircraft_denial_errors.png", args.seeds[0])
    print(table)


if __name__ == "__main__":
    main()
