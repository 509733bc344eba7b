"""The run configuration: one frozen dataclass per section, TOML in and out.

``slamnav dump-config`` prints :func:`default_config` as TOML; ``--config FILE`` reads it back
with :func:`load_config` (unknown keys are errors that name the key). Each estimator package owns
its section's dataclass (``slamnav/config/ekf.py``, ``slamnav/config/graph.py``) so that this module
imports neither numpy-heavy nor gtsam code.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

from ..configtools import dumps_toml, from_dict, load_toml, loads_toml, located, to_dict
from ..errors import ConfigError
from .ekf import EkfConfig
from .graph import GraphConfig


@dataclass(frozen=True)
class OutputConfig:
    #: trajectory.csv rate: 0 means every IMU sample; otherwise Hz (>= 1)
    rate_hz: float = 0.0
    #: write run.rrd with every run (demo always does)
    rerun: bool = False


@dataclass(frozen=True)
class SlamnavConfig:
    output: OutputConfig = field(default_factory=OutputConfig)
    ekf: EkfConfig = field(default_factory=EkfConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)


def default_config() -> SlamnavConfig:
    return SlamnavConfig()


def config_from_dict(data: dict, *, source=None) -> SlamnavConfig:
    cfg = from_dict(SlamnavConfig, data, source=source)
    _validate(cfg, source)
    return cfg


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
    return dumps_toml(to_dict(cfg))


#: largest 1-sigma any configuration key may give (m, m/s, deg, ppm, mrad ...): far beyond a
#: meaningful prior, small enough that its square and inverse stay finite
MAX_CONFIG_SIGMA = 1e6


def _check_sigmas(obj, prefix: str, source) -> None:
    """Every ``*sigma*`` number of the configuration has a magnitude <= MAX_CONFIG_SIGMA."""
    for f in fields(obj):
        v, key = getattr(obj, f.name), f"{prefix}{f.name}"
        if is_dataclass(v):
            _check_sigmas(v, key + ".", source)
        elif "sigma" in f.name:
            vals = v if isinstance(v, tuple) else (v,)
            if any(isinstance(x, float) and not abs(x) <= MAX_CONFIG_SIGMA for x in vals):
                raise ConfigError(f"a 1-sigma must be finite and <= {MAX_CONFIG_SIGMA:g} in "
                                  f"magnitude, got {v}", source=source, key=key)


def _validate(cfg: SlamnavConfig, source) -> None:
    _check_sigmas(cfg, "", source)
    if cfg.output.rate_hz != 0 and not cfg.output.rate_hz >= 1.0:
        raise ConfigError("must be 0 (IMU rate) or >= 1 Hz", source=source, key="output.rate_hz")
    if not cfg.graph.keyframe_dt_s > 0:
        raise ConfigError("must be > 0", source=source, key="graph.keyframe_dt_s")
    if cfg.graph.gnss_robust not in ("none", "huber", "cauchy"):
        raise ConfigError("must be none, huber or cauchy", source=source, key="graph.gnss_robust")
    if not 0 <= cfg.ekf.gate_probability < 1:
        raise ConfigError("must be in [0, 1)", source=source, key="ekf.gate_probability")
