"""The EKF on the simulated scenarios: horizontal position RMSE, maximum horizontal error and
mean 9-state NEES (after 30 s; 9 for a consistent filter) per seed. A quick regression check of
a change to the filter's model on flights other than paper_uav (MEMS IMUs, long outages).

    .venv/bin/python scripts/ekf_scenarios.py [--scenarios gnss_outages survey_grid]
        [--seeds 0 1 2] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from ekf_montecarlo import ekf_overrides, nav_errors, nees  # noqa: E402
from slamnav import geo  # noqa: E402
from slamnav.config import SlamnavConfig  # noqa: E402
from slamnav.config.ekf import EkfConfig  # noqa: E402
from slamnav.ekf.estimator import make_estimator  # noqa: E402
from slamnav.sim import load_scenario, scenario_path, simulate  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["gnss_outages", "survey_grid"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="any [ekf] field, value parsed as TOML (repeatable)")
    args = ap.parse_args()
    print(f"{'scenario':14s} {'IMU':16s} {'seed':>4s} {'h RMSE m':>9s} {'h max m':>8s} "
          f"{'NEES':>6s}")
    for name in args.scenarios:
        sc = load_scenario(scenario_path(name))
        over = ekf_overrides(sc, EkfConfig().states, None, args.set)
        cfg = SlamnavConfig(ekf=EkfConfig(**over))
        for seed in args.seeds:
            log = simulate(sc, seed=seed)
            tr = make_estimator("ekf").run(log.without_truth(), cfg).trajectory
            k = np.minimum(np.searchsorted(log.truth.t, tr.t), log.truth.t.size - 1)
            dp = geo.lla_diff_to_ned(tr.lla, log.truth.lla[k])
            dh = np.hypot(dp[:, 0], dp[:, 1])
            ne = nees(nav_errors(tr, log.truth), tr.nav_cov)
            print(f"{name:14s} {sc.imu.grade:16s} {seed:4d} {np.sqrt(np.mean(dh ** 2)):9.3f} "
                  f"{dh.max():8.2f} {ne[tr.cov_t > 30.0].mean():6.2f}", flush=True)


if __name__ == "__main__":
    main()
