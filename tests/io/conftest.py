"""Fixtures of the io tests: where the real data live, and small valid files of each format."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from slamnav.resources import walk_manifest


def gtsam_data_dir() -> Path:
    """The ``Data`` folder of the installed gtsam wheel, found without importing gtsam."""
    spec = importlib.util.find_spec("gtsam")
    assert spec is not None and spec.submodule_search_locations, "gtsam is not installed"
    return Path(list(spec.submodule_search_locations)[0]) / "Data"


@pytest.fixture(scope="session")
def walk_dir() -> Path:
    """The real walk log shipped in ``datasets/real/rtklib_walk_0827``."""
    man = walk_manifest()
    assert man.is_file(), f"real walk log not found at {man}"
    return man.parent


@pytest.fixture(scope="session")
def kitti_files() -> tuple[Path, Path]:
    d = gtsam_data_dir()
    imu, gps = d / "KittiEquivBiasedImu.txt", d / "KittiGps_converted.txt"
    assert imu.is_file() and gps.is_file(), f"KITTI files not found in {d}"
    return imu, gps
