"""A deterministic test double of the Brain's ``ActionBody`` that drives the
simulator's true body (``sim.motion.SimBody``: footprint, collisions, sonar,
actuation noise) directly, without the fake Pioneer's thread or ARCOS bytes: one
thread, one virtual clock, the same run for the same seed on one machine.

Odometry is the commanded motion integrated (as the fake Pioneer's firmware does);
the true pose drifts from it by the body's slip. Only the front ring of sonars
(0-7) is heard, as on the fake Pioneer. A step the footprint cannot take
stalls the action; a forward move whose front sonar hears something nearer than
``obstacle_mm`` ends as "obstacle" (the body controller's reflex).
"""

from __future__ import annotations

import math
from typing import Sequence

from behaviors.base import Behaviour, Status
from body.arcos.params import params_for
from memory import names

SPEED_MM_S = 400.0
TURN_DEG_S = 60.0
_STEP_MM = 10.0
_STEP_DEG = 2.0


class KinematicRobot:
    def __init__(self, body, memory, clock, obstacle_mm: float = 250.0) -> None:
        self.body, self.memory, self.clock = body, memory, clock
        self.params = params_for("Pioneer", "p2dx")
        self.sonar_poses = [tuple(p) for p in self.params.front_ring]  # as the fake Pioneer
        self.obstacle_mm = obstacle_mm
        self.odom = (0.0, 0.0, 0.0)
        self._stopped = False
        self._motion = None  # [distance_mm, rotation_deg, done_fraction, last_s, deadline_s]
        self.publish()

    def publish(self) -> None:
        self.memory.put(names.ROBOT_POSE, self.odom)
        ranges = self.body.sonar_ranges_mm(self.sonar_poses)
        self.memory.put(names.ROBOT_SONAR, dict(enumerate(ranges)))

    def start_action(self, distance_mm: float, rotation_deg: float, timeout_s: float) -> None:
        now = self.clock.now()
        self._motion = [distance_mm, rotation_deg, 0.0, now, now + timeout_s]

    def _step(self, distance_mm: float, rotation_deg: float) -> bool:
        if not self.body.advance(distance_mm, math.radians(rotation_deg)):
            return False
        x, y, theta = self.odom
        mid = math.radians(theta + rotation_deg / 2.0)
        self.odom = (x + distance_mm * math.cos(mid), y + distance_mm * math.sin(mid),
                     (theta + rotation_deg + 180.0) % 360.0 - 180.0)
        return True

    def _end(self, outcome: str):
        distance, rotation, fraction, _, _ = self._motion
        self._motion = None
        self.publish()
        return outcome, distance * fraction, rotation * fraction

    def poll_action(self):
        if self._motion is None:
            return None
        if self._stopped:
            self._stopped = False
            return self._end("stopped")
        distance, rotation, fraction, last_s, deadline_s = self._motion
        now = self.clock.now()
        duration = abs(distance) / SPEED_MM_S + abs(rotation) / TURN_DEG_S
        target = 1.0 if duration == 0 else min(1.0, fraction + (now - last_s) / duration)
        pieces = max(1, math.ceil(max(abs(distance) / _STEP_MM, abs(rotation) / _STEP_DEG) * (target - fraction)))
        share = (target - fraction) / pieces
        for _ in range(pieces):
            if not self._step(distance * share, rotation * share):
                return self._end("stalled")
            fraction += share
            self._motion[2] = fraction
            if distance > 0:
                ranges = self.body.sonar_ranges_mm([self.sonar_poses[i] for i in self.params.forward_sonars])
                if min(ranges) < self.obstacle_mm:
                    return self._end("obstacle")
        self._motion[3] = now
        self.publish()
        if fraction >= 1.0 - 1e-9:
            return self._end("done")
        if now >= deadline_s:
            return self._end("timeout")
        return None

    def stop(self, emergency: bool = False) -> None:
        self._stopped = self._motion is not None  # ends at the next poll, with what was achieved


class ScriptedActions(Behaviour):
    """A test behaviour that asks for the named actions one after the other (as
    the explorer would), to put the robot and the avoid behaviour into a state."""

    def __init__(self, action_names: Sequence[str], actions) -> None:
        super().__init__("explore")
        self.actions = actions
        self.left_to_do = list(action_names)

    def update(self) -> Status:
        if self.request is None:
            if not self.left_to_do:
                return Status.SUCCESS
            self.request = self.actions.request(self.left_to_do.pop(0), self.name)
        return Status.RUNNING

    def on_result(self, result) -> None:
        if self.request is not None and result.request.request_id == self.request.request_id:
            self.request = None


def train_kinematic(world_name: str = "default", start: str | Sequence[float] = "scenario1-start-a", steps: int = 300,
                    seed: int = 0, strategy: str = "random", escape_after: int = 2, prelude: Sequence[str] = (),
                    **explore_options):
    """A training run of ``steps`` explorer actions on the kinematic double: the
    Brain with the avoid behaviour and ``Explore``, after the ``prelude``'s
    scripted actions (``ScriptedActions``); returns (explore, brain, the true
    pose before every action)."""
    from behaviors.avoid import AvoidObstacles
    from behaviors.base import ActionSet
    from behaviors.escape import BodyShape
    from behaviors.explore import Explore
    from brain.loop import Brain
    from memory.clock import VirtualClock
    from memory.store import Memory
    from sim.motion import SimBody
    from sim.world import load_world

    clock = VirtualClock()
    memory = Memory(clock)
    world = load_world(world_name)
    with clock.participant():
        body = SimBody(world, start=start, seed=seed, clock=clock)
        robot = KinematicRobot(body, memory, clock)
        p = robot.params
        shape = BodyShape(p.robot_length_front_mm, p.robot_length_rear_mm, p.robot_width_mm, tuple(robot.sonar_poses))
        avoid = AvoidObstacles(memory, 250.0, 300.0, 10.0, front_sonars=p.forward_sonars,
                               shape=shape if escape_after else None)
        brain = Brain(clock, memory, robot, safety=[avoid], period_s=0.1)
        truth = []
        original = robot.start_action

        def start_action(distance_mm, rotation_deg, timeout_s):
            truth.append(body.true_pose)
            original(distance_mm, rotation_deg, timeout_s)

        robot.start_action = start_action
        if prelude:
            brain.set_mode("training", [ScriptedActions(prelude, ActionSet.thesis())])
            brain.run(until=brain.mode_finished, max_cycles=len(prelude) * 800)
        explore = Explore(ActionSet.thesis(), steps, seed, 10.0, memory=memory, strategy=strategy,
                          escape_after=escape_after, shape=shape, **explore_options)
        brain.set_mode("training", [explore])
        brain.run(until=brain.mode_finished, max_cycles=steps * 400)
    return explore, brain, truth
