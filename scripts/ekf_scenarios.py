"""The EKF on the simulated scenarios: horizontal position RMSE, maximum horizontal error and
mean 9-state NEES (after 30 s; 9 for a consistent filter) per seed. A quick regression check of
a change to the filter's model on flights other than paper_uav (MEMS IMUs, long outages).

    .venv/bin/python scripts/ekf_scenarios.py [--scenarios gnss_outages survey_grid]
        [--seeds 0 1 2] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse

import numpy as np

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from slamnav.configtools import parse_overrides
from slamnav.ekf.estimator import make_estimator
from slamnav.eval.consistency import nees_quadratic
from slamnav.eval.errors import errors_at_cov_epochs
from slamnav.sim import load_scenario, scenario_path, simulate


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
        cfg = SlamnavConfig(ekf=EkfConfig(**parse_overrides(args.set)))
        for seed in args.seeds:
            log = simulate(sc, seed=seed)
            tr = make_estimator("ekf").run(log.without_truth(), cfg).trajectory
            k = np.minimum(np.searchsorted(log.truth.t, tr.t), log.truth.t.size - 1)
            dp = geo.lla_diff_to_ned(tr.lla, log.truth.lla[k])
            dh = np.hypot(dp[:, 0], dp[:, 1])
            ne = nees_quadratic(errors_at_cov_epochs(tr, log.truth), tr.nav_cov)
            print(f"{name:14s} {sc.imu.grade:16s} {seed:4d} {np.sqrt(np.mean(dh ** 2)):9.3f} "
                  f"{dh.max():8.2f} {ne[tr.cov_t > 30.0].mean():6.2f}", flush=True)


if __name__ == "__main__":
    main()
