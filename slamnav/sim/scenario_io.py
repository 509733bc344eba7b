"""The scenario loader: a shipped name or a path -> a validated :class:`~slamnav.sim.scenario.Scenario`.

:func:`load_scenario` rejects unknown keys (via :func:`slamnav.configtools.from_dict`) and
impossible values (:mod:`slamnav.sim.validate`) with a :class:`~slamnav.errors.ConfigError` naming
the dotted key, e.g. ``segment[2].rate_dps``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..configtools import from_dict, loads_toml, read_text
from ..errors import ConfigError
from ..resources import scenario_names, shipped_path
from .scenario import Scenario
from .validate import validate_scenario


def scenario_path(name_or_path: str) -> Path:
    """``"paper_uav"`` -> the shipped ``paper_uav.toml`` (:mod:`slamnav.resources`); an existing
    path passes through."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists() or len(p.parts) > 1:
        if not p.exists():
            raise ConfigError("scenario file not found", source=p)
        return p
    cand = shipped_path(f"{name_or_path}.toml")
    if cand.exists():
        return cand
    known = ", ".join(scenario_names())
    raise ConfigError(f"unknown scenario {name_or_path!r} (shipped: {known})", key="scenario")


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file (see module docstring)."""
    return loads_scenario(read_text(path), source=str(Path(path)))


def loads_scenario(text: str, *, source: str = "<string>") -> Scenario:
    data = loads_toml(text, source=source)
    for k in ("toml_text", "source"):
        if k in data:
            raise ConfigError(f"unknown key {k!r}", source=source, key=k)
    sc = from_dict(Scenario, data, source=source)
    sc = dataclasses.replace(sc, toml_text=text, source=source)
    validate_scenario(sc)
    return sc
