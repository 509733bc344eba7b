"""The manifest of a live source (docs/live.md): ``[source]`` says where the samples come from,
``[imu] noise`` and ``[gnss] lever_arm_m`` are as in a file manifest (slamnav/io/manifest.py).

```toml
name = "bench"
[source]
url = "udp://127.0.0.1:14550"   # udp:// (listen), udpout://, tcp://, serial:/dev/ttyUSB0:921600
format = "mavlink"
[imu]
noise = { preset = "tactical" }
[gnss]
lever_arm_m = [0.0, 0.0, -0.1]
```
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..configtools import from_dict, load_toml, located
from ..errors import ConfigError
from ..imu_presets import noise_from_spec
from ..io.manifest import MAX_LEVER_ARM_M, manifest_error
from ..types import FlightMeta
from .mavlink_codec import ImuScale

#: ``mavlink``: a MAVLink connection at ``url``; ``tail``: growing files, ``[imu] path`` (EuRoC
#: CSV, ``format = "euroc"``) and ``[gnss] path`` (RTKLIB .pos, ``format = "rtklib-pos"``)
FORMATS = ("mavlink", "tail")
TAIL_FORMATS = {"imu": ("euroc",), "gnss": ("rtklib-pos",)}
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class SourceSection:
    url: str = ""
    format: str = "mavlink"
    #: the stream ends after this long without a message, once it has started (s)
    idle_timeout_s: float = 5.0
    #: give up when nothing arrives for this long at the start (s; 0: wait for ever)
    start_timeout_s: float = 0.0
    #: the reorder buffer holds a sample until one this much later (stream clock, s) arrived
    reorder_window_s: float = 0.02
    #: isam2: with a backlog above this (s) updates skip relinearisation (0: never)
    behind_s: float = 1.0
    #: SCALED_IMU / RAW_IMU units: rad/s and m/s^2 per count (defaults: mrad/s and mG)
    gyro_scale: float = ImuScale.gyro
    accel_scale: float = ImuScale.accel


@dataclass(frozen=True)
class LiveImuSection:
    noise: dict
    path: str | None = None  #: tail only: the growing file, and its format and axes
    format: str = "euroc"
    axes: str | None = None
    R_body_imu: tuple[Vec3, Vec3, Vec3] | None = None


@dataclass(frozen=True)
class LiveGnssSection:
    lever_arm_m: Vec3 = (0.0, 0.0, 0.0)
    path: str | None = None  #: tail only; the other keys as in a file manifest
    format: str = "rtklib-pos"
    use_velocity: bool = True
    sigma_m: float | None = None
    vel_sigma_mps: float | None = None
    max_q: int = 6


@dataclass(frozen=True)
class LiveManifest:
    source: SourceSection
    imu: LiveImuSection
    gnss: LiveGnssSection = LiveGnssSection()
    name: str = "live"
    description: str = ""


@dataclass(frozen=True, eq=False)
class LiveSetup:
    """What a live run needs from the manifest."""

    source: SourceSection
    meta: FlightMeta
    scale: ImuScale
    path: Path
    manifest: LiveManifest | None = None


def is_live_manifest(path: Path) -> bool:
    try:
        return "source" in load_toml(path)
    except ConfigError:
        return False


def load_live_manifest(path: str | Path) -> LiveSetup:
    path = Path(path)
    data = load_toml(path)
    for key in ("source", "imu"):
        if not isinstance(data.get(key), dict):
            raise ConfigError("a live manifest needs this table", source=path, key=key)
    try:
        m = from_dict(LiveManifest, data, source=path)
    except ConfigError as e:
        raise located(e, path) from None
    s = m.source
    if s.format not in FORMATS:
        raise manifest_error(f"unknown live format {s.format!r} (known: {', '.join(FORMATS)})",
                             path, "source.format")
    _check_streams(m, path)
    for k in ("idle_timeout_s", "start_timeout_s", "reorder_window_s", "behind_s", "gyro_scale",
              "accel_scale"):
        v = getattr(s, k)
        if not (math.isfinite(v) and v >= 0):
            raise manifest_error(f"must be a finite number >= 0, got {v!r}", path, f"source.{k}")
    if not all(math.isfinite(x) and abs(x) < MAX_LEVER_ARM_M for x in m.gnss.lever_arm_m):
        raise manifest_error(f"each component must be finite and below {MAX_LEVER_ARM_M:g} m",
                             path, "gnss.lever_arm_m")
    try:
        noise = noise_from_spec(m.imu.noise)
    except ConfigError as e:
        raise manifest_error(str(e), path, "imu.noise") from None
    meta = FlightMeta(name=m.name, imu_noise=noise, lever_arm_b=list(m.gnss.lever_arm_m),
                      time_system="file", provenance=f"live {s.format} {s.url}")
    return LiveSetup(s, meta, ImuScale(s.gyro_scale, s.accel_scale), path, m)


def _check_streams(m: LiveManifest, path: Path) -> None:
    """``mavlink`` needs the url; ``tail`` the files and their formats."""
    if m.source.format == "mavlink":
        if not m.source.url:
            raise manifest_error("required for format = \"mavlink\"", path, "source.url")
        from .source import connection_spec
        try:
            connection_spec(m.source.url)
        except ConfigError as e:
            raise manifest_error(str(e), path, "source.url") from None
        return
    if m.imu.path is None:
        raise manifest_error("required for format = \"tail\" (the growing EuRoC IMU CSV)",
                             path, "imu.path")
    for name, sec in (("imu", m.imu), ("gnss", m.gnss)):
        if sec.format not in TAIL_FORMATS[name]:
            raise manifest_error(f"a followed {name} file must be one of "
                                 f"{', '.join(TAIL_FORMATS[name])}", path, f"{name}.format")
