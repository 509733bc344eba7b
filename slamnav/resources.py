"""Where the data shipped with slamnav live: scenarios and example datasets.

The repository keeps them in its top-level ``datasets/`` folder; the wheel ships that folder as
the package ``slamnav.datasets`` (``pyproject.toml``: ``package-dir``). This module is the one
place that knows both:

- a source tree (a plain clone run in place, or an editable install): ``datasets/`` beside the
  ``slamnav/`` that was imported, so the code and the data always come from the same tree;
- an installed wheel: the package data of ``slamnav.datasets``, through :mod:`importlib.resources`.

Everything else (``sim/scenario.py``, the demo, scripts, tests) asks here.
"""

from __future__ import annotations

import importlib.resources
from functools import lru_cache
from pathlib import Path

from .errors import SlamnavError

#: the package the wheel ships ``datasets/`` as
DATA_PACKAGE = "slamnav.datasets"
#: the walk log shipped with slamnav (BSD-3, ``datasets/real/rtklib_walk_0827/README.md``)
WALK_LOG = "real/rtklib_walk_0827"
#: three real PX4-written ULog files with a manifest each (BSD-3,
#: ``datasets/real/px4_ulog_samples/README.md``; docs/autopilot_logs.md)
PX4_SAMPLES = "real/px4_ulog_samples"


def _source_tree_datasets() -> Path | None:
    """``<root>/datasets`` when the imported ``slamnav`` sits in a source tree (its root holds
    ``pyproject.toml``); ``None`` for an installed wheel."""
    root = Path(__file__).resolve().parents[1]
    cand = root / "datasets"
    if (root / "pyproject.toml").is_file() and (cand / "__init__.py").is_file():
        return cand
    return None


@lru_cache(maxsize=1)
def datasets_dir() -> Path:
    """The folder of the shipped data (see the module docstring)."""
    src = _source_tree_datasets()
    if src is not None:
        return src
    try:
        root = importlib.resources.files(DATA_PACKAGE)
    except ModuleNotFoundError:
        raise SlamnavError(f"slamnav's shipped data ({DATA_PACKAGE}) are not installed; "
                           "reinstall slamnav") from None
    if not isinstance(root, Path):
        raise SlamnavError(f"slamnav's shipped data must be on the file system, found {root!r}")
    return root


def shipped_path(relative: str) -> Path:
    """A file or folder of the shipped data, e.g. ``"paper_uav.toml"`` or :data:`WALK_LOG`."""
    return datasets_dir() / relative


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (``datasets/*.toml``), sorted."""
    return sorted(p.stem for p in datasets_dir().glob("*.toml"))


def walk_manifest() -> Path:
    """The manifest of the shipped real walk log."""
    return shipped_path(WALK_LOG) / "flight.toml"


def px4_sample_manifest(name: str) -> Path:
    """The manifest of a shipped PX4 sample: ``"px4_events"``, ``"logging_tagged_and_default_params"``
    or ``"log_small"``."""
    return shipped_path(PX4_SAMPLES) / f"{name}.toml"
