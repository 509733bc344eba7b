"""KITTI regression (gtsam wheel's real car data, slamnav/eval/kitti_example.py read through the
KITTI reader; scripts/kitti_gtsam.py): the graph against gtsam's own IMUKittiExampleGPS run with
QR in the same test, on the same held-out fixes."""

import math

import numpy as np
import pytest

from slamnav import frames
from slamnav.eval import kitti_example as kg
from slamnav.graph.estimator import make_estimator
from slamnav.graph.kitti_reference import example_data_files, run_reference
from slamnav.progress import Progress


@pytest.fixture(scope="module")
def case():
    return kg.load_case(*example_data_files(), 10, "example")


@pytest.fixture(scope="module")
def reference_rms(case):
    rms, _ = run_reference(10, case.rows_held)
    return rms


def test_selection_is_the_examples(case):
    # 470 rows (row 0 garbage); the example: GPS factor at rows i % 10 == 0 and its start-up position prior at row 1
    rows_used = np.flatnonzero(kg.used_rows(470, 10, "example"))
    assert rows_used[0] == 1 and np.array_equal(rows_used[1:], np.arange(10, 470, 10))
    assert len(case.log.gnss) == 47 and case.rows_held.size == 469 - 47
    assert case.log.gnss.pos_sigma_n[0, 0] == 1.0
    assert np.allclose(case.log.gnss.pos_sigma_n[1:], math.sqrt(0.07))
    assert not np.intersect1d(case.rows_held, rows_used).size


def test_imu_axes_match_the_gps_track(case):
    """FLU -> FRD: the yaw rate integrated about FRD z (down) equals the NED heading change of the
    GNSS track (ENU counter-clockwise heading = -NED yaw); an axis or sign error flips or
    scrambles it. Independent of the estimator."""
    from slamnav import geo
    log = case.log
    g = log.gnss
    lla = np.concatenate([g.lla, case.lla_held])
    t = np.concatenate([g.t, case.t_held])
    o = np.argsort(t)
    ned = geo.lla_diff_to_ned(lla[o], np.repeat(lla[o][:1], len(o), axis=0))
    v = np.diff(ned, axis=0)
    yaw = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))  # NED heading of the track
    tm = 0.5 * (t[o][1:] + t[o][:-1])
    imu = log.imu
    dt = np.diff(imu.t)
    m = (imu.t[:-1] >= tm[0]) & (imu.t[:-1] < tm[-1])
    yaw_gyro = np.sum(imu.gyro[:-1, 2][m] * dt[m])
    assert yaw[-1] - yaw[0] == pytest.approx(yaw_gyro, abs=0.02)  # a full loop: ~2 pi
    assert abs(yaw_gyro) > 6.0
    # levelled car: specific force along FRD z is about -g
    assert np.median(imu.accel[:, 2]) == pytest.approx(-9.81, abs=0.1)
    assert frames.flu_to_frd(np.array([[1.0, 2.0, 3.0]]))[0] == pytest.approx([1.0, -2.0, -3.0])


def _rms(r, case, label=None):
    tr = r.trajectory if label is None else r.extra_trajectories[label]
    rms, n = kg.held_out_rms(tr.t, tr.lla, case.t_held, case.lla_held)
    assert n == case.rows_held.size
    return rms


def test_batch_and_isam2_beat_gtsams_example(case, reference_rms):
    """The plain configuration (no car constraint): at least as good as the example."""
    cfg = kg.example_config(car=False)
    rb = make_estimator("batch").run(case.log, cfg, Progress())
    ri = make_estimator("isam2").run(case.log, cfg, Progress())
    rms_b, rms_i = _rms(rb, case), _rms(ri, case, "smoothed")
    # measured 2026-12-17 through the reader: example 0.809 m, batch 0.766 m, isam2 smoothed
    # 0.766 m (0.763 m when the script stamped each row at its interval's start)
    assert 0.6 < reference_rms < 1.0
    assert rms_b <= reference_rms
    assert rms_i <= reference_rms
    assert abs(rms_i - rms_b) < 0.05 * rms_b
    assert rb.diagnostics.counters["solver_fallbacks"] == 0
    assert ri.diagnostics.counters["solver_fallbacks"] == 0
    assert "nhc_factors" not in rb.diagnostics.counters


def test_car_configuration_beats_the_example_by_a_tenth(case, reference_rms):
    """The car's configuration (the non-holonomic constraint, kg.CAR_GRAPH): batch and isam2
    smoothed <= 0.70 m and at least 10 % below the example's score in the same run (measured
    2026-12-17: batch 0.658 m, the example 0.809 m)."""
    cfg = kg.example_config()
    rb = make_estimator("batch").run(case.log, cfg, Progress())
    ri = make_estimator("isam2").run(case.log, cfg, Progress())
    rms_b, rms_i = _rms(rb, case), _rms(ri, case, "smoothed")
    assert rb.diagnostics.counters["nhc_factors"] > 400  # one per second of the 471 s drive
    assert rms_b <= min(0.70, 0.9 * reference_rms)
    assert rms_i <= min(0.70, 0.9 * reference_rms)
    assert rb.diagnostics.counters["solver_fallbacks"] == 0
