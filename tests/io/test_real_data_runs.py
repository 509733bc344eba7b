"""End to end on the real logs: every estimator runs without truth on the walk and KITTI logs
through the pipeline, and its antenna track agrees with the GNSS it was given to within a bound
far above the fixes' sigmas but far below what a frame/axis/clock error at import would give
(hundreds of metres). Figures: scripts/real_data_regression.py."""

import math

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.estimator import ESTIMATOR_NAMES
from slamnav.eval.real_data import KITTI_MANIFEST, score
from slamnav.io.manifest import load_manifest
from slamnav.pipeline import run_log_to_dir


#: horizontal RMS (m) of the antenna track at the reference epochs, all GNSS given
BOUND_M = {"walk": 3.0, "kitti": 15.0}


def _kitti_log(tmp_path, kitti_files):
    p = tmp_path / "kitti.toml"
    p.write_text(KITTI_MANIFEST.format(imu=kitti_files[0], gps=kitti_files[1]))
    return load_manifest(p)


@pytest.mark.slow
@pytest.mark.parametrize("dataset", ["walk", "kitti"])
@pytest.mark.parametrize("estimator", ESTIMATOR_NAMES)
def test_every_estimator_on_real_logs(tmp_path, walk_dir, kitti_files, dataset, estimator):
    log = (load_manifest(walk_dir / "flight.toml") if dataset == "walk"
           else _kitti_log(tmp_path, kitti_files))
    assert log.truth is None
    s = run_log_to_dir(log, estimator, tmp_path / estimator, default_config())
    tr = s.result.trajectory
    assert (tmp_path / estimator / "trajectory.csv").is_file()
    # covers the flight (after the estimator's own initialisation) at >= 1 Hz, except across
    # gaps of the IMU data itself (the KITTI file has a 1.9 s gap after its first sample)
    assert tr.t[0] - log.imu.t[0] < 0.1 * log.duration_s and log.imu.t[-1] - tr.t[-1] < 1.0
    imu_gap = float(np.max(np.diff(log.imu.t)))
    assert np.max(np.diff(tr.t)) <= max(1.0, imu_gap) + 1e-9
    g = log.gnss
    ref = (g.quality == 1) if dataset == "walk" else np.ones(len(g), bool)
    sc = score(tr, g.t[ref], g.lla[ref], log.meta.lever_arm_b, None, [])
    assert sc["ref_epochs"] > 0.9 * ref.sum()
    assert math.isfinite(sc["h_rmse_all_m"]) and sc["h_rmse_all_m"] < BOUND_M[dataset]
