"""Testing behaviour: navigate to a goal picture (thesis 4.3.2).

Each step: wait for the picture before the action (``behaviors.picture``: the
robot stands still and the picture is newer than the last action's end plus the
settle time, the recorder's rule), localize, stop if the goal's state is reached,
otherwise ask the navigator (planner + epsilon-greedy) for the next action. The
outcome of every action, and how far it drove by odometry, goes back to the
navigator so the model keeps learning. Gives up after a number of actions or
seconds, saying which. Once ``escape_after`` outcomes in a row ended blocked, the
next action is the explorer's escape from a wedge instead of the navigator's
choice (``behaviors.escape``), reported to the navigator as done.

The thesis's random-search baseline is a navigator whose planner draws actions
uniformly at random, with the same localization and goal test.
"""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import replace
from typing import Callable, Protocol

import numpy as np

from behaviors.base import ActionResult, ActionSet, Behaviour, Status
from behaviors.escape import BodyShape, Escape
from behaviors.picture import picture_before_action
from memory import names
from memory.clock import Clock
from memory.staleness import Staleness
from memory.store import Memory


class ActionSource(Protocol):
    def observe(self, image: np.ndarray, odom_pose=None): ...

    @property
    def at_goal(self) -> bool: ...

    def next_action(self): ...

    def report(self, action: str, outcome: str, distance_mm: float | None = None) -> None: ...


class NavigateToGoal(Behaviour):
    def __init__(self, memory: Memory, clock: Clock, navigator: ActionSource | None, actions: ActionSet,
                 max_actions: int, max_time_s: float, timeout_s: float,
                 camera_staleness: Staleness | None = None, settle_s: float = 0.0,
                 prepare: Callable[[], ActionSource] | None = None,
                 background: Callable[[Callable[[], ActionSource]], Future] | None = None,
                 escape_after: int = 0, shape: BodyShape | None = None,
                 rng: np.random.Generator | None = None) -> None:
        """``settle_s`` [s]: the picture localized on is taken this long after the
        last action ended at the earliest (``behaviors.picture``, the recorder's rule).
        ``camera_staleness``: when no picture for too long ends the run (the
        session's one rule; by default the camera's 3 s, counted from the start).
        Without a ``navigator``, ``setup()`` hands ``prepare`` (loading a model,
        planning the goal: slow) to ``background`` and ``update()`` waits for it, so
        the cycle never blocks; the run's clock starts when the navigator is ready.
        ``escape_after``, ``shape`` and ``rng``: the wedge's escapes (0: none), the body
        their sweeps are tested with against the sonar, and their draws."""
        super().__init__("navigate")
        self.memory = memory
        self.clock = clock
        self.navigator = navigator
        self._prepare = prepare
        self._background = background
        self._pending: Future | None = None
        self.actions = actions
        self.max_actions = max_actions
        self.max_time_s = max_time_s
        self.timeout_s = timeout_s
        self.camera_staleness = camera_staleness or Staleness.of_camera(memory, clock)
        self.settle_s = settle_s
        self.escape = Escape(escape_after)
        self.shape = shape
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.actions_taken = 0
        self.started_s = 0.0
        self.last_localization = None

    def setup(self) -> None:
        if self.navigator is None and self._pending is None and self._prepare is not None:
            self._pending = self._background(self._prepare)

    def shutdown(self) -> None:
        if self._pending is not None:
            self._pending.cancel()
            self._pending = None

    def initialise(self) -> None:
        self.started_s = self.clock.now()
        self.actions_taken = 0
        self.reason = ""

    def _navigator_ready(self) -> bool:
        """False while the navigator is being prepared; raises what preparing raised."""
        if self.navigator is not None:
            return True
        if self._pending is None:
            raise RuntimeError("no navigator: neither given nor being prepared")
        if not self._pending.done():
            self.reason = "preparing: loading the model and planning the goal"
            return False
        pending, self._pending = self._pending, None
        self.navigator = pending.result()
        self.initialise()
        return True

    @property
    def elapsed_s(self) -> float:
        return self.clock.now() - self.started_s

    def _fresh_frame(self):
        return picture_before_action(self.memory, self.settle_s)

    def update(self) -> Status:
        if self.request is not None:
            return Status.RUNNING
        try:
            if not self._navigator_ready():
                return Status.RUNNING
        except Exception as exc:  # the model or the goal would not load: this run fails, the brain goes on
            self.reason = f"cannot navigate: {exc}"
            return Status.FAILURE
        if self.actions_taken >= self.max_actions:
            self.reason = f"gave up: {self.actions_taken} actions without reaching the goal"
            return Status.FAILURE
        if self.elapsed_s > self.max_time_s:
            self.reason = f"gave up: {self.elapsed_s:.0f} s without reaching the goal"
            return Status.FAILURE
        if self.camera_staleness.is_stale(since_s=self.started_s):
            self.reason = "stopped: the camera delivers no pictures"
            return Status.FAILURE
        frame = self._fresh_frame()
        if frame is None:
            return Status.RUNNING
        pose = self.memory.latest(names.ROBOT_POSE)
        self.last_localization = self.navigator.observe(frame.value, pose.value if pose else None)
        self.memory.put(names.LOCALIZATION, self.last_localization)
        if self.navigator.at_goal:
            self.reason = f"reached the goal after {self.actions_taken} actions in {self.elapsed_s:.0f} s"
            return Status.SUCCESS
        if self.escape.wedged:
            sonar = self.memory.latest(names.ROBOT_SONAR)
            name = self.escape.choose(self.actions.steps, None if sonar is None else sonar.value, self.shape, self.rng)
            self.request = self.actions.request(name, self.name, timeout_s=self.timeout_s)
            return Status.RUNNING
        choice = self.navigator.next_action()
        name = getattr(choice, "name", choice)
        self.request = self.actions.request(name, self.name, timeout_s=self.timeout_s)
        if getattr(choice, "rotation_deg", None) is not None:  # a turn squared to the lattice: still the same action
            self.request = replace(self.request, rotation_deg=float(choice.rotation_deg))
        if getattr(choice, "distance_mm", None) is not None:  # the last drive, shortened to end on the goal
            self.request = replace(self.request, distance_mm=float(choice.distance_mm))
        return Status.RUNNING

    def on_result(self, result: ActionResult) -> None:
        self.escape.saw(result)
        if self.request is not None and result.request.request_id == self.request.request_id:
            self.request = None
            self.actions_taken += 1
            self.navigator.report(result.request.action, result.outcome, result.distance_mm)
        elif result.request.is_safety and self.status is Status.RUNNING and self.actions_taken:
            # The enforced back-off moved the robot too: the belief must follow it.
            self.navigator.report(result.request.action, result.outcome, result.distance_mm)
