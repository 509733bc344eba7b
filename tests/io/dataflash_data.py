"""A short ArduPilot flight for the DataFlash reader tests: 3 s, IMU 200 Hz, GPS/GPA 5 Hz, BARO
10 Hz, MAG 10 Hz, ARSP 10 Hz, XKF1 and POS 10 Hz, with simple laws of time."""

from __future__ import annotations

import numpy as np

from dataflash_writer import write_dataflash

BOOT0_US = 10_000_000
WEEK = 2300
GMS0 = 100_000_000  # ms of week at BOOT0_US
LAT0, LON0, ALT_MSL, UND = -35.3632621, 149.1652374, 584.0, 21.5
GYRO = (0.01, -0.02, 0.03)
ACCEL = (0.1, 0.2, -9.81)
SPD, CRS_DEG, VZ = 12.0, 30.0, -0.5
MAG_MG = (210, -15, 430)
#: ISA at 2000 m: 794.952 hPa, 275.15 K, density 1.0066 kg/m^3 (ICAO standard atmosphere)
P2000, T2000_C, RHO2000 = 79495.2, 2.0, 1.0066
EAS = 20.0


def gps_seconds(time_us) -> np.ndarray:
    return WEEK * 604800 + GMS0 / 1000 + (np.asarray(time_us) - BOOT0_US) / 1e6


def rows(with_pos: bool = True, status: int = 3) -> list:
    out = [("PARM", (BOOT0_US - 5000, "EK3_MAG_M_NSE", 0.03))]
    for k in range(600):
        ts = BOOT0_US + k * 5000
        out.append(("IMU", (ts, 0, *GYRO, *ACCEL)))
        if k % 20 == 0:  # 5 Hz
            gms = GMS0 + (ts - BOOT0_US) // 1000
            out.append(("GPS", (ts, 0, status if k else 1, gms, WEEK, 12, 0.8,
                                LAT0 + 1e-6 * k, LON0, ALT_MSL, SPD, CRS_DEG, VZ, 0.0, 1)))
            out.append(("GPA", (ts, 0, 1.2, 0.9, 1.7, 0.25, 0.0, 1, gms, 200, UND)))
            out.append(("GPS", (ts + 1, 1, 3, gms, WEEK, 9, 1.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 1)))
        if k % 10 == 0:
            out.append(("BARO", (ts + 100, 0, 0.05 * k * 0.005, P2000, 30.0)))
            out.append(("MAG", (ts + 200, 0, *MAG_MG)))
            out.append(("ARSP", (ts + 300, 0, EAS, 120.0, T2000_C)))
            tt = (ts - BOOT0_US) / 1e6
            out.append(("XKF1", (ts + 400, 0, 1.5, -2.0, 90.0 + 10.0 * tt, 10.0, 5.0, -0.5,
                                 3.0 * tt, 1.0, -2.0)))
            if with_pos:
                out.append(("POS", (ts + 400, LAT0, LON0, ALT_MSL + 1.0, 1.0, 1.0)))
    if not with_pos:
        out.insert(1, ("ORGN", (BOOT0_US, 0, LAT0, LON0, ALT_MSL)))
    return out


def write(path, **kw):
    return write_dataflash(path, rows(**kw))
