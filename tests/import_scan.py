"""The modules a source file imports, at the top or inside a function, for the
tests that keep a package's imports inside its room."""

from __future__ import annotations

import ast


def imported_modules(source: str) -> set[str]:
    """Absolute module names (``a.b`` of ``import a.b`` and ``from a.b import c``); relative imports left out."""
    modules = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules.add(node.module)
    return modules
