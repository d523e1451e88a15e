"""The simulator knows nothing of the brain or the body: no module of ``sim/``
imports them, at the top or inside a function."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.import_scan import imported_modules

SIM = Path(__file__).resolve().parent.parent / "sim"
FORBIDDEN = ("brain", "body", "behaviors", "sensors")


def imported_packages(source: str) -> set[str]:
    return {module.split(".")[0] for module in imported_modules(source)}


@pytest.mark.parametrize("path", sorted(SIM.rglob("*.py")), ids=lambda p: str(p.relative_to(SIM)))
def test_a_simulator_module_imports_nothing_of_the_brain_or_the_body(path):
    assert not imported_packages(path.read_text(encoding="utf-8")) & set(FORBIDDEN)


def test_the_import_scan_sees_imports_inside_functions():
    assert imported_packages("def f():\n    from body.arcos.params import MODELS\n") == {"body"}
