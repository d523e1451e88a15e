"""When a sensor's readings count as stale: one rule, judged in one place.

The camera reader reports a stale camera, the Brain stops a recording mode that
waits in vain for the picture before an action, and navigation gives up without
pictures: all three ask the same ``Staleness``, built once from the config.
"""

from __future__ import annotations

import math

from memory import names
from memory.clock import Clock
from memory.store import Memory

CAMERA_STALE_AFTER_S = 3.0  # [s] the config's camera.stale_after_s by default


class Staleness:
    """Readings under ``name`` are stale when nothing newer came for longer than
    ``after_s`` [s]. The silence counts from the latest reading, or from ``since_s``
    when that is later (the end of the last action, the start of a behaviour: a
    wait begins then); with neither it is endless, so a sensor never heard is stale."""

    def __init__(self, memory: Memory, clock: Clock, name: str, after_s: float) -> None:
        self.memory = memory
        self.clock = clock
        self.name = name
        self.after_s = float(after_s)

    @classmethod
    def of_camera(cls, memory: Memory, clock: Clock, after_s: float = CAMERA_STALE_AFTER_S) -> "Staleness":
        return cls(memory, clock, names.CAMERA_FRAME, after_s)

    def silent_s(self, since_s: float | None = None) -> float:
        """[s] without a new reading (``math.inf`` when there is none and no ``since_s``)."""
        latest = self.memory.latest(self.name)
        heard_s = max(-math.inf if latest is None else latest.timestamp, -math.inf if since_s is None else since_s)
        return self.clock.now() - heard_s

    def is_stale(self, since_s: float | None = None) -> bool:
        return self.silent_s(since_s) > self.after_s
