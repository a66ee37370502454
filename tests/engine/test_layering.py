"""The arrows point down the pipeline: the engine, the compiled systems and the plots never import sympy."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[2] / "gearsym"
FORBIDDEN = ("sympy", "gearsym.derive", "gearsym.codegen", "gearsym.models")


@pytest.mark.parametrize("path", sorted(p for d in ("engine", "compile", "plot") for p in (PACKAGE / d).glob("*.py")),
                         ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_upstream_imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        for name in names:
            assert not name.startswith(FORBIDDEN), f"{path.name} imports {name}"
