"""The three real PX4-written ULog files shipped in datasets/real/px4_ulog_samples: every stream
they hold is read on one clock, the runs succeed, run.json counts the aircraft measurements read,
and on the SITL log with ground truth slamnav and EKF2 are both scored against it."""

import json

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.eval.compare import evaluate_run_dirs
from slamnav.eval.onboard import ONBOARD_LABEL
from slamnav.io.manifest import load_manifest
from slamnav.pipeline import run_log_to_dir
from slamnav.resources import px4_sample_manifest

EVENTS, TAGGED, SMALL = "px4_events", "logging_tagged_and_default_params", "log_small"


def test_events_log_streams_and_run_json_inputs(tmp_path):
    m = px4_sample_manifest(EVENTS)
    log = load_manifest(m)
    # counts of the log's own topics (vehicle_air_data 623, vehicle_magnetometer 459 messages),
    # less the samples before the first IMU stamp
    assert (len(log.baro), len(log.mag), len(log.onboard)) == (622, 458, 108)
    assert log.airspeed is None and log.truth is None
    for s in (log.baro, log.mag, log.gnss, log.onboard):
        assert log.imu.t[0] - 0.1 <= s.t[0] and s.t[-1] <= log.imu.t[-1] + 0.1
    # the barometer reads ~488 m AMSL like the GNSS; the field is the Earth's (~0.48 G at Zurich)
    assert abs(np.median(log.baro.height_m) - np.median(log.gnss.lla[:, 2])) < 5.0
    assert 0.4 < np.median(np.linalg.norm(log.mag.field_b, axis=1)) < 0.55
    run_log_to_dir(log, "ekf", tmp_path / "ekf", default_config(), log_path=m)
    inputs = json.loads((tmp_path / "ekf" / "run.json").read_text())["inputs"]
    assert inputs["baro"] == 622 and inputs["mag"] == 458 and inputs["onboard"] == 108
    rep = evaluate_run_dirs([tmp_path / "ekf"], tmp_path / "eval")
    # no truth: slamnav minus EKF2 only; both fused the same GNSS, so they agree closely
    assert rep.metrics["ekf"]["vs_onboard/pos_h_rms_m"] < 1.0
    assert (tmp_path / "eval" / "vs_onboard_ekf.png").is_file()


@pytest.mark.parametrize("estimator", ["ekf", "batch"])
def test_tagged_log_slamnav_and_ekf2_against_ground_truth(tmp_path, estimator):
    m = px4_sample_manifest(TAGGED)
    log = load_manifest(m)
    assert log.meta.extra["truth_height"] == "unknown" and len(log.truth) == 109
    run_log_to_dir(log, estimator, tmp_path / estimator, default_config(), log_path=m)
    rep = evaluate_run_dirs([tmp_path / estimator], tmp_path / "eval")
    ours, ekf2 = rep.metrics[estimator], rep.metrics[ONBOARD_LABEL]
    for mt in (ours, ekf2):
        # the vehicle stands on the ground; SITL's GPS is the truth plus sub-metre noise
        assert mt["pos_h_rmse_m"] < 0.5 and mt["att_rmse_deg"] < 2.0
        assert "pos_v_rmse_m" not in mt and mt["truth_lacks"] == "height"


def test_small_hardware_log_runs_without_onboard(tmp_path, caplog):
    m = px4_sample_manifest(SMALL)
    log = load_manifest(m)
    assert log.onboard is None and "no onboard trajectory read" in caplog.text
    assert len(log.airspeed) > 0 and len(log.baro) > 0
    s = run_log_to_dir(log, "ekf", tmp_path / "ekf", default_config(), log_path=m)
    assert len(s.result.trajectory) > 0
