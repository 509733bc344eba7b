"""What a reader returns: one sensor stream on its own clock, before the manifest puts the
streams on the log's common clock and rotates the IMU into body FRD.

Time is kept as an integer epoch ``t0_s`` (whole seconds on the stream's clock) plus float
offsets ``t`` from it, so GPS seconds (~1.4e9) never lose precision. ``clock`` names the time
base: ``"gpst"`` (GPS seconds, see :mod:`.gpstime`) or another tag (``"file:<path>"`` for a file's
own seconds, ``"sow"`` for GPS seconds of an unknown week...). Streams can be combined only when
their clocks are equal.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...types import G0_STD

log = logging.getLogger(__name__)

CLOCK_GPST = "gpst"


@dataclass(frozen=True, eq=False)
class ImuStream:
    """IMU samples in the *sensor's own axes*: ``gyro`` rad/s, ``accel`` m/s^2.

    ``axes`` is the axis convention the format itself fixes (``"frd"`` for PX4 and KF-GINS,
    ``"flu"`` for the gtsam KITTI file) or ``None`` when the file's axes are the IMU's own and the
    manifest must say (EuRoC)."""

    t0_s: int
    t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    clock: str
    source: str
    axes: str | None = None

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True, eq=False)
class GnssStream:
    """Antenna fixes: ``lla`` (lat_rad, lon_rad, h_m, ellipsoidal), ``pos_sigma_n`` NED 1-sigma
    (m) with NaN where the file gives none, ``vel_n`` NED m/s with NaN rows where absent,
    ``vel_sigma_n`` (NaN where absent), ``quality`` RTKLIB Q (1 fix, 2 float, 3 SBAS, 4 DGPS,
    5 single, 6 PPP)."""

    t0_s: int
    t: np.ndarray
    lla: np.ndarray
    pos_sigma_n: np.ndarray
    vel_n: np.ndarray
    vel_sigma_n: np.ndarray
    quality: np.ndarray
    clock: str
    source: str

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True, eq=False)
class SensorStream:
    """An aircraft sensor on its own clock: ``kind`` ``"baro"`` (``values`` (N, 1) height m, up),
    ``"mag"`` ((N, 3) gauss in the sensor's axes, see ``axes``) or ``"airspeed"`` ((N, 1) true
    airspeed m/s); ``sigma`` the per-sample 1-sigma of the same shape, NaN where the file gives
    none (the manifest fills it)."""

    kind: str
    t0_s: int
    t: np.ndarray
    values: np.ndarray
    sigma: np.ndarray
    clock: str
    source: str
    axes: str | None = None

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True, eq=False)
class NavStream:
    """A navigation solution read from a log (an autopilot's estimate or a simulator's ground
    truth): ``lla`` (lat_rad, lon_rad, h_m), ``vel_n`` NED m/s (NaN rows where absent),
    ``q_nb`` body FRD -> NED scalar-first (NaN rows where absent)."""

    t0_s: int
    t: np.ndarray
    lla: np.ndarray
    vel_n: np.ndarray
    q_nb: np.ndarray
    clock: str
    source: str
    label: str = ""
    height_known: bool = True  #: False when the log carries no height (it is then 0)

    def __len__(self) -> int:
        return int(self.t.size)


def split_epoch(t_abs_whole: np.ndarray, t_abs_frac: np.ndarray | None = None) -> tuple[int, np.ndarray]:
    """Whole seconds (int array) + fractions -> ``(t0_s, t)`` with ``t0_s`` the first whole
    second."""
    w = np.asarray(t_abs_whole, dtype=np.int64)
    if w.size == 0:
        return 0, np.zeros(0)
    t0 = int(w[0])
    t = (w - t0).astype(float)
    if t_abs_frac is not None:
        t = t + np.asarray(t_abs_frac, float)
    return t0, t


def split_float_epoch(t_abs: np.ndarray) -> tuple[int, np.ndarray]:
    """Float seconds -> ``(t0_s, t)`` (precision already that of the float input)."""
    t_abs = np.asarray(t_abs, float)
    if t_abs.size == 0:
        return 0, np.zeros(0)
    t0 = int(np.floor(t_abs[0]))
    return t0, t_abs - t0


def check_increasing(t: np.ndarray, lines: np.ndarray, path, *, drop_duplicates: bool = True
                     ) -> np.ndarray:
    """Index of the rows to keep. Time going backwards raises LogFormatError at its line;
    repeated stamps (a common logger artefact) are dropped with a logged warning."""
    if t.size < 2:
        return np.arange(t.size)
    d = np.diff(t)
    back = np.flatnonzero(d < 0)
    if back.size:
        k = int(back[0]) + 1
        raise LogFormatError(f"time goes backwards ({t[k - 1]:.6f} -> {t[k]:.6f} s after the "
                             f"stream's first whole second)", path=path, line=int(lines[k]))
    dup = np.flatnonzero(d == 0) + 1
    if dup.size:
        if not drop_duplicates:
            raise LogFormatError("repeated time stamp", path=path, line=int(lines[dup[0]]))
        log.warning("%s: %d rows repeat the previous time stamp (first at line %d); dropped",
                    path, dup.size, int(lines[dup[0]]))
        keep = np.ones(t.size, bool)
        keep[dup] = False
        return np.flatnonzero(keep)
    return np.arange(t.size)


def monotonic(t_us: np.ndarray, path, stream: str) -> np.ndarray:
    """Index of the rows to keep of binary-log stamps ``t_us`` (integer microseconds): strictly
    increasing (repeats dropped, logged); a stamp going backwards is a corrupt log, named by the
    stream's message index."""
    d = np.diff(t_us)
    if (d < 0).any():
        k = int(np.argmax(d < 0)) + 1
        raise LogFormatError(f"{stream} time stamps go backwards at message {k}", path=path)
    keep = np.concatenate([[True], d > 0])
    if not keep.all():
        log.warning("%s: %d repeated %s stamps dropped", path, int((~keep).sum()), stream)
    return np.flatnonzero(keep)


def boot_to_gps_clock(boot_us: np.ndarray, gps_minus_boot_us: int | None, path: Path,
                      kind: str, missing: str) -> tuple[int, np.ndarray, str]:
    """Binary-log boot microseconds -> ``(t0_s, t, clock)``: on GPS time (whole second ``t0_s``
    plus seconds ``t``) when the log gave the offset ``gps_minus_boot_us``; else, with one
    warning naming what was ``missing``, the log's own boot clock (``"{kind}-boot:<file>"``)."""
    boot_us = boot_us.astype(np.int64)
    if gps_minus_boot_us is None:
        log.warning("%s: no %s in the log: streams stay on the log's boot clock", path, missing)
        return 0, boot_us / 1e6, f"{kind}-boot:{Path(path).resolve()}"
    gps_us = boot_us + gps_minus_boot_us
    t0 = int(gps_us[0] // 1_000_000) if gps_us.size else 0
    return t0, (gps_us - t0 * 1_000_000) / 1e6, CLOCK_GPST


# ----------------------------------------------------------------- plausibility and units

#: beyond these a value is garbage, not a unit slip: LogFormatError
MAX_RATE_RADPS = 1.0e4
MAX_ACCEL_MPS2 = 1.0e5
MAX_HEIGHT_M = 1.0e6
MAX_SPEED_MPS = 1.0e4
MAX_SIGMA = 1.0e6
MAX_TIME_S = 1.0e11  #: |time stamp| in seconds (GPS seconds are ~1.4e9)


def _limit(x: np.ndarray | None, bound: float, what: str, path, lines) -> None:
    if x is None or x.size == 0:
        return
    bad = np.abs(np.nan_to_num(x, nan=0.0)) > bound
    if bad.ndim > 1:
        bad = bad.any(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        line = int(lines[k]) if lines is not None and k < len(lines) else None
        raise LogFormatError(f"{what} beyond {bound:g}: not a plausible value", path=path,
                             line=line)


def check_time_range(t: np.ndarray, path, lines=None) -> None:
    """Refuse stamps beyond 1e11 s (garbage; precision would be lost)."""
    _limit(np.asarray(t, float), MAX_TIME_S, "time stamp (s)", path, lines)


def check_imu_units(gyro: np.ndarray, accel: np.ndarray, source: str, lines=None) -> list[str]:
    """Refuse garbage (rates beyond 1e4 rad/s, specific force beyond 1e5 m/s^2: LogFormatError
    at its line when ``lines`` gives the rows' line numbers), then warn (logging) when the
    samples do not look like rad/s and m/s^2. Returns the warnings.

    - accelerometer: the median norm of the specific force is ~9.8 m/s^2 for any vehicle that is
      not in free fall; ~1 means g units, ~9800 means mg.
    - gyro: a 99th-percentile rate above 20 rad/s (1150 deg/s) suggests deg/s.
    """
    _limit(gyro, MAX_RATE_RADPS, "angular rate", source, lines)
    _limit(accel, MAX_ACCEL_MPS2, "specific force", source, lines)
    out = []
    if accel.shape[0]:
        a = float(np.median(np.linalg.norm(accel, axis=1)))
        if 0.3 < a < 3.0:
            out.append(f"median specific force {a:.3f}: looks like g, not m/s^2 "
                       f"(multiply by {G0_STD})")
        elif 3000.0 < a < 30000.0:
            out.append(f"median specific force {a:.1f}: looks like mg, not m/s^2")
        elif not 3.0 <= a <= 30.0:
            out.append(f"median specific force {a:.4g} m/s^2 is far from gravity (9.8): "
                       "check the units")
    if gyro.shape[0]:
        w = float(np.percentile(np.abs(gyro), 99))
        if w > 20.0:
            out.append(f"99th-percentile angular rate {w:.1f}: looks like deg/s, not rad/s")
    for msg in out:
        log.warning("%s: %s", source, msg)
    return out


def check_gnss_units(lla_deg: np.ndarray, vel_n: np.ndarray | None, source: str, lines=None,
                     sigmas: tuple[np.ndarray | None, ...] = ()) -> list[str]:
    """Refuse garbage (|height| beyond 1000 km, speeds beyond 10 km/s, sigmas beyond 1e6), then
    warn when latitude/longitude look like radians or heights like millimetres, velocities
    implausible. ``lla_deg`` is (lat_deg, lon_deg, h_m) as read."""
    if lla_deg.shape[0]:
        _limit(lla_deg[:, 2], MAX_HEIGHT_M, "height (m)", source, lines)
    _limit(vel_n, MAX_SPEED_MPS, "velocity (m/s)", source, lines)
    for sg in sigmas:
        _limit(sg, MAX_SIGMA, "sigma", source, lines)
    out = []
    if lla_deg.shape[0]:
        lat, lon, h = lla_deg[:, 0], lla_deg[:, 1], lla_deg[:, 2]
        if np.all(np.abs(lat) <= np.pi / 2) and np.all(np.abs(lon) <= np.pi) \
                and (np.ptp(lat) > 0 or np.ptp(lon) > 0) and np.max(np.abs(lon)) > 0.02:
            out.append("all latitudes within +-pi/2 and longitudes within +-pi: are they radians? "
                       "degrees are expected")
        if np.max(np.abs(h)) > 1.0e5:
            out.append(f"height up to {np.max(np.abs(h)):.4g} m: millimetres? metres are expected")
    if vel_n is not None and np.isfinite(vel_n).any():
        v = float(np.nanmax(np.linalg.norm(vel_n, axis=1)))
        if v > 600.0:
            out.append(f"speed up to {v:.4g} m/s: check the velocity units (m/s expected)")
    for msg in out:
        log.warning("%s: %s", source, msg)
    return out


def check_latlon_range(lat_deg: float, lon_deg: float, path, line: int) -> None:
    if not (-90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 360.0):
        raise LogFormatError(f"latitude/longitude ({lat_deg}, {lon_deg}) out of range (degrees)",
                             path=path, line=line)


@dataclass(frozen=True)
class ReadOptions:
    """Format-specific options a manifest section may give a reader."""

    gps_week: int | None = None  #: GPS week of seconds-of-week time stamps (KF-GINS)
    origin_lla_deg: tuple[float, float, float] | None = None  #: local-frame origin (KITTI GPS)
    sigma_m: float | None = None  #: position 1-sigma where the file gives none (m)
    vel_sigma_mps: float | None = None  #: velocity 1-sigma where the file gives none (m/s)
