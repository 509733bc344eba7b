"""No import cycle in slamnav/ (issue 18's bar), function-level imports included.

Every ``import``/``from ... import`` anywhere in a module's AST (module level, inside functions,
under ``TYPE_CHECKING``) is an edge of two graphs: modules (``slamnav.ekf.filter``) and top-level
units (``slamnav.ekf``, ``slamnav.config``, ...). The strongly connected components with more than
one member are the cycles; they must be exactly the known ones below, so a new cycle (a new
component, or one that grows or merges a known one) fails."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

import slamnav

ROOT = Path(slamnav.__file__).parent

#: cycles that need the restructuring of issue 18 (a ``slamnav/config/`` package below the
#: estimators; the evaluation and the recording below the pipeline). Remove an entry when its
#: cycle is gone: the test also fails on a known cycle that no longer exists.
KNOWN_MODULE_CYCLES: frozenset[frozenset[str]] = frozenset()
KNOWN_UNIT_CYCLES: frozenset[frozenset[str]] = frozenset()


def _modules() -> dict[str, Path]:
    mods = {}
    for p in ROOT.rglob("*.py"):
        parts = ["slamnav", *p.relative_to(ROOT).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = p
    return mods


def _targets(name: str, is_pkg: bool, node: ast.AST, mods: dict[str, Path]) -> list[str]:
    """The slamnav modules an import statement of module ``name`` loads (the deepest existing)."""
    if isinstance(node, ast.Import):
        raw = [a.name for a in node.names]
    else:
        base = name.split(".") if is_pkg else name.split(".")[:-1]
        if node.level:
            base = base[:len(base) - (node.level - 1)]
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        raw = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in node.names]
    out = []
    for t in raw:
        while t and t not in mods:
            t = t.rpartition(".")[0]
        if t.startswith("slamnav") and t != name:
            out.append(t)
    return out


def import_edges() -> set[tuple[str, str]]:
    mods = _modules()
    edges = set()
    for name, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                edges.update((name, t) for t in _targets(name, path.name == "__init__.py", node, mods))
    return edges


def cycles(edges: set[tuple[str, str]]) -> set[frozenset[str]]:
    """Strongly connected components with more than one member."""
    names = sorted({n for e in edges for n in e})
    ix = {n: i for i, n in enumerate(names)}
    a = csr_matrix((np.ones(len(edges)), ([ix[s] for s, _ in edges], [ix[t] for _, t in edges])),
                   shape=(len(names), len(names)))
    _, label = connected_components(a, directed=True, connection="strong")
    groups: dict[int, set[str]] = {}
    for n in names:
        groups.setdefault(int(label[ix[n]]), set()).add(n)
    return {frozenset(g) for g in groups.values() if len(g) > 1}


def _unit(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_cycle_finder_finds_a_cycle_and_ignores_a_chain():
    assert cycles({("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")}) == {frozenset("abc")}
    assert cycles({("a", "b"), ("b", "c"), ("a", "c")}) == set()


def test_function_level_imports_are_edges():
    edges = import_edges()
    # slamnav/cli.py imports the simulator inside its `simulate` command only
    assert ("slamnav.cli", "slamnav.sim") in edges


def test_no_module_level_import_cycle():
    assert cycles(import_edges()) == set(KNOWN_MODULE_CYCLES)


def test_no_package_level_import_cycle():
    units = {(_unit(s), _unit(t)) for s, t in import_edges() if _unit(s) != _unit(t)}
    assert cycles(units) == set(KNOWN_UNIT_CYCLES)
