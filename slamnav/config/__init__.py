"""The run configuration: one frozen dataclass per section, TOML in and out.

``slamnav dump-config`` prints :func:`default_config` as TOML; ``--config FILE`` reads it back
with :func:`load_config` (unknown keys are errors that name the key). Each estimator package owns
its section's dataclass (``slamnav/config/ekf.py``, ``slamnav/config/graph.py``) so that this module
imports neither numpy-heavy nor gtsam code.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

from .aircraft import AircraftConfig
from ..configtools import dumps_toml, from_dict, load_toml, loads_toml, located, to_dict
from ..errors import ConfigError
from .checks import SectionChecker
from .ekf import EkfConfig
from .graph import GraphConfig


@dataclass(frozen=True)
class OutputConfig:
    #: trajectory.csv rate: 0 means every IMU sample; otherwise Hz (>= 1)
    rate_hz: float = 0.0
    #: write run.rrd with every run (demo always does)
    rerun: bool = False

    def __post_init__(self):
        if self.rate_hz != 0 and not self.rate_hz >= 1.0:
            SectionChecker(self, "output").fail("rate_hz", "must be 0 (IMU rate) or >= 1 Hz")


@dataclass(frozen=True)
class SlamnavConfig:
    output: OutputConfig = field(default_factory=OutputConfig)
    ekf: EkfConfig = field(default_factory=EkfConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    aircraft: AircraftConfig = field(default_factory=AircraftConfig)


def default_config() -> SlamnavConfig:
    return SlamnavConfig()


def config_from_dict(data: dict, *, source=None) -> SlamnavConfig:
    """Every section is validated as it is built (``slamnav/config/checks.py``)."""
    return from_dict(SlamnavConfig, data, source=source)


def load_config(path: str | Path | None) -> SlamnavConfig:
    """The configuration file ``path`` (None: the defaults); a bad value is a ConfigError naming
    the file, the line and the key."""
    if path is None:
        return default_config()
    data = load_toml(path)
    try:
        return config_from_dict(data, source=path)
    except ConfigError as e:
        raise located(e, path) from None


def loads_config(text: str, *, source=None) -> SlamnavConfig:
    return config_from_dict(loads_toml(text, source=source), source=source)


def dumps_config(cfg: SlamnavConfig) -> str:
    """``cfg`` as TOML; an unset optional key (None: derived from the IMU noise spec, TOML has no
    null) is listed as a comment under its section's header, so the dump names every key."""
    lines = dumps_toml(to_dict(cfg)).splitlines()
    out = []
    for ln in lines:
        out.append(ln)
        section = getattr(cfg, ln[1:-1], None) if ln.startswith("[") and ln.endswith("]") else None
        if is_dataclass(section):
            out += [f"# {f.name} = (unset: derived from the IMU noise spec)"
                    for f in fields(section) if getattr(section, f.name) is None]
    return "\n".join(out) + "\n"
