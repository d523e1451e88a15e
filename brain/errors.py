"""The error classes the CLI reports as one line (each package owns its own)."""

from __future__ import annotations

import importlib

# (module, class) of every package's base error; each message names the file or
# port at fault and what to do about it.
_ERROR_CLASSES = [
    ("memory.errors", "MemoryStoreError"),
    ("memory.dataset", "DatasetError"),
    ("sensors.camera", "CameraError"),
    ("body.errors", "BodyError"),
    ("sim.errors", "SimError"),
    ("brain.learning.errors", "LearningError"),
    ("brain.config", "ConfigError"),
    ("brain.control", "ControlError"),
]


def user_facing_errors() -> tuple[type[BaseException], ...]:
    found = []
    for module_name, class_name in _ERROR_CLASSES:
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        found.append(getattr(module, class_name))
    return tuple(found)
