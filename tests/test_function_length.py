"""No function in slamnav/ is longer than 100 lines (issue 18's bar), nested functions counted in
their enclosing one and on their own. The ones that remain are a named allow-list: each entry
says why it is still long; remove it when it is split (the test also fails on an entry that is no
longer long, or no longer exists)."""

from __future__ import annotations

import ast
from pathlib import Path

import slamnav

ROOT = Path(slamnav.__file__).parent
MAX_LINES = 100

#: "module:qualified.name" -> why it is still long (none left: every function is split)
ALLOWED_LONG: dict[str, str] = {}


def long_functions(root: Path = ROOT, limit: int = MAX_LINES) -> dict[str, int]:
    """``{"module:qualname": lines}`` of every function (methods and nested ones included)
    longer than ``limit`` lines (decorators excluded) in the package under ``root``."""
    out: dict[str, int] = {}
    for path in sorted(root.rglob("*.py")):
        parts = ["slamnav", *path.relative_to(root).with_suffix("").parts]
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)

        def walk(node: ast.AST, prefix: str) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    name = prefix + child.name
                    n = child.end_lineno - child.lineno + 1
                    if n > limit:
                        out[f"{module}:{name}"] = n
                    walk(child, name + ".")
                elif isinstance(child, ast.ClassDef):
                    walk(child, prefix + child.name + ".")

        walk(ast.parse(path.read_text(encoding="utf-8"), str(path)), "")
    return out


def test_finder_measures_a_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(101))
    (tmp_path / "m.py").write_text(f"class C:\n    def f(self):\n    {body.replace(chr(10), chr(10) + '    ')}\n"
                                   "def g():\n    return 1\n")
    assert long_functions(tmp_path) == {"slamnav.m:C.f": 102}


def test_no_function_longer_than_100_lines_but_the_named_ones():
    assert set(long_functions()) == set(ALLOWED_LONG)
