"""Fixtures of the fault-injection suite: the real walk log (see faultkit.walk_source)."""

from __future__ import annotations

from pathlib import Path

import pytest

from faultkit import walk_source


@pytest.fixture(scope="session")
def walk_dir() -> Path:
    d = walk_source()
    assert (d / "flight.toml").is_file(), f"real walk log not found at {d}"
    return d
