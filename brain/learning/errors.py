"""The learning package's error classes: the CLI prints their message as one line."""

from __future__ import annotations


class LearningError(Exception):
    """Settings, arrays or a model that the learning code cannot use; the message
    says which value is wrong and what to do about it."""


class ModelMismatchError(LearningError):
    """A saved model built with other feature settings than the caller expects; the
    message names every differing setting, so the user knows what to re-run."""
