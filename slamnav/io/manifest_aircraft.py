"""The manifest's aircraft sections: ``[baro]``, ``[mag]``, ``[airspeed]``, ``[onboard]``, and the
streams an autopilot log gives by default.

Each section names a ``path`` and a ``format`` (as ``[imu]``/``[gnss]``), an optional
``time_offset_s`` and, for the sensors, the 1-sigma to use (``sigma_m``, ``sigma_gauss``,
``sigma_mps``). Sigma order: the manifest's value where given, else the log's own EKF tuning
(PX4 ``EKF2_BARO_NOISE``/``EKF2_MAG_NOISE``/``EKF2_EAS_NOISE``, ArduPilot ``EK3_*_M_NSE``), else
:data:`DEFAULT_SIGMA` (PX4 EKF2's default values of those parameters).

Defaults (``from_imu_file = true``, the default): when ``[imu]`` is an autopilot log (``ulog``,
``dataflash``), every stream whose section is absent is read from that same file if it holds it
(``[gnss]``, ``[baro]``, ``[mag]``, ``[airspeed]``, ``[onboard]``, and ``[truth]`` from a PX4
SITL ground truth); ``from_imu_file = false`` reads only the sections written.

The magnetometer is rotated into the body FRD as the IMU is (``R_body_imu``); samples outside the
IMU's span are dropped (logged).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ConfigError, DataValidationError
from ..types import AirspeedSamples, BaroSamples, MagSamples, Trajectory
from .readers import READERS
from .readers.streams import NavStream, SensorStream

log = logging.getLogger(__name__)

#: formats that carry every stream in one file
SELF_CONTAINED = ("ulog", "dataflash")
#: 1-sigma where neither the manifest nor the log gives one: PX4 EKF2's defaults
#: (EKF2_BARO_NOISE 3.5 m, EKF2_MAG_NOISE 0.05 gauss, EKF2_EAS_NOISE 1.4 m/s)
DEFAULT_SIGMA = MappingProxyType({"baro": 3.5, "mag": 0.05, "airspeed": 1.4})
#: largest plausible manifest sigma per sensor
MAX_SIGMA = MappingProxyType({"baro": 1000.0, "mag": 10.0, "airspeed": 100.0})
SENSORS = ("baro", "mag", "airspeed")


@dataclass(frozen=True)
class BaroSection:
    path: str
    format: str
    sigma_m: float | None = None
    time_offset_s: float = 0.0


@dataclass(frozen=True)
class MagSection:
    path: str
    format: str
    sigma_gauss: float | None = None
    time_offset_s: float = 0.0


@dataclass(frozen=True)
class AirspeedSection:
    path: str
    format: str
    sigma_mps: float | None = None
    time_offset_s: float = 0.0


@dataclass(frozen=True)
class OnboardSection:
    path: str
    format: str
    time_offset_s: float = 0.0


SECTION_CLASSES = MappingProxyType({"baro": BaroSection, "mag": MagSection,
                                    "airspeed": AirspeedSection, "onboard": OnboardSection})
_SIGMA_KEY = {"baro": "sigma_m", "mag": "sigma_gauss", "airspeed": "sigma_mps"}


def section_sigma(name: str, sec) -> float | None:
    return getattr(sec, _SIGMA_KEY[name]) if name in _SIGMA_KEY else None


def check_sigma(name: str, sec, err) -> None:
    """``err(message, key)`` unless the section's sigma is absent or in (0, MAX_SIGMA]."""
    v = section_sigma(name, sec)
    if v is not None and not (math.isfinite(v) and 0 < v <= MAX_SIGMA[name]):
        raise err(f"must be > 0 and <= {MAX_SIGMA[name]:g}, got {v:g}",
                  f"{name}.{_SIGMA_KEY[name]}")


def implied_sections(m, base: Path, resolve) -> dict:
    """The sections read from the IMU's own file (see the module doc): {stream: section}."""
    fmt = m.imu.format
    if fmt not in SELF_CONTAINED or not m.from_imu_file:
        return {}
    have = READERS[fmt].available(resolve(base, m.imu.path))
    out = {}
    for name in ("gnss", *SECTION_CLASSES):
        if getattr(m, name) is None and name in have:
            out[name] = (name, m.imu.path, fmt)
    if m.truth is None and "ground_truth" in have:
        out["truth"] = ("truth", m.imu.path, fmt)
    if out:
        log.info("%s: read from the IMU's file: %s", m.imu.path, ", ".join(out))
    return out


def _fill_sigma(s: SensorStream, given: float | None) -> np.ndarray:
    sig = s.sigma.copy()
    if given is not None:
        sig[:] = given
    sig[~np.isfinite(sig)] = DEFAULT_SIGMA[s.kind]
    return sig


def sensor_samples(s: SensorStream, sec_sigma: float | None, t: np.ndarray,
                   R_body_imu: np.ndarray):
    """A reader's stream as the FlightLog's samples, on the log's times ``t``."""
    sig = _fill_sigma(s, sec_sigma)
    if s.kind == "baro":
        return BaroSamples(t=t, height_m=s.values[:, 0], sigma_m=sig[:, 0])
    if s.kind == "mag":
        return MagSamples(t=t, field_b=s.values @ R_body_imu.T, sigma=sig)
    return AirspeedSamples(t=t, tas_mps=s.values[:, 0], sigma_mps=sig[:, 0])


def nav_trajectory(s: NavStream, t: np.ndarray, *, reference: bool) -> Trajectory:
    """A navigation stream as a Trajectory. A reference (truth) keeps its epochs without velocity
    or attitude (``partial``); an estimate (onboard) keeps only the complete epochs."""
    full = np.isfinite(s.vel_n).all(1) & np.isfinite(s.q_nb).all(1)
    if reference:
        keep = np.isfinite(s.lla).all(1)
        return Trajectory(t=t[keep], lla=s.lla[keep], vel_n=s.vel_n[keep], q_nb=s.q_nb[keep],
                          label=s.label, partial=not full[keep].all())
    if not full.any():
        raise DataValidationError(f"{s.source}: no epoch with position, velocity and attitude",
                                  stream=s.label or "onboard")
    if not full.all():
        log.info("%s: %d %s epochs without velocity or attitude dropped", s.source,
                 int((~full).sum()), s.label)
    return Trajectory(t=t[full], lla=s.lla[full], vel_n=s.vel_n[full], q_nb=s.q_nb[full],
                      label=s.label)


def check_clock(stream: str, clock: str, imu_clock: str, fmt: str, source) -> None:
    if clock != imu_clock:
        raise ConfigError(f"the IMU and the {stream} ({fmt}) are on different clocks "
                          f"({imu_clock} vs {clock})", source=source, key=f"{stream}.format")
