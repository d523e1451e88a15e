"""The behaviour lifecycle (py_trees' shape) and the motion wishes behaviours make.

A behaviour's ``update()`` returns at once with a ``Status``. Behaviours never drive
the motors: they state a ``MotionRequest`` (ARIA's "desire") and the Brain's resolver
picks the strongest one. The outcome of an executed request comes back through
``on_result``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from enum import Enum

_request_ids = itertools.count(1)


class Status(Enum):
    INVALID = "invalid"
    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


# Priorities: safety always wins.
PRIORITY_AVOID = 100
PRIORITY_TELEOP = 20
PRIORITY_TASK = 10


@dataclass(frozen=True)
class MotionRequest:
    """One discrete action: a signed forward distance and a counter-clockwise turn."""

    action: str  # the name written to the dataset: "move", "left", "right", "obstacle", ...
    distance_mm: float = 0.0
    rotation_deg: float = 0.0
    priority: int = PRIORITY_TASK
    source: str = ""
    timeout_s: float = 10.0  # the thesis's X-second rule
    request_id: int = field(default_factory=lambda: next(_request_ids))

    @property
    def is_stop(self) -> bool:
        return self.distance_mm == 0.0 and self.rotation_deg == 0.0

    @property
    def moves_forward(self) -> bool:
        return self.distance_mm > 0.0


@dataclass(frozen=True)
class ActionResult:
    request: MotionRequest
    outcome: str  # "done", "timeout", "stalled", "obstacle" (pre-empted by avoidance), "stopped"
    distance_mm: float  # achieved, by odometry
    rotation_deg: float
    started_s: float
    ended_s: float


@dataclass(frozen=True)
class ActionSet:
    """What each action name means for the body; action names are data."""

    steps: dict  # name -> (distance_mm, rotation_deg)

    @classmethod
    def thesis(cls, step_mm: float = 500.0, turn_deg: float = 90.0) -> "ActionSet":
        return cls({"move": (step_mm, 0.0), "left": (0.0, turn_deg), "right": (0.0, -turn_deg)})

    @property
    def names(self) -> list[str]:
        return list(self.steps)

    def request(self, name: str, source: str, priority: int = PRIORITY_TASK, timeout_s: float = 10.0) -> MotionRequest:
        distance_mm, rotation_deg = self.steps[name]
        return MotionRequest(name, distance_mm, rotation_deg, priority, source, timeout_s)


class Behaviour:
    """Base: subclasses implement ``update`` (and optionally ``initialise``,
    ``terminate``, ``on_result``); ``request`` holds the current motion wish."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.status = Status.INVALID
        self.request: MotionRequest | None = None
        self.reason = ""  # why it finished, for status reports

    def initialise(self) -> None:
        pass

    def update(self) -> Status:
        raise NotImplementedError

    def terminate(self, status: Status) -> None:
        pass

    def on_result(self, result: ActionResult) -> None:
        pass

    def tick(self) -> Status:
        if self.status is not Status.RUNNING:
            self.initialise()
        self.status = self.update()
        if self.status is not Status.RUNNING:
            self.request = None
            self.terminate(self.status)
        return self.status

    def stop(self, reason: str = "stopped") -> None:
        if self.status is Status.RUNNING:
            self.reason = reason
            self.status = Status.FAILURE
            self.request = None
            self.terminate(Status.FAILURE)
