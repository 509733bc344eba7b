"""slamnav.units: each constant against its definition, written independently here."""

from __future__ import annotations

import math

from slamnav import units


def test_angle_rates_against_definitions():
    # 1 deg/h = (pi / 180) rad per 3600 s = pi / 648000 rad/s
    assert math.isclose(units.DPH_TO_RPS, math.pi / 648000.0, rel_tol=1e-15)
    assert math.isclose(units.RPS_TO_DPH * units.DPH_TO_RPS, 1.0, rel_tol=1e-15)
    assert math.isclose(math.radians(1.0), units.DEG_TO_RAD, rel_tol=1e-15)
    assert math.isclose(math.degrees(1.0), units.RAD_TO_DEG, rel_tol=1e-15)
    assert math.isclose(units.RAD_TO_ARCSEC, 206264.80624709636, rel_tol=1e-15)


def test_gravity_and_ratios():
    assert units.G0_STD == 9.80665  # the CGPM 1901 standard value
    assert math.isclose(units.MG_TO_MPS2, 9.80665e-3, rel_tol=1e-15)
    assert math.isclose(units.MPS2_TO_MG * units.MG_TO_MPS2, 1.0, rel_tol=1e-15)
    assert units.PPM_TO_RATIO * units.RATIO_TO_PPM == 1.0
