"""Obstacle avoidance: the enforced ``obstacle`` action (thesis 4.3.1).

When a front sonar hears something nearer than ``range_mm`` while the robot moves
forward, this behaviour asks, with the highest priority, to back off
``backoff_mm``: the resolver stops the forward move with an emergency brake (its
outcome becomes "obstacle") and runs the back-off, recorded as an action of its
own named "obstacle". A body with its own obstacle reflex may end the move first
(outcome "obstacle"), and a move may stall against something unseen (outcome
"stalled"): either way the same back-off follows.

Given the robot's ``shape`` (footprint and sonar ring), the back-off is never
driven into what is known to be behind: it is shortened to the longest of 4/4,
3/4, 2/4 or 1/4 of ``backoff_mm`` whose sweep the sonar finds clear (a robot
with a rear ring), and left out while the last back-off stalled and nothing has
moved freely since (the front ring alone hears nothing behind). Backing a rear
corner further into a wall only stalls again, and a robot that stopped in a
pocket between something behind it and the wall ahead would otherwise back into
the pocket after every step out of it.
"""

from __future__ import annotations

from behaviors.base import PRIORITY_AVOID, ActionResult, Behaviour, MotionRequest, Status
from behaviors.escape import BodyShape, echo_points, sweep_is_clear
from memory import names
from memory.outcome import Outcome
from memory.store import Memory


class AvoidObstacles(Behaviour):
    def __init__(self, memory: Memory, range_mm: float, backoff_mm: float, timeout_s: float,
                 front_sonars: tuple[int, ...], shape: BodyShape | None = None) -> None:
        super().__init__("avoid")
        self.memory = memory
        self.range_mm = range_mm
        self.backoff_mm = backoff_mm
        self.timeout_s = timeout_s
        self.front_sonars = tuple(front_sonars)
        self.shape = shape
        self.shortened = 0  # back-offs shortened or left out for what is behind
        self._rear_blocked = False  # the last back-off stalled and nothing has moved freely since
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
            if not result.value.outcome.blocked:
                self._rear_blocked = False  # moved freely: the way back is open again
            if result.value.outcome.blocked and result.value.request.source != self.name:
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
            distance_mm = self._backoff_mm() if trigger else 0.0
            if trigger and distance_mm > 0:
                self.state = f"backing off ({trigger})"
                self.request = MotionRequest("obstacle", -distance_mm, 0.0, PRIORITY_AVOID,
                                             self.name, self.timeout_s)
            elif trigger:
                self.state = f"not backing off ({trigger}): something behind"
            else:
                self.state = "watching"
        return Status.RUNNING

    def _backoff_mm(self) -> float:
        """How far [mm] the back-off may reverse: ``backoff_mm`` or less (see above)."""
        if self.shape is None:
            return self.backoff_mm
        if self._rear_blocked:
            self.shortened += 1
            return 0.0
        sonar = self.memory.latest(names.ROBOT_SONAR)
        if sonar is None:
            return self.backoff_mm
        points = echo_points(sonar.value, self.shape)
        for quarters in (4, 3, 2, 1):
            distance_mm = self.backoff_mm * quarters / 4.0
            if sweep_is_clear(points, self.shape, distance_mm=-distance_mm):
                if quarters < 4:
                    self.shortened += 1
                return distance_mm
        self.shortened += 1
        return 0.0

    def on_result(self, result: ActionResult) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self._handled_result_id = result.request.request_id
            self._rear_blocked = result.outcome is Outcome.STALLED
            self.request = None
            self.state = "watching"
