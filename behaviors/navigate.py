"""Testing behaviour: navigate to a goal picture (thesis 4.3.2).

Each step: wait until the robot has stopped and a picture newer than the last
action exists, localize, stop if the goal's state is reached, otherwise ask the
navigator (planner + epsilon-greedy) for the next action. The outcome of every
action goes back to the navigator so the model keeps learning. Gives up after a
number of actions or seconds, saying which.

``RandomSearch`` is the thesis's baseline: the same localization and goal test,
but actions drawn uniformly at random.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from behaviors.base import ActionResult, ActionSet, Behaviour, Status
from memory import names
from memory.clock import Clock
from memory.store import Memory


class ActionSource(Protocol):
    def observe(self, image: np.ndarray, odom_pose=None): ...

    @property
    def at_goal(self) -> bool: ...

    def next_action(self): ...

    def report(self, action: str, outcome: str) -> None: ...


class RandomSearch:
    """Wraps a navigator: its localization and goal test, random actions."""

    def __init__(self, navigator, action_names: list[str], seed: int) -> None:
        self.navigator = navigator
        self.action_names = list(action_names)
        self.rng = np.random.default_rng(seed)

    def observe(self, image, odom_pose=None):
        return self.navigator.observe(image, odom_pose)

    @property
    def at_goal(self) -> bool:
        return self.navigator.at_goal

    def next_action(self):
        return str(self.rng.choice(self.action_names))

    def report(self, action: str, outcome: str) -> None:
        pass


class NavigateToGoal(Behaviour):
    def __init__(self, memory: Memory, clock: Clock, navigator: ActionSource, actions: ActionSet,
                 max_actions: int, max_time_s: float, timeout_s: float, camera_stale_s: float = 3.0) -> None:
        super().__init__("navigate")
        self.memory = memory
        self.clock = clock
        self.navigator = navigator
        self.actions = actions
        self.max_actions = max_actions
        self.max_time_s = max_time_s
        self.timeout_s = timeout_s
        self.camera_stale_s = camera_stale_s
        self.actions_taken = 0
        self.started_s = 0.0
        self.last_localization = None

    def initialise(self) -> None:
        self.started_s = self.clock.now()
        self.actions_taken = 0
        self.reason = ""

    @property
    def elapsed_s(self) -> float:
        return self.clock.now() - self.started_s

    def _fresh_frame(self):
        if self.memory.latest(names.BODY_MOTION) is not None and self.memory.latest(names.BODY_MOTION).value is not None:
            return None
        frame = self.memory.latest(names.CAMERA_FRAME)
        last = self.memory.latest(names.BODY_RESULT)
        if frame is None or (last is not None and frame.timestamp <= last.value.ended_s):
            return None
        return frame

    def update(self) -> Status:
        if self.request is not None:
            return Status.RUNNING
        if self.actions_taken >= self.max_actions:
            self.reason = f"gave up: {self.actions_taken} actions without reaching the goal"
            return Status.FAILURE
        if self.elapsed_s > self.max_time_s:
            self.reason = f"gave up: {self.elapsed_s:.0f} s without reaching the goal"
            return Status.FAILURE
        age = self.memory.age(names.CAMERA_FRAME)
        if age is None and self.elapsed_s > self.camera_stale_s or age is not None and age > self.camera_stale_s:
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
        choice = self.navigator.next_action()
        name = getattr(choice, "name", choice)
        self.request = self.actions.request(name, self.name, timeout_s=self.timeout_s)
        return Status.RUNNING

    def on_result(self, result: ActionResult) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self.request = None
            self.actions_taken += 1
            self.navigator.report(result.request.action, result.outcome)
