"""The Brain cycle with a scripted body (a test double of the Brain's own
``ActionBody`` interface) and scripted sensor readings in Memory; the same loop over
the fake Pioneer's bytes is covered by the end-to-end tests."""

import threading
from contextlib import contextmanager

import numpy as np
import pytest

from behaviors.avoid import AvoidObstacles
from behaviors.base import ActionSet, Status
from behaviors.explore import Explore, allowed_actions
from behaviors.navigate import NavigateToGoal
from behaviors.teleop import Teleop
from body.arcos.params import MODELS
from brain.loop import Brain
from memory import names
from memory.clock import VirtualClock
from memory.dataset import DatasetWriter, read_dataset
from memory.store import Memory

SPEED_MM_S = 250.0
TURN_DEG_S = 60.0


class ScriptedBody:
    """Executes an action in simulated time at constant speed; stop() ends it early."""

    def __init__(self, clock, memory):
        self.clock, self.memory = clock, memory
        self.action = None
        self.started = []
        self.x_mm = 0.0

    def start_action(self, distance_mm, rotation_deg, timeout_s):
        duration = abs(distance_mm) / SPEED_MM_S + abs(rotation_deg) / TURN_DEG_S
        self.action = [self.clock.now(), duration, distance_mm, rotation_deg, None]
        self.started.append((distance_mm, rotation_deg))

    def _fraction(self):
        start, duration, *_ = self.action
        return 1.0 if duration == 0 else min(1.0, (self.clock.now() - start) / duration)

    def poll_action(self):
        if self.action is None:
            return None
        start, duration, distance, rotation, stopped = self.action
        if stopped is None and self._fraction() < 1.0:
            self.memory.put(names.ROBOT_POSE, (self.x_mm + distance * self._fraction(), 0.0, 0.0))
            return None
        fraction = stopped if stopped is not None else 1.0
        self.x_mm += distance * fraction
        self.action = None
        return ("done" if stopped is None else "stopped", distance * fraction, rotation * fraction)

    def stop(self, emergency=False):
        if self.action is not None and self.action[4] is None:
            self.action[4] = self._fraction()


class ScriptedNavigator:
    """A navigator double: never at the goal, it asks for ``choices`` in turn (the last one
    again once they run out) and writes down every report."""

    at_goal = False

    def __init__(self, *choices):
        self.choices, self.reports = list(choices), []

    def observe(self, image, odom_pose=None):
        return None

    def next_action(self):
        return self.choices[min(len(self.reports), len(self.choices) - 1)]

    def report(self, action, outcome, distance_mm=None):
        self.reports.append((action, outcome, distance_mm))


STOP_CAMERAS = threading.Event()


@pytest.fixture(autouse=True)
def stop_cameras_after_each_test():
    STOP_CAMERAS.clear()
    yield
    STOP_CAMERAS.set()


def camera_frames(clock, memory, period_s=0.5):
    """A camera thread on the clock; it ends with the test."""
    def run():
        value = 0
        while not STOP_CAMERAS.is_set():
            memory.put(names.CAMERA_FRAME, np.full((8, 8, 3), value % 256, np.uint8))
            value += 1
            clock.sleep(period_s)
    return run


def make_brain(clock, memory, sonar_mm=5000.0):
    body = ScriptedBody(clock, memory)
    avoid = AvoidObstacles(memory, range_mm=250.0, backoff_mm=300.0, timeout_s=10.0,
                           front_sonars=MODELS["p2dx"].forward_sonars)
    memory.put(names.ROBOT_SONAR, {i: sonar_mm for i in range(8)})
    return Brain(clock, memory, body, safety=[avoid], period_s=0.1), body, avoid


def test_no_left_right_after_right_or_back():
    assert allowed_actions(["move", "left", "right"], "right") == ["move", "right"]
    assert allowed_actions(["move", "left", "right"], "left") == ["move", "left"]
    assert allowed_actions(["move", "left", "right"], "move") == ["move", "left", "right"]


def test_training_records_a_picture_before_every_action(tmp_path):
    clock = VirtualClock()
    memory = Memory(clock)
    with clock.participant():
        clock.start_thread(camera_frames(clock, memory), "camera")
        brain, body, _ = make_brain(clock, memory)
        explore = Explore(ActionSet.thesis(), steps=20, seed=3, timeout_s=10.0)
        with DatasetWriter(tmp_path) as writer:
            brain.set_mode("training", [explore], recorder=writer)
            brain.run(until=brain.mode_finished, max_cycles=10_000)
    records = read_dataset(tmp_path).records
    assert len(records) == 20 and explore.status is Status.SUCCESS
    actions = [r.action for r in records]
    assert all(not {a, b} == {"left", "right"} for a, b in zip(actions, actions[1:]))
    # each picture was taken after the previous action ended
    for previous, result in zip(brain.results, brain.results[1:]):
        assert result.started_s >= previous.ended_s


@contextmanager
def navigating(navigator, max_actions):
    """(memory, brain, body, the NavigateToGoal behaviour) in testing mode, a camera on the clock."""
    clock = VirtualClock()
    memory = Memory(clock)
    with clock.participant():
        clock.start_thread(camera_frames(clock, memory), "camera")
        brain, body, _ = make_brain(clock, memory)
        navigate = NavigateToGoal(memory, clock, navigator, ActionSet.thesis(), max_actions=max_actions,
                                  max_time_s=500.0, timeout_s=10.0)
        brain.set_mode("testing", [navigate])
        yield memory, brain, body, navigate


def test_obstacle_avoidance_overrides_navigation(tmp_path):
    navigator = ScriptedNavigator("move")
    with navigating(navigator, max_actions=3) as (memory, brain, body, _):
        # a wall appears 200 mm ahead a moment into the first move
        brain.run(max_cycles=5)
        memory.put(names.ROBOT_SONAR, {i: 200.0 for i in range(8)})
        brain.run(until=lambda: any(r.request.source == "avoid" for r in brain.results), max_cycles=1000)
    first, backoff = brain.results[0], brain.results[1]
    assert first.request.action == "move" and first.outcome == "obstacle"
    assert backoff.request.action == "obstacle" and backoff.distance_mm == -300.0
    assert navigator.reports[0] == ("move", "obstacle", first.distance_mm)  # how far it got: where it was stopped
    assert navigator.reports[1] == ("obstacle", "done", -300.0)


def test_navigation_drives_a_shortened_step_and_a_squared_turn_as_the_navigator_asks():
    class Choice:
        def __init__(self, name, rotation_deg=None, distance_mm=None):
            self.name, self.rotation_deg, self.distance_mm = name, rotation_deg, distance_mm

    navigator = ScriptedNavigator(Choice("left", rotation_deg=80.0), Choice("move", distance_mm=200.0), Choice("move"))
    with navigating(navigator, max_actions=3) as (_, brain, body, _):
        brain.run(until=brain.mode_finished, max_cycles=10_000)
    assert body.started == [(0.0, 80.0), (200.0, 0.0), (500.0, 0.0)]
    assert [(a, round(d)) for a, _, d in navigator.reports] == [("left", 0), ("move", 200), ("move", 500)]


def test_navigation_gives_up_after_max_actions():
    with navigating(ScriptedNavigator("left"), max_actions=4) as (_, brain, body, navigate):
        brain.run(until=brain.mode_finished, max_cycles=10_000)
    assert navigate.status is Status.FAILURE and "4 actions" in navigate.reason
    assert len(body.started) == 4


def test_teleop_stop_interrupts_a_move():
    clock = VirtualClock()
    memory = Memory(clock)
    with clock.participant():
        brain, body, _ = make_brain(clock, memory)
        teleop = Teleop(ActionSet.thesis(), timeout_s=10.0)
        brain.set_mode("teleop", [teleop])
        teleop.command("move")
        brain.run(max_cycles=5)
        assert memory.latest(names.BODY_MOTION).value is not None
        teleop.command("stop")
        brain.run(max_cycles=15)
    assert brain.results[0].request.action == "move" and brain.results[0].outcome == "preempted"
    assert 0 < brain.results[0].distance_mm < 500
    assert memory.latest(names.BODY_MOTION).value is None


def test_training_stops_when_the_camera_goes_quiet(tmp_path):
    clock = VirtualClock()
    memory = Memory(clock)
    with clock.participant():
        brain, body, _ = make_brain(clock, memory)
        memory.put(names.CAMERA_FRAME, np.zeros((8, 8, 3), np.uint8))  # one picture, then nothing
        explore = Explore(ActionSet.thesis(), steps=20, seed=3, timeout_s=10.0)
        with DatasetWriter(tmp_path) as writer:
            brain.set_mode("training", [explore], recorder=writer)
            brain.run(until=brain.mode_finished, max_cycles=2_000)
    assert explore.status is Status.FAILURE and "no picture from the camera" in explore.reason
    assert len(brain.results) == 1 and body.action is None  # the robot stands still
