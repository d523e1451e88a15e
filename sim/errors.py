"""The simulator's one error class: the CLI prints its message as a single line."""

from __future__ import annotations


class SimError(Exception):
    """A world file, pose string or simulator request that cannot be used; the
    message names the file (and line and field) or the argument, and what to do."""
