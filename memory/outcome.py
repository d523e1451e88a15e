"""How an action ended: one vocabulary for the body, the Brain, the behaviours and
the dataset's ``outcome`` column.

``Outcome`` is a ``StrEnum``: each member *is* its text, so a dataset, a log line or
the memory log holds exactly the words it always held (``done``, ``obstacle``, ...),
and a dataset read back compares equal to the members.
"""

from __future__ import annotations

from enum import StrEnum


class Outcome(StrEnum):
    DONE = "done"  # odometry reached the goal and the robot stands still
    TIMEOUT = "timeout"  # the X-second rule: not finished in time, marked finished anyway
    STALLED = "stalled"  # the firmware reported a wheel stall
    OBSTACLE = "obstacle"  # a front sonar too near, or pre-empted by the safety back-off
    STOPPED = "stopped"  # a stop ended it (a mode change, the brain halting)
    PREEMPTED = "preempted"  # a stronger wish than a safety one took the body over

    @property
    def blocked(self) -> bool:
        """The robot met something: the escapes, the wedge count and the pose map's
        blocked edges all go by this."""
        return self in BLOCKED_OUTCOMES


BLOCKED_OUTCOMES = frozenset({Outcome.STALLED, Outcome.OBSTACLE})
# What the body judges by itself; the Brain adds STOPPED's pre-empted variants.
BODY_OUTCOMES = (Outcome.DONE, Outcome.TIMEOUT, Outcome.STALLED, Outcome.OBSTACLE)
