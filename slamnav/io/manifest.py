"""The dataset manifest (docs/bring_your_own_flight.md): a TOML file that points slamnav at real logs.

``load_manifest(path)`` reads the files it names, puts every stream on one clock and returns a
:class:`~slamnav.types.FlightLog`:

- paths are relative to the manifest's folder (absolute paths and ``~`` work too);
- each section's ``time_offset_s`` is added to that stream's stamps (to align loggers);
- streams must be on the same time system (GPS seconds, or one file set's own clock) and their
  spans must overlap; the error shows both absolute spans;
- ``meta.time_ref_s`` is the whole second at or before the first sample (IMU or GNSS), so ``t``
  values are small; ``meta.time_system`` is ``"gpst"`` for GPS time, else ``"file"``;
- the IMU is rotated into body FRD: ``f_b = R_body_imu @ f_imu`` with ``R_body_imu`` from
  ``axes`` (letters of the IMU's x, y, z in the body: ``"flu"``...) or given as a matrix; formats
  that fix their axes (KITTI ``flu``, PX4 and KF-GINS ``frd``) need neither;
- GNSS: fixes with ``Q > max_q`` are dropped; where the file gives no sigma, ``sigma_m`` or else a
  default per quality (:data:`DEFAULT_SIGMA_BY_Q`) is used; velocities are used only with
  ``use_velocity`` (1-sigma ``vel_sigma_mps`` or :data:`DEFAULT_VEL_SIGMA_MPS` where the file has
  none); fixes outside the IMU's span are dropped (logged).

Unknown keys raise :class:`ConfigError` naming the key; reader errors are LogFormatErrors with
file:line.
"""

from __future__ import annotations

import logging
import math
import dataclasses
from dataclasses import dataclass, fields
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..configtools import from_dict, load_toml, located, toml_key_line
from ..errors import ConfigError, DataValidationError, LogFormatError
from ..frames import R_body_from_axes
from ..imu_presets import noise_from_spec
from ..types import FlightLog, FlightMeta, GnssFixes, ImuNoiseSpec, ImuSamples, VehicleSpec
from . import manifest_aircraft as air
from .manifest_aircraft import AirspeedSection, BaroSection, MagSection, OnboardSection
from .readers import READERS, ReadOptions
from .readers.gpstime import describe_span
from .readers.streams import CLOCK_GPST, GnssStream, ImuStream

log = logging.getLogger(__name__)

#: position 1-sigma (m, each axis) used where a file gives none, by RTKLIB Q
DEFAULT_SIGMA_BY_Q = MappingProxyType({0: 5.0, 1: 0.05, 2: 0.5, 3: 2.0, 4: 1.0, 5: 3.0, 6: 0.3})
DEFAULT_VEL_SIGMA_MPS = 0.2

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ImuSection:
    path: str
    format: str
    axes: str | None = None
    R_body_imu: tuple[Vec3, Vec3, Vec3] | None = None
    noise: dict | None = None
    time_offset_s: float = 0.0
    gps_week: int | None = None
    #: stated full scale per axis: ``{ gyro_dps = 2000, accel_mps2 = 156.9 }`` (either may be
    #: left out): samples at it are saturated (slamnav.ins.saturation)
    range: dict | None = None


#: keys of ``[imu] range`` and the FlightMeta.extra keys they are kept under
IMU_RANGE_KEYS = MappingProxyType({"gyro_dps": "imu_range_gyro_dps",
                                   "accel_mps2": "imu_range_accel_mps2"})


def _imu_range(sec: ImuSection, source) -> dict[str, str]:
    """``[imu] range`` validated, as FlightMeta.extra entries."""
    if sec.range is None:
        return {}
    out = {}
    for k, v in sec.range.items():
        if k not in IMU_RANGE_KEYS:
            raise ConfigError(f"unknown key (known: {', '.join(IMU_RANGE_KEYS)})", source=source,
                              key=f"imu.range.{k}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and 0 < v < 1e6):
            raise ConfigError(f"must be a number > 0 (full scale per axis), got {v!r}",
                              source=source, key=f"imu.range.{k}")
        out[IMU_RANGE_KEYS[k]] = repr(float(v))
    return out


@dataclass(frozen=True)
class GnssSection:
    path: str
    format: str
    lever_arm_m: Vec3 = (0.0, 0.0, 0.0)
    use_velocity: bool = True
    origin_lla: Vec3 | None = None
    sigma_m: float | None = None
    vel_sigma_mps: float | None = None
    max_q: int = 6
    time_offset_s: float = 0.0
    gps_week: int | None = None


@dataclass(frozen=True)
class TruthSection:
    path: str
    format: str = "slamnav-csv"
    time_offset_s: float = 0.0


@dataclass(frozen=True)
class VehicleSection:
    kind: str  #: "car": the EKF applies the non-holonomic constraint (slamnav/ekf/nhc.py)
    mounting_rpy_deg: Vec3 = (0.0, 0.0, 0.0)  #: the IMU's roll, pitch, yaw in the vehicle


@dataclass(frozen=True)
class Manifest:
    imu: ImuSection
    gnss: GnssSection | None = None
    truth: TruthSection | None = None
    vehicle: VehicleSection | None = None
    baro: BaroSection | None = None
    mag: MagSection | None = None
    airspeed: AirspeedSection | None = None
    onboard: OnboardSection | None = None
    name: str = ""
    description: str = ""
    #: an autopilot log as [imu]: read the sections left out from the same file
    #: (slamnav/io/manifest_aircraft.py)
    from_imu_file: bool = True


def _required(cls, data: dict, prefix: str, source) -> None:
    for f in fields(cls):
        if f.default is f.default_factory and f.name not in data:  # both MISSING
            raise ConfigError(f"required key {f.name!r} is missing", source=source,
                              key=f"{prefix}.{f.name}" if prefix else f.name)


def parse_manifest(path: str | Path) -> Manifest:
    """The manifest's tables as typed sections (no file is read besides the manifest)."""
    path = Path(path)
    data = load_toml(path)
    _required(Manifest, data, "", path)
    for name, cls in (("imu", ImuSection), ("gnss", GnssSection), ("truth", TruthSection),
                      ("vehicle", VehicleSection), *air.SECTION_CLASSES.items()):
        if name in data:
            if not isinstance(data[name], dict):
                raise ConfigError("must be a table", source=path, key=name)
            _required(cls, data[name], name, path)
    try:
        m = from_dict(Manifest, data, source=path)
    except ConfigError as e:
        raise located(e, path) from None
    for stream in ("imu", "gnss", "truth", *air.SECTION_CLASSES):
        sec = getattr(m, stream)
        if sec is None:
            continue
        r = READERS.get(sec.format)
        if r is None:
            raise ConfigError(f"unknown format {sec.format!r} (known: {', '.join(READERS)})",
                              source=path, key=f"{stream}.format")
        if not _has_stream(r, stream):
            ok = [n for n, rr in READERS.items() if _has_stream(rr, stream)]
            raise ConfigError(f"format {sec.format!r} has no {stream} stream (formats with one: "
                              f"{', '.join(ok)})", source=path, key=f"{stream}.format")
        if not (math.isfinite(sec.time_offset_s) and abs(sec.time_offset_s) < 1e10):
            raise manifest_error("must be finite seconds (|offset| < 1e10)", path,
                                 f"{stream}.time_offset_s")
        if stream in air.SENSORS:
            air.check_sigma(stream, sec, lambda msg, key: manifest_error(msg, path, key))
    _imu_range(m.imu, path)  # validated here, before any log is read
    if m.gnss is not None:
        _check_gnss_section(m.gnss, path)
    if m.vehicle is not None:
        _vehicle(m.vehicle, path)
    return m


def _has_stream(r, stream: str) -> bool:
    """Whether reader ``r`` gives ``stream`` (a ``[truth]`` may be a log's ground truth)."""
    if stream == "truth":
        return r.truth is not None or r.ground_truth is not None
    return getattr(r, stream) is not None


def _vehicle(sec: VehicleSection, source) -> dict[str, str]:
    """The ``[vehicle]`` section as ``FlightMeta.extra`` entries (validated)."""
    try:
        return VehicleSpec(sec.kind, tuple(sec.mounting_rpy_deg)).to_extra()
    except ConfigError as e:
        raise ConfigError(str(e).split("] ", 1)[-1], source=source, key=e.key) from None


#: a GNSS antenna further than this from the IMU is a typo (or a unit error), not a vehicle
MAX_LEVER_ARM_M = 100.0
#: largest plausible default position / velocity 1-sigma of a fix (m, m/s)
MAX_SIGMA_M = 1000.0
MAX_VEL_SIGMA_MPS = 100.0


def manifest_error(message: str, path: Path, key: str) -> ConfigError:
    """A ConfigError naming the manifest, the line where ``key`` (dotted: ``gnss.sigma_m``) is
    written when it can be found, and the key."""
    line = toml_key_line(path, key)
    return ConfigError(message, source=path if line is None else f"{path}:{line}", key=key)


def _check_gnss_section(g: GnssSection, path: Path) -> None:
    if not all(math.isfinite(x) and abs(x) < MAX_LEVER_ARM_M for x in g.lever_arm_m):
        raise manifest_error(f"each component must be finite and below {MAX_LEVER_ARM_M:g} m in "
                             f"magnitude, got {list(g.lever_arm_m)}", path, "gnss.lever_arm_m")
    for k, hi in (("sigma_m", MAX_SIGMA_M), ("vel_sigma_mps", MAX_VEL_SIGMA_MPS)):
        v = getattr(g, k)
        if v is not None and not (math.isfinite(v) and 0 < v <= hi):
            raise manifest_error(f"must be > 0 and <= {hi:g}, got {v:g}", path, f"gnss.{k}")
    if g.origin_lla is not None:
        la, lo, h = g.origin_lla
        if not (abs(la) <= 90 and abs(lo) <= 360 and math.isfinite(h) and abs(h) < 1e5):
            raise manifest_error("must be [lat_deg, lon_deg, h_m]", path, "gnss.origin_lla")
    if not 1 <= g.max_q <= 7:
        raise manifest_error("must be 1..7 (RTKLIB Q)", path, "gnss.max_q")


def _resolve(base: Path, p: str) -> Path:
    q = Path(p).expanduser()
    return q if q.is_absolute() else base / q


def _R_body_imu(sec: ImuSection, stream: ImuStream, source) -> np.ndarray:
    if sec.axes is not None and sec.R_body_imu is not None:
        raise ConfigError("give axes or R_body_imu, not both", source=source, key="imu.axes")
    if sec.R_body_imu is not None:
        R = np.array(sec.R_body_imu, float)
        if not (np.isfinite(R).all() and np.allclose(R @ R.T, np.eye(3), atol=1e-6)
                and np.linalg.det(R) > 0):
            raise ConfigError("must be a rotation matrix (orthonormal, det +1)", source=source,
                              key="imu.R_body_imu")
        return R
    axes = sec.axes or stream.axes
    if axes is None:
        raise ConfigError(f"format {sec.format!r} gives the samples in the IMU's own axes: say "
                          "how they sit in the body with axes = \"frd\" (or \"flu\", \"rfu\", ...) "
                          "or R_body_imu = [[...], [...], [...]]", source=source, key="imu.axes")
    if stream.axes is not None and sec.axes is not None and sec.axes.lower() != stream.axes:
        log.info("%s: imu.axes %r overrides the format's own %r", source, sec.axes, stream.axes)
    try:
        return R_body_from_axes(axes)
    except ValueError as e:
        raise ConfigError(str(e), source=source, key="imu.axes") from None


def _noise(sec: ImuSection, source) -> ImuNoiseSpec:
    if sec.noise is None:
        raise ConfigError("missing: give noise = { preset = \"consumer-mems\" } (presets: "
                          "navigation, tactical, industrial-mems, consumer-mems) or the explicit "
                          "keys", source=source, key="imu.noise")
    try:
        return noise_from_spec(sec.noise)
    except ConfigError as e:
        msg = str(e).replace(f"[{e.key}] ", "", 1) if e.key else str(e)
        key = f"imu.noise.{e.key}" if e.key else "imu.noise"
        raise manifest_error(msg, Path(source), key) from None


def gnss_fixes(gs: GnssStream, sec: GnssSection, t: np.ndarray, source) -> GnssFixes:
    q = gs.quality
    keep = q <= sec.max_q
    if not keep.all():
        log.info("%s: %d fixes with Q > %d dropped", source, int((~keep).sum()), sec.max_q)
    sig = gs.pos_sigma_n.copy()
    miss = ~np.isfinite(sig)
    if miss.any():
        fill = np.array([sec.sigma_m if sec.sigma_m is not None
                         else DEFAULT_SIGMA_BY_Q.get(int(k), DEFAULT_SIGMA_BY_Q[0]) for k in q])
        sig[miss] = np.broadcast_to(fill[:, None], sig.shape)[miss]
    vel = gs.vel_n.copy()
    vsig = gs.vel_sigma_n.copy()
    if not sec.use_velocity:
        vel[:] = np.nan
        vsig[:] = np.nan
    else:
        has = np.isfinite(vel).all(axis=1)
        vmiss = has[:, None] & ~(np.isfinite(vsig) & (vsig > 0))
        vsig[vmiss] = sec.vel_sigma_mps if sec.vel_sigma_mps is not None else DEFAULT_VEL_SIGMA_MPS
        vel[~has] = np.nan
        vsig[~has] = np.nan
    return GnssFixes(t=t[keep], lla=gs.lla[keep], pos_sigma_n=sig[keep], vel_n=vel[keep],
                     vel_sigma_n=vsig[keep], quality=q[keep])


def _with_implied(m: Manifest, base: Path) -> tuple[Manifest, frozenset]:
    """``m`` with the sections an autopilot log gives by default (manifest_aircraft.py), and
    their names."""
    cls = {"gnss": GnssSection, "truth": TruthSection, **air.SECTION_CLASSES}
    implied = air.implied_sections(m, base, _resolve)
    return dataclasses.replace(m, **{name: cls[name](path=p, format=f)
                                     for name, (_n, p, f) in implied.items()}), frozenset(implied)


def _read_gnss(m: Manifest, base: Path, imu: ImuStream, path: Path) -> GnssStream | None:
    if m.gnss is None:
        return None
    g = m.gnss
    gopts = ReadOptions(gps_week=g.gps_week, origin_lla_deg=g.origin_lla, sigma_m=g.sigma_m,
                        vel_sigma_mps=g.vel_sigma_mps)
    gs = READERS[g.format].gnss(_resolve(base, g.path), gopts)
    if len(gs) == 0:
        raise DataValidationError("no usable GNSS fixes in the file", stream="gnss")
    if gs.clock != imu.clock:
        raise ConfigError(f"the IMU ({m.imu.format}: {_clock_name(imu.clock)}) and the GNSS "
                          f"({g.format}: {_clock_name(gs.clock)}) are on different clocks",
                          source=path, key="gnss.format")
    return gs


def _read_fixes(m: Manifest, gs: GnssStream, t_imu: np.ndarray, ref: int, imu: ImuStream,
                path: Path) -> GnssFixes:
    t_g = (gs.t0_s - ref) + gs.t + m.gnss.time_offset_s
    _check_overlap("gnss", t_g, t_imu, ref, imu.clock, gs.source, imu.source)
    inside = (t_g >= t_imu[0]) & (t_g <= t_imu[-1])
    if not inside.all():
        log.info("%s: %d GNSS fixes outside the IMU span dropped", path, int((~inside).sum()))
    fixes = gnss_fixes(_select(gs, inside), m.gnss, t_g[inside], path)
    if len(fixes) == 0:
        raise DataValidationError(f"no GNSS fix with Q <= {m.gnss.max_q} inside the IMU span",
                                  stream="gnss")
    return fixes


def _read_nav(stream: str, sec, base: Path, ref: int, imu: ImuStream, path: Path,
              implied: frozenset = frozenset()):
    """A navigation solution of an autopilot log (``[onboard]``, or ``[truth]`` from a
    simulator's ground truth) as (Trajectory, whether its height is known). One read by default
    (not written in the manifest) that the log cannot give is left out with a warning: it is
    for evaluation only."""
    r = READERS[sec.format]
    fn = r.onboard if stream == "onboard" else r.ground_truth
    try:
        ns = fn(_resolve(base, sec.path), ReadOptions())
        air.check_clock(stream, ns.clock, imu.clock, sec.format, path)
        t = (ns.t0_s - ref) + ns.t + sec.time_offset_s
        return air.nav_trajectory(ns, t, reference=stream == "truth"), ns.height_known
    except (LogFormatError, DataValidationError) as e:
        if stream not in implied:
            raise
        log.warning("%s: no %s trajectory read (%s)", path, stream, str(e)[-200:])
        return None, True


def _read_truth(m: Manifest, base: Path, ref: int, imu: ImuStream, path: Path,
                implied: frozenset):
    if m.truth is None:
        return None, True
    r = READERS[m.truth.format]
    if r.truth is not None:
        return r.truth(_resolve(base, m.truth.path), ref - m.truth.time_offset_s), True
    return _read_nav("truth", m.truth, base, ref, imu, path, implied)


def _read_sensor(name: str, m: Manifest, base: Path, ref: int, imu: ImuStream,
                 t_imu: np.ndarray, R: np.ndarray, path: Path):
    sec = getattr(m, name)
    s = getattr(READERS[sec.format], name)(_resolve(base, sec.path), ReadOptions())
    air.check_clock(name, s.clock, imu.clock, sec.format, path)
    t = (s.t0_s - ref) + s.t + sec.time_offset_s
    _check_overlap(name, t, t_imu, ref, imu.clock, s.source, imu.source)
    inside = (t >= t_imu[0]) & (t <= t_imu[-1])
    if not inside.all():
        log.info("%s: %d %s samples outside the IMU span dropped", path, int((~inside).sum()),
                 name)
    s = dataclasses.replace(s, t=s.t[inside], values=s.values[inside], sigma=s.sigma[inside])
    return air.sensor_samples(s, air.section_sigma(name, sec), t[inside], R)


def _aircraft(m: Manifest, base: Path, ref: int, imu: ImuStream, t_imu: np.ndarray,
              R: np.ndarray, path: Path, implied: frozenset) -> tuple[dict, dict[str, str]]:
    """The FlightLog's aircraft streams and onboard estimate, and their FlightMeta.extra."""
    out: dict = {}
    extra: dict[str, str] = {}
    for name in air.SENSORS:
        sec = getattr(m, name)
        if sec is not None:
            out[name] = _read_sensor(name, m, base, ref, imu, t_imu, R, path)
            extra[f"{name}_format"] = sec.format
    if m.onboard is not None:
        out["onboard"], known = _read_nav("onboard", m.onboard, base, ref, imu, path, implied)
        if out["onboard"] is not None:
            extra["onboard_format"] = m.onboard.format
        if not known:
            extra["onboard_height"] = "unknown"
    return out, extra


def load_manifest(path: str | Path) -> FlightLog:
    """Read a dataset manifest and the logs it names into one FlightLog (see module doc)."""
    path = Path(path)
    base = path.resolve().parent
    m, implied = _with_implied(parse_manifest(path), base)
    isec = m.imu
    imu = READERS[isec.format].imu(_resolve(base, isec.path), ReadOptions(gps_week=isec.gps_week))
    R = _R_body_imu(isec, imu, path)
    noise = _noise(isec, path)
    gs = _read_gnss(m, base, imu, path)
    # common reference: the whole second at or before the first sample
    firsts = [imu.t0_s + imu.t[0] + isec.time_offset_s]
    if gs is not None:
        firsts.append(gs.t0_s + gs.t[0] + m.gnss.time_offset_s)
    ref = int(math.floor(min(firsts)))
    t_imu = (imu.t0_s - ref) + imu.t + isec.time_offset_s
    samples = ImuSamples(t=t_imu, gyro=imu.gyro @ R.T, accel=imu.accel @ R.T)
    _check_imu_rate(samples, imu.source)
    gaps = samples.gaps()
    if gaps:
        log.warning("%s: %d IMU gaps longer than 3 sample periods (reported, not filled), e.g. "
                    "%.3f -> %.3f s after %d", imu.source, len(gaps), gaps[0][0], gaps[0][1], ref)
    fixes = None if gs is None else _read_fixes(m, gs, t_imu, ref, imu, path)
    truth, truth_height_known = _read_truth(m, base, ref, imu, path, implied)
    streams, air_extra = _aircraft(m, base, ref, imu, t_imu, R, path, implied)
    if not truth_height_known:
        air_extra["truth_height"] = "unknown"
    meta = FlightMeta(
        name=m.name or path.parent.name,
        imu_noise=noise,
        lever_arm_b=np.array(m.gnss.lever_arm_m if m.gnss else (0.0, 0.0, 0.0)),
        R_body_imu=R,
        time_system="gpst" if imu.clock == CLOCK_GPST else "file",
        time_ref_s=float(ref),
        provenance=f"manifest {path.resolve()}",
        extra={"manifest": str(path.resolve()), "imu_format": isec.format,
               "imu_path": imu.source, "gnss_format": m.gnss.format if m.gnss else "",
               "gnss_path": gs.source if gs else "", "clock": imu.clock,
               "description": m.description, **_imu_range(isec, path),
               **(_vehicle(m.vehicle, path) if m.vehicle is not None else {}), **air_extra},
    )
    return FlightLog(meta=meta, imu=samples, gnss=fixes, truth=truth, **streams)


#: below this median IMU rate no strapdown navigation is possible (logs written at a low
#: logging rate, e.g. PX4's SDLOG_PROFILE without high-rate sensor_combined)
MIN_IMU_RATE_HZ = 20.0


def _check_imu_rate(imu: ImuSamples, source: str) -> None:
    rate = imu.rate_hz
    if not rate >= MIN_IMU_RATE_HZ:
        raise DataValidationError(
            f"{source}: the IMU is logged at {rate:.3g} Hz, too low for strapdown navigation "
            f"(at least {MIN_IMU_RATE_HZ:g} Hz is needed; log the IMU at its full rate)",
            stream="imu")


def _clock_name(clock: str) -> str:
    return {"gpst": "GPS time"}.get(clock, clock)


def _select(gs: GnssStream, mask: np.ndarray) -> GnssStream:
    return GnssStream(t0_s=gs.t0_s, t=gs.t[mask], lla=gs.lla[mask], pos_sigma_n=gs.pos_sigma_n[mask],
                      vel_n=gs.vel_n[mask], vel_sigma_n=gs.vel_sigma_n[mask],
                      quality=gs.quality[mask], clock=gs.clock, source=gs.source)


def _check_overlap(stream: str, t_s: np.ndarray, t_imu: np.ndarray, ref: int, clock: str,
                   src_s: str, src_imu: str) -> None:
    if t_s[-1] < t_imu[0] or t_s[0] > t_imu[-1]:
        raise DataValidationError(
            f"time span {describe_span(ref + t_s[0], ref + t_s[-1], clock)} of {src_s} does not "
            f"overlap the IMU's {describe_span(ref + t_imu[0], ref + t_imu[-1], clock)} "
            f"({src_imu}); fix the clocks or set time_offset_s", stream=stream)
    lo, hi = max(t_s[0], t_imu[0]), min(t_s[-1], t_imu[-1])
    if hi - lo < 0.5 * (t_imu[-1] - t_imu[0]):
        log.warning("%s covers only %.1f s of the IMU's %.1f s", src_s, hi - lo,
                    t_imu[-1] - t_imu[0])
