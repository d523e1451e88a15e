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

from memory.outcome import Outcome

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

    @property
    def is_safety(self) -> bool:
        """A safety wish (the enforced obstacle back-off): it out-ranks every task and
        teleop wish, and the action it pre-empts ends as ``obstacle``."""
        return self.priority >= PRIORITY_AVOID


@dataclass(frozen=True)
class ActionResult:
    request: MotionRequest
    outcome: Outcome
    distance_mm: float  # achieved, by odometry
    rotation_deg: float
    started_s: float
    ended_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "outcome", Outcome(self.outcome))  # one vocabulary; refuses a stray word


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
    """Base: subclasses implement ``update`` (and optionally ``setup``,
    ``initialise``, ``terminate``, ``shutdown``, ``on_result``); ``request`` holds
    the current motion wish.

    The lifecycle is py_trees': ``setup()`` once when the Brain takes the behaviour
    on (acquire what it needs), ``initialise()`` when a tick finds it not running,
    ``update()`` every tick (never blocks), ``terminate(new_status)`` when it stops
    running, called *before* ``status`` changes (so it sees what it was, and what it
    becomes), and ``shutdown()`` once when the Brain lets it go (release). A
    behaviour pre-empted (its mode replaced) ends ``INVALID``; only one that failed
    at its task ends ``FAILURE``."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.status = Status.INVALID
        self.request: MotionRequest | None = None
        self.reason = ""  # why it finished, for status reports

    def setup(self) -> None:
        pass

    def initialise(self) -> None:
        pass

    def update(self) -> Status:
        raise NotImplementedError

    def terminate(self, new_status: Status) -> None:
        pass

    def shutdown(self) -> None:
        pass

    def on_result(self, result: ActionResult) -> None:
        pass

    def tick(self) -> Status:
        if self.status is not Status.RUNNING:
            self.initialise()
        new_status = self.update()
        if new_status is not Status.RUNNING:
            self.request = None
            self.terminate(new_status)
        self.status = new_status
        return new_status

    def stop(self, new_status: Status = Status.INVALID, reason: str = "") -> None:
        """End a running behaviour from outside: ``INVALID`` when pre-empted (the
        default), ``FAILURE`` when it cannot go on (the camera went quiet)."""
        if self.status is Status.RUNNING:
            self.reason = reason or self.reason
            self.request = None
            self.terminate(new_status)
            self.status = new_status
