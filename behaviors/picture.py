"""The picture before an action: one rule for the recorder and for navigation.

A picture shows where the next action starts only if it was taken with the robot
standing still after the last action: later than that action's end plus the
settle time (the mast still sways and the camera still exposes the last motion
for a moment after the wheels stop), and while no motion is under way. The
training recorder (``brain.loop.Brain``) writes that picture beside the action;
the navigate behaviour localizes on it. Both ask here, so a dataset's pictures
and the ones navigation sees are taken alike.
"""

from __future__ import annotations

from memory import names
from memory.store import Memory


def last_action_end_s(memory: Memory) -> float | None:
    """When [s, clock] the last action ended, by its result in Memory; None before any."""
    result = memory.latest(names.BODY_RESULT)
    return None if result is None else result.value.ended_s


def picture_before_action(memory: Memory, settle_s: float, after_s: float | None = None):
    """The latest camera frame (a Memory entry) if it may stand for the pose the
    next action starts from, else None (wait for the next frame). ``after_s``: when
    the last action ended [s] (default: by its result in Memory); ``settle_s`` [s]:
    how long after that the picture must be."""
    motion = memory.latest(names.BODY_MOTION)
    if motion is not None and motion.value is not None:
        return None  # still moving
    frame = memory.latest(names.CAMERA_FRAME)
    if frame is None:
        return None
    if after_s is None:
        after_s = last_action_end_s(memory)
    if after_s is not None and frame.timestamp <= after_s + settle_s:
        return None
    return frame
