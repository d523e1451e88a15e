"""Obstacle avoidance: the enforced ``obstacle`` action (thesis 4.3.1).

When a front sonar hears something nearer than ``range_mm`` while the robot moves
forward, this behaviour asks, with the highest priority, to back off
``backoff_mm``: the resolver stops the forward move with an emergency brake (its
outcome becomes "obstacle") and runs the back-off, recorded as an action of its
own named "obstacle". A body with its own obstacle reflex may end the move first
(outcome "obstacle"), and a move may stall against something unseen (outcome
"stalled"): either way the same back-off follows.
"""

from __future__ import annotations

from behaviors.base import PRIORITY_AVOID, ActionResult, Behaviour, MotionRequest, Status
from memory import names
from memory.store import Memory

# Pioneer 2 front ring: sonars 0-7 from left (90 deg) to right (-90 deg); 2-5 look ahead.
FRONT_SONARS = (2, 3, 4, 5)


class AvoidObstacles(Behaviour):
    def __init__(self, memory: Memory, range_mm: float, backoff_mm: float, timeout_s: float,
                 front_sonars=FRONT_SONARS) -> None:
        super().__init__("avoid")
        self.memory = memory
        self.range_mm = range_mm
        self.backoff_mm = backoff_mm
        self.timeout_s = timeout_s
        self.front_sonars = tuple(front_sonars)
        self._handled_result_id = 0
        self.state = "watching"

    def nearest_front_mm(self) -> float | None:
        entry = self.memory.latest(names.ROBOT_SONAR)
        if entry is None:
            return None
        ranges = [entry.value[i] for i in self.front_sonars if i in entry.value]
        return min(ranges) if ranges else None

    def _needs_backoff(self) -> str | None:
        result = self.memory.latest(names.BODY_RESULT)
        if result is not None and result.value.request.request_id != self._handled_result_id:
            self._handled_result_id = result.value.request.request_id
            if result.value.outcome in ("stalled", "obstacle") and result.value.request.source != self.name:
                return result.value.outcome
        motion = self.memory.latest(names.BODY_MOTION)
        if motion is not None and motion.value is not None and motion.value.moves_forward:
            nearest = self.nearest_front_mm()
            if nearest is not None and nearest < self.range_mm:
                return f"sonar {nearest:.0f} mm"
        return None

    def update(self) -> Status:
        if self.request is None:
            trigger = self._needs_backoff()
            if trigger:
                self.state = f"backing off ({trigger})"
                self.request = MotionRequest("obstacle", -self.backoff_mm, 0.0, PRIORITY_AVOID,
                                             self.name, self.timeout_s)
            else:
                self.state = "watching"
        return Status.RUNNING

    def on_result(self, result: ActionResult) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self._handled_result_id = result.request.request_id
            self.request = None
            self.state = "watching"
