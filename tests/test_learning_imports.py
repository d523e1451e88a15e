"""The learning code is pure algorithms: no module of ``brain/learning/`` imports
anything but the standard library, the numerical libraries (numpy, scipy,
OpenCV, and cvxopt for its sparse Cholesky) and ``brain.learning`` itself, at the
top or inside a function."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from tests.import_scan import imported_modules

LEARNING = Path(__file__).resolve().parent.parent / "brain" / "learning"
NUMERICAL = {"numpy", "scipy", "cv2", "cvxopt"}


def foreign(modules: set[str]) -> set[str]:
    return {m for m in modules if m.split(".")[0] not in sys.stdlib_module_names | NUMERICAL
            and m != "brain.learning" and not m.startswith("brain.learning.")}


@pytest.mark.parametrize("path", sorted(LEARNING.rglob("*.py")), ids=lambda p: str(p.relative_to(LEARNING)))
def test_a_learning_module_imports_only_numerics_and_learning(path):
    assert foreign(imported_modules(path.read_text(encoding="utf-8"))) == set()


def test_the_scan_sees_the_brain_and_the_body_even_inside_functions():
    source = "import numpy as np\ndef f():\n    from brain.session import RobotSession\n    import body.arcos\n"
    assert foreign(imported_modules(source)) == {"brain.session", "body.arcos"}
