"""The simulator knows nothing of the brain or the body: no module of ``sim/``
imports them, at the top or inside a function."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SIM = Path(__file__).resolve().parent.parent / "sim"
FORBIDDEN = ("brain", "body", "behaviors", "sensors")


def imported_packages(source: str) -> set[str]:
    packages = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            packages.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            packages.add(node.module.split(".")[0])
    return packages


@pytest.mark.parametrize("path", sorted(SIM.rglob("*.py")), ids=lambda p: str(p.relative_to(SIM)))
def test_a_simulator_module_imports_nothing_of_the_brain_or_the_body(path):
    assert not imported_packages(path.read_text(encoding="utf-8")) & set(FORBIDDEN)


def test_the_import_scan_sees_imports_inside_functions():
    assert imported_packages("def f():\n    from body.arcos.params import MODELS\n") == {"body"}
