"""slamnav minus onboard, and the onboard estimate scored against the truth like a run."""

import dataclasses

import numpy as np

import eval_synth as synth
from slamnav.eval.onboard import onboard_truth_metrics, vs_onboard, vs_onboard_metrics


def _flight():
    truth = synth.truth_trajectory(40.0, 10.0)
    onboard = dataclasses.replace(
        synth.offset_estimate(truth, dp_n=(0.0, 2.0, 0.0), dtheta_n=(0.0, 0.0, np.radians(1.5))),
        label="onboard")
    est = synth.offset_estimate(truth, dp_n=(3.0, 2.0, -4.0), dv_n=(0.3, 0.0, 0.4))
    return truth, onboard, est, dataclasses.replace(synth.make_log(truth), onboard=onboard)


def test_vs_onboard_metrics_are_the_known_differences():
    truth, onboard, est, _log = _flight()
    m = vs_onboard_metrics(vs_onboard(est, onboard))
    assert abs(m["vs_onboard/pos_h_rms_m"] - 3.0) < 1e-3
    assert abs(m["vs_onboard/pos_v_rms_m"] - 4.0) < 1e-3  # down error -4 m
    assert abs(m["vs_onboard/vel_rms_mps"] - 0.5) < 1e-9
    assert abs(m["vs_onboard/yaw_max_deg"] - 1.5) < 1e-6
    assert "vs_onboard/pos_v_rms_m" not in vs_onboard_metrics(vs_onboard(est, onboard),
                                                              height=False)


def test_onboard_scored_against_truth_and_no_overlap():
    truth, onboard, est, log = _flight()
    m = onboard_truth_metrics(log)
    assert abs(m["pos_h_rmse_m"] - 2.0) < 1e-3 and m["pos_v_rmse_m"] < 1e-6
    assert abs(m["yaw_rmse_deg"] - 1.5) < 1e-6
    assert onboard_truth_metrics(dataclasses.replace(log, truth=None)) is None
    late = dataclasses.replace(onboard, t=onboard.t + 1000.0)
    assert vs_onboard(est, late) is None and vs_onboard_metrics(None) == {}
