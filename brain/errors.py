"""The error classes the CLI reports as one line (each package owns its own)."""

from __future__ import annotations

from body.errors import BodyError
from brain.config import ConfigError
from brain.control import ControlError
from brain.learning.errors import LearningError
from memory.dataset import DatasetError
from memory.errors import MemoryStoreError
from sensors.camera import CameraError
from sim.errors import SimError


class TrainingError(Exception):
    """A training that ended before its actions were recorded (a quiet camera, a
    lost link, a stop); the message names the dataset, how far it got and why."""


class GoalPictureError(Exception):
    """A goal picture the model cannot compare with its own (another size); the
    message names the picture, both sizes and what to do."""


def user_facing_errors() -> tuple[type[BaseException], ...]:
    """Each message names the file or port at fault and what to do about it."""
    return (MemoryStoreError, DatasetError, CameraError, BodyError, SimError, LearningError, ConfigError,
            ControlError, TrainingError, GoalPictureError)
