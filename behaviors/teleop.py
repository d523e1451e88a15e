"""Manual driving: the keyboard console's commands become motion wishes.

Commands arrive from another thread (the console or the control socket) through
``command()``; ``update()`` turns the oldest into a request. "stop" drops what is
queued and stops the robot.
"""

from __future__ import annotations

import collections
import threading

from behaviors.base import PRIORITY_TELEOP, ActionResult, ActionSet, Behaviour, MotionRequest, Status


class Teleop(Behaviour):
    def __init__(self, actions: ActionSet, timeout_s: float) -> None:
        super().__init__("teleop")
        self.actions = actions
        self.timeout_s = timeout_s
        self._queue: collections.deque[str] = collections.deque(maxlen=4)
        self._lock = threading.Lock()
        self.last_result: ActionResult | None = None
        self.finished = False

    def command(self, name: str) -> None:
        if name != "stop" and name != "quit" and name not in self.actions.steps:
            raise ValueError(f"unknown teleop command {name!r}; expected one of {', '.join(self.actions.names)}, stop, quit")
        with self._lock:
            if name == "stop":
                self._queue.clear()
            self._queue.append(name)

    def update(self) -> Status:
        if self.finished:
            return Status.SUCCESS
        if self.request is not None and not self.request.is_stop:
            with self._lock:
                if self._queue and self._queue[0] == "stop":
                    self._queue.popleft()
                    self.request = MotionRequest("stop", 0.0, 0.0, PRIORITY_TELEOP + 1, self.name)
            return Status.RUNNING
        if self.request is None:
            with self._lock:
                name = self._queue.popleft() if self._queue else None
            if name == "quit":
                self.finished = True
                self.reason = "quit from the console"
                return Status.SUCCESS
            if name == "stop":
                self.request = MotionRequest("stop", 0.0, 0.0, PRIORITY_TELEOP + 1, self.name)
            elif name is not None:
                self.request = self.actions.request(name, self.name, PRIORITY_TELEOP, self.timeout_s)
        return Status.RUNNING

    def on_result(self, result: ActionResult) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self.request = None
        if result.request.source == self.name or result.request.is_safety:
            self.last_result = result
