"""Unit conversion constants, one place for all of slamnav.

Each name reads as ``FROM_TO_TO``: multiply a value in the first unit by the constant to get it in
the second unit (``x_dph * DPH_TO_RPS`` is rad/s; ``w_rps * RPS_TO_DPH`` is deg/h). The library
works in SI internally; these constants convert at its boundaries (specs, configs, output columns).
"""

from __future__ import annotations

import math

#: standard gravity (m/s^2), used only for unit conversions (g, mg), never as the navigation gravity
G0_STD = 9.80665

#: degrees -> radians
DEG_TO_RAD = math.pi / 180.0
#: radians -> degrees
RAD_TO_DEG = 180.0 / math.pi
#: deg/h -> rad/s
DPH_TO_RPS = math.pi / 180.0 / 3600.0
#: rad/s -> deg/h
RPS_TO_DPH = 180.0 / math.pi * 3600.0
#: radians -> arc seconds (the same number as rad/s -> deg/h)
RAD_TO_ARCSEC = 180.0 / math.pi * 3600.0
#: milli-g -> m/s^2
MG_TO_MPS2 = 1e-3 * G0_STD
#: m/s^2 -> milli-g
MPS2_TO_MG = 1e3 / G0_STD
#: milligal -> m/s^2 (KF-GINS's accelerometer bias unit)
MGAL_TO_MPS2 = 1e-5
#: parts per million -> a pure ratio
PPM_TO_RATIO = 1e-6
#: mrad -> rad
MRAD_TO_RAD = 1e-3
#: a pure ratio -> parts per million
RATIO_TO_PPM = 1e6
