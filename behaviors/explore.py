"""Automatic training: random actions (thesis 4.3.1, "Data Gathering").

The robot picks move / turn left / turn right at random, never a left straight after
a right or the other way round (that would only undo the last action). The picture
before each action and the X-second and obstacle rules are the Brain's and the avoid
behaviour's job; this behaviour only chooses.
"""

from __future__ import annotations

import numpy as np

from behaviors.base import ActionResult, ActionSet, Behaviour, Status

OPPOSITE_TURNS = {"left": "right", "right": "left"}


def allowed_actions(names: list[str], last_action: str | None) -> list[str]:
    forbidden = OPPOSITE_TURNS.get(last_action or "")
    return [name for name in names if name != forbidden]


class Explore(Behaviour):
    def __init__(self, actions: ActionSet, steps: int, seed: int, timeout_s: float) -> None:
        super().__init__("explore")
        self.actions = actions
        self.steps = steps
        self.timeout_s = timeout_s
        self.rng = np.random.default_rng(seed)
        self.done_steps = 0
        self.last_action: str | None = None

    def update(self) -> Status:
        if self.done_steps >= self.steps:
            self.reason = f"{self.done_steps} actions recorded"
            return Status.SUCCESS
        if self.request is None:
            name = str(self.rng.choice(allowed_actions(self.actions.names, self.last_action)))
            self.request = self.actions.request(name, self.name, timeout_s=self.timeout_s)
        return Status.RUNNING

    def on_result(self, result: ActionResult) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self.request = None
            self.done_steps += 1
            self.last_action = result.request.action
