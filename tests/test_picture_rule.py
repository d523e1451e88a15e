"""One rule for the picture before an action (``behaviors.picture``), and both of
its users keep it: the training recorder and the navigate behaviour."""

import numpy as np

from behaviors.base import ActionResult, ActionSet, MotionRequest
from behaviors.navigate import NavigateToGoal
from behaviors.picture import picture_before_action
from memory import names
from memory.clock import ManualClock
from memory.store import Memory

SETTLE_S = 0.25


def frame(memory, clock, value):
    memory.put(names.CAMERA_FRAME, np.full((4, 4, 3), value, np.uint8), clock.now())


def ended_at(memory, t_s):
    request = MotionRequest("move", 500.0)
    memory.put(names.BODY_RESULT, ActionResult(request, "done", 500.0, 0.0, t_s - 2.0, t_s))
    memory.put(names.BODY_MOTION, None)


def test_a_picture_counts_only_after_the_action_ended_and_the_robot_settled():
    clock = ManualClock(10.0)
    memory = Memory(clock)
    frame(memory, clock, 1)
    assert picture_before_action(memory, SETTLE_S).value[0, 0, 0] == 1  # no action yet
    memory.put(names.BODY_MOTION, MotionRequest("move", 500.0))
    assert picture_before_action(memory, SETTLE_S) is None  # moving
    clock.advance(2.0)
    ended_at(memory, clock.now())
    clock.advance(0.1)
    frame(memory, clock, 2)  # newer than the end, but the robot still settles
    assert picture_before_action(memory, SETTLE_S) is None
    assert picture_before_action(memory, 0.0).value[0, 0, 0] == 2
    clock.advance(0.2)
    frame(memory, clock, 3)
    assert picture_before_action(memory, SETTLE_S).value[0, 0, 0] == 3
    assert picture_before_action(memory, SETTLE_S, after_s=clock.now()) is None  # the recorder's own end time


def test_navigation_localizes_only_on_a_settled_picture():
    clock = ManualClock(10.0)
    memory = Memory(clock)
    seen = []

    class Recorder:
        at_goal = False

        def observe(self, image, odom_pose=None):
            seen.append(int(image[0, 0, 0]))

        def next_action(self):
            return "move"

        def report(self, action, outcome, distance_mm=None):
            pass

    navigate = NavigateToGoal(memory, clock, Recorder(), ActionSet.thesis(), max_actions=5, max_time_s=100.0,
                              timeout_s=10.0, settle_s=SETTLE_S)
    ended_at(memory, clock.now())
    clock.advance(0.1)
    frame(memory, clock, 7)
    navigate.tick()
    assert seen == [] and navigate.request is None  # taken while settling: waits
    clock.advance(0.3)
    frame(memory, clock, 8)
    navigate.tick()
    assert seen == [8] and navigate.request.action == "move"


def test_the_recorder_keeps_the_same_rule(tmp_path):
    from behaviors.explore import Explore
    from memory.clock import VirtualClock
    from memory.dataset import DatasetWriter, read_dataset
    from tests.test_brain_loop import STOP_CAMERAS, camera_frames, make_brain

    clock = VirtualClock()
    memory = Memory(clock)
    STOP_CAMERAS.clear()
    try:
        with clock.participant():
            clock.start_thread(camera_frames(clock, memory, period_s=0.1), "camera")
            brain, _, _ = make_brain(clock, memory)
            brain.settle_s = SETTLE_S
            explore = Explore(ActionSet.thesis(), steps=6, seed=1, timeout_s=10.0)
            with DatasetWriter(tmp_path) as writer:
                brain.set_mode("training", [explore], recorder=writer)
                brain.run(until=brain.mode_finished, max_cycles=10_000)
    finally:
        STOP_CAMERAS.set()
    records = read_dataset(tmp_path).records
    assert len(records) == 6
    for record, previous in zip(records[1:], brain.results):
        assert record.timestamp_s > previous.ended_s + SETTLE_S


def test_navigation_turns_as_far_as_the_navigator_squares_the_turn():
    clock = ManualClock(10.0)
    memory = Memory(clock)

    class Squaring:
        at_goal = False

        def observe(self, image, odom_pose=None):
            pass

        def next_action(self):
            return type("Choice", (), {"name": "left", "rotation_deg": 81.5})()

        def report(self, action, outcome, distance_mm=None):
            pass

    navigate = NavigateToGoal(memory, clock, Squaring(), ActionSet.thesis(), max_actions=5, max_time_s=100.0,
                              timeout_s=10.0, settle_s=0.0)
    frame(memory, clock, 1)
    navigate.tick()
    assert navigate.request.action == "left" and navigate.request.rotation_deg == 81.5


def test_navigation_escapes_a_wedge_as_training_does_and_reports_the_escape():
    clock = ManualClock(10.0)
    memory = Memory(clock)

    class Straight:
        at_goal = False

        def __init__(self):
            self.asked, self.reported = 0, []

        def observe(self, image, odom_pose=None):
            pass

        def next_action(self):
            self.asked += 1
            return "move"

        def report(self, action, outcome, distance_mm=None):
            self.reported.append((action, str(outcome)))

    navigator = Straight()
    navigate = NavigateToGoal(memory, clock, navigator, ActionSet.thesis(), max_actions=10, max_time_s=100.0,
                              timeout_s=10.0, settle_s=0.0, escape_after=2, rng=np.random.default_rng(3))

    def act(outcome):
        request = navigate.request
        clock.advance(1.0)
        result = ActionResult(request, outcome, 0.0, 0.0, clock.now() - 1.0, clock.now())
        memory.put(names.BODY_RESULT, result)
        navigate.on_result(result)
        clock.advance(0.1)
        frame(memory, clock, navigate.actions_taken)
        navigate.tick()
        return navigate.request.action

    frame(memory, clock, 0)
    navigate.tick()
    assert navigate.request.action == "move"
    assert act("stalled") == "move"  # one blocked outcome: the plan's choice still
    escape = act("stalled")
    assert escape in ("left", "right") and navigator.asked == 2  # a turn after blocked drives, not the plan's move
    assert act("done") == "move" and navigator.asked == 3  # out of the wedge: the plan again
    assert navigator.reported == [("move", "stalled"), ("move", "stalled"), (escape, "done")]
