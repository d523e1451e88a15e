"""One rule for a stale camera (``memory.staleness``), and its three users ask it:
the camera reader, the Brain's recorder and the navigate behaviour."""

import math

import numpy as np

from behaviors.base import ActionSet, Status
from behaviors.navigate import NavigateToGoal
from memory import names
from memory.clock import ManualClock, VirtualClock
from memory.staleness import Staleness
from memory.store import Memory
from sensors.camera import CameraError
from sensors.integrator import CameraReader


def frame(memory, clock):
    memory.put(names.CAMERA_FRAME, np.zeros((4, 4, 3), np.uint8), clock.now())


def test_silence_counts_from_the_latest_reading_or_a_later_start():
    clock = ManualClock(10.0)
    memory = Memory(clock)
    staleness = Staleness.of_camera(memory, clock, after_s=2.0)
    assert staleness.silent_s() == math.inf and staleness.is_stale()  # never heard
    assert staleness.silent_s(since_s=9.0) == 1.0 and not staleness.is_stale(since_s=9.0)
    frame(memory, clock)
    clock.advance(2.5)
    assert staleness.silent_s() == 2.5 and staleness.is_stale()
    assert staleness.silent_s(since_s=11.0) == 1.5 and not staleness.is_stale(since_s=11.0)


class Blind:
    at_goal = False

    def observe(self, image, odom_pose=None):
        raise AssertionError("no picture to observe")


def test_navigation_gives_up_by_the_staleness_it_is_handed():
    clock = ManualClock(10.0)
    memory = Memory(clock)
    navigate = NavigateToGoal(memory, clock, Blind(), ActionSet.thesis(), max_actions=5, max_time_s=100.0,
                              timeout_s=10.0, camera_staleness=Staleness.of_camera(memory, clock, after_s=1.0))
    assert navigate.tick() is Status.RUNNING  # counted from the start: not yet
    clock.advance(1.5)
    assert navigate.tick() is Status.FAILURE and "no pictures" in navigate.reason


class UnpluggedCamera:
    """Fails every read; asks the reader to stop after ``reads`` of them."""

    def __init__(self, reads: int) -> None:
        self.reads = reads
        self.reader = None

    def read(self):
        self.reads -= 1
        if self.reads <= 0:
            self.reader._stop.set()
        raise CameraError("unplugged")

    def close(self):
        pass


def test_the_camera_reader_reports_stale_by_the_same_rule():
    clock = VirtualClock()
    memory = Memory(clock)
    with clock.participant():
        frame(memory, clock)
        heard_s = clock.now()
        camera = UnpluggedCamera(reads=8)
        camera.reader = CameraReader(camera, memory, clock, fps=5.0, retry_s=1.0,
                                     staleness=Staleness.of_camera(memory, clock, after_s=3.5))
        stale_at = []
        memory.subscribe(names.CAMERA_STATUS, lambda entry: stale_at.append(entry.timestamp - heard_s))
        camera.reader._run()  # on this thread: one read a second of virtual time
    assert stale_at[0] == 4.0  # the first failed read more than 3.5 s after the last picture
