"""What a user gets: the wheel's package list and package data cover the source tree, the
shipped data are found from an installed layout in any folder, and nothing reads outside the
repository."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

from slamnav.resources import datasets_dir, scenario_names, walk_manifest

REPO = Path(__file__).resolve().parents[1]
SETUPTOOLS = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]

#: a path into a folder beside the clone (the sibling data folder, a machine path, a quoted folder name)
OUTSIDE = re.compile(r"\.\./shared|/work/|['\"]shared['\"]|SHARED_DATA")


def test_packages_list_every_source_package():
    found = {".".join(p.parent.relative_to(REPO).parts)
             for p in (REPO / "slamnav").rglob("__init__.py")}
    assert found | {"slamnav.datasets"} == set(SETUPTOOLS["packages"])
    assert SETUPTOOLS["package-dir"] == {"slamnav.datasets": "datasets"}


def test_package_data_cover_every_shipped_file():
    root = REPO / "datasets"
    shipped = {p for pat in SETUPTOOLS["package-data"]["slamnav.datasets"] for p in root.glob(pat)}
    every = {p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
             and p.name != "__init__.py"}
    assert every and every == {p for p in shipped if p.is_file()}


def test_source_tree_reads_its_own_datasets():
    assert datasets_dir() == REPO / "datasets"
    assert {"paper_uav", "demo_mapping", "gnss_denied"} <= set(scenario_names())
    assert walk_manifest() == REPO / "datasets" / "real" / "rtklib_walk_0827" / "flight.toml"
    assert (walk_manifest().parent / "LICENSE").is_file()


def test_installed_layout_finds_the_package_data(tmp_path):
    """The wheel's layout (``site/slamnav/datasets``), with an unrelated top-level ``datasets``
    package beside it, imported from another folder: the package data are found."""
    site = tmp_path / "site"
    skip = shutil.ignore_patterns("__pycache__")
    shutil.copytree(REPO / "slamnav", site / "slamnav", ignore=skip)
    shutil.copytree(REPO / "datasets", site / "slamnav" / "datasets", ignore=skip)
    (site / "datasets").mkdir()
    (site / "datasets" / "__init__.py").write_text("")
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = ("from slamnav.resources import datasets_dir, scenario_names, walk_manifest;"
            "from slamnav.sim import scenario_path;"
            "print(datasets_dir()); print(scenario_path('paper_uav'));"
            "print(walk_manifest().is_file()); print(','.join(scenario_names()))")
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", code], cwd=work, env=env, capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert out[0] == str(site / "slamnav" / "datasets")
    assert out[1] == str(site / "slamnav" / "datasets" / "paper_uav.toml")
    assert out[2] == "True"
    assert out[3].split(",") == scenario_names()


def test_nothing_reads_outside_the_repository():
    files = [p for d in ("slamnav", "tests", "scripts", ".ci") for p in (REPO / d).rglob("*")
             if p.suffix in (".py", ".toml", ".sh", "") and p.is_file() and p != Path(__file__)
             and "__pycache__" not in p.parts]
    assert len(files) > 50
    hits = [f"{p.relative_to(REPO)}:{i}: {line.strip()}" for p in files
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
            if OUTSIDE.search(line)]
    assert hits == []
