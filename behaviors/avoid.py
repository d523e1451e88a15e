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
with a rear ring), and to the way the robot came since a back-off stalled (the
front ring alone hears nothing behind: a stalled back-off is what tells).
Backing a rear corner further into a wall only stalls again, and a robot that
stopped in a pocket between something behind it and the wall ahead would
otherwise back into the pocket after every step out of it.

"The way it came" is measured from the odometry pose of each back-off that
stalled since the last free motion, along the present heading, and counts only
while the robot faces within ``_SAME_WALL_DEG`` of how it faced then (short of a
right angle, backing off still has a part towards that wall). It used to be all
or nothing: no back-off at all until something ended freely. A turn of 80 deg
that stalled and a 300 mm move into a dead end (the office's storage room: a
shelf beside, the wall ahead) then left the back-off out for good, every move
refused by the sonar and every turn stalling on the walls, for 2,700 actions;
backing the 300 mm it came gets it out. After ``_RETRY_AFTER`` back-offs left
out in a row a whole one is tried again: what stalled it may have moved.
"""

from __future__ import annotations

import math

from behaviors.base import PRIORITY_AVOID, ActionResult, Behaviour, MotionRequest, Status
from behaviors.escape import BodyShape, echo_points, sweep_is_clear
from memory import names
from memory.outcome import Outcome
from memory.store import Memory

_SAME_WALL_DEG = 80.0  # [deg] turned no more than this from a stalled back-off: backing off still meets that wall
_STALL_MARGIN_MM = 50.0  # [mm] a back-off stops this short of where one stalled
_RETRY_AFTER = 3  # back-offs left out in a row before a whole one is tried again: what stalled it may have moved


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
        self._stalled_at: list[tuple[float, float, float]] = []  # odometry where back-offs stalled, since a free motion
        self._skipped_here = 0  # back-offs left out in a row since the last one ran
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
                self._stalled_at.clear()  # moved freely: the way back is open again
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
        longest_mm = min(self.backoff_mm, self._room_behind_mm())
        sonar = self.memory.latest(names.ROBOT_SONAR)
        points = echo_points(sonar.value, self.shape) if sonar is not None else None
        for quarters in (4, 3, 2, 1):
            distance_mm = self.backoff_mm * quarters / 4.0
            if distance_mm <= longest_mm and (points is None or sweep_is_clear(points, self.shape, distance_mm=-distance_mm)):
                if quarters < 4:
                    self.shortened += 1
                return distance_mm
        self.shortened += 1
        self._skipped_here += 1
        return 0.0

    def _odometry(self) -> tuple[float, float, float] | None:
        entry = self.memory.latest(names.ROBOT_POSE)
        return None if entry is None else tuple(float(v) for v in entry.value)

    def _room_behind_mm(self) -> float:
        """How far [mm] the robot may back along the way it came before it is back
        where a back-off stalled, facing within ``_SAME_WALL_DEG`` as it did then
        (the wall behind is still behind); unbounded when it faces none of them."""
        if not self._stalled_at or self._skipped_here >= _RETRY_AFTER:
            return math.inf
        here = self._odometry()
        if here is None:
            return 0.0
        room_mm = math.inf
        for x, y, theta in self._stalled_at:
            if abs((here[2] - theta + 180.0) % 360.0 - 180.0) <= _SAME_WALL_DEG:
                heading = math.radians(here[2])
                ahead_mm = (here[0] - x) * math.cos(heading) + (here[1] - y) * math.sin(heading)
                room_mm = min(room_mm, ahead_mm - _STALL_MARGIN_MM)
        return room_mm

    def on_result(self, result: ActionResult) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self._handled_result_id = result.request.request_id
            if result.outcome is Outcome.STALLED:
                self._stalled_at.append(self._odometry() or (0.0, 0.0, 0.0))
            elif -result.request.distance_mm >= self.backoff_mm:
                self._stalled_at.clear()  # the whole back-off was free: nothing near behind
            self._skipped_here = 0
            self.request = None
            self.state = "watching"
