"""Non-holonomic constraint of a car: the Jacobian against numerical differentiation, the
manifest's [vehicle] section, and what it does to a 30 s GNSS outage of the synthetic car."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from slamnav import geo
from slamnav.config import SlamnavConfig
from slamnav.ekf.estimator import make_estimator
from slamnav.ekf.nhc import nhc_zhr
from slamnav.errors import ConfigError
from slamnav.frames import quat_mul, quat_to_dcm, rotvec_to_quat
from slamnav.io.manifest import parse_manifest
from slamnav.types import VehicleSpec

from ground_kit import car_log


def test_nhc_jacobian_matches_numerical_differentiation():
    rng = np.random.default_rng(2)
    q = quat_mul(rotvec_to_quat(np.array([0.1, -0.05, 2.0])), np.array([1.0, 0.0, 0.0, 0.0]))
    R_vb = VehicleSpec("car", (1.5, -2.0, 3.0)).R_vb
    v = rng.normal(scale=8.0, size=3)
    n = 15
    z0, H, _ = nhc_zhr(v, quat_to_dcm(q), R_vb, n, 0.1)
    eps = 1e-6
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        zv = nhc_zhr(v + d, quat_to_dcm(q), R_vb, n, 0.1)[0]  # v_est = v_true + dv
        np.testing.assert_allclose((zv - z0) / eps, H[:, 3 + i], atol=1e-6)
        za = nhc_zhr(v, quat_to_dcm(quat_mul(rotvec_to_quat(d), q)), R_vb, n, 0.1)[0]
        np.testing.assert_allclose((za - z0) / eps, H[:, 6 + i], atol=1e-5)
    assert not H[:, :3].any() and not H[:, 9:].any()
    # a velocity along the vehicle's x axis satisfies the constraint exactly
    x_n = quat_to_dcm(q) @ R_vb.T @ np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(nhc_zhr(7.0 * x_n, quat_to_dcm(q), R_vb, n, 0.1)[0], 0.0, atol=1e-12)


def test_manifest_vehicle_section(tmp_path):
    base = '[imu]\npath = "imu.csv"\nformat = "euroc"\naxes = "frd"\nnoise = { preset = "consumer-mems" }\n'
    p = tmp_path / "flight.toml"
    p.write_text(base + '[vehicle]\nkind = "car"\nmounting_rpy_deg = [0.0, 1.0, -90.0]\n')
    m = parse_manifest(p)
    assert m.vehicle.kind == "car" and m.vehicle.mounting_rpy_deg == (0.0, 1.0, -90.0)
    p.write_text(base + '[vehicle]\nkind = "boat"\n')
    with pytest.raises(ConfigError, match=r"vehicle\.kind"):
        parse_manifest(p)
    p.write_text(base + '[vehicle]\nkind = "car"\nmounting_rpy_deg = [0.0, 1.0, 400.0]\n')
    with pytest.raises(ConfigError, match=r"vehicle\.mounting_rpy_deg"):
        parse_manifest(p)


def _outage_max(log, res, lo, hi):
    tr = res.trajectory
    m = (tr.t > lo) & (tr.t < hi)
    d = geo.lla_diff_to_ned(tr.lla[m], log.truth.lla[np.searchsorted(log.truth.t, tr.t[m])])
    return float(np.hypot(d[:, 0], d[:, 1]).max())


def test_car_constraint_bounds_the_outage_drift():
    log, _, _ = car_log(seed=4, outage=(70.0, 100.0))
    car = log.replace(meta=dataclasses.replace(log.meta, extra=VehicleSpec("car").to_extra()))
    plain = make_estimator("ekf").run(log.without_truth(), SlamnavConfig())
    res = make_estimator("ekf").run(car.without_truth(), SlamnavConfig())
    c = res.diagnostics.counters
    assert c["nhc_used"] > 100 and c["nhc_rejected"] == 0 and plain.diagnostics.counters["nhc_used"] == 0
    e_plain, e_car = _outage_max(log, plain, 70.0, 100.0), _outage_max(log, res, 70.0, 100.0)
    assert e_car < 0.3 * e_plain
