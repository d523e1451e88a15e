"""The daemon and the standalone commands drive by one path on the session
(``RobotSession.navigate``, ``teleop_key``); the daemon's slow work (loading a model,
planning its goal) runs off the loop thread; its watchdog pings on its own clock."""

from __future__ import annotations

import os
import time
from concurrent.futures import Future

import cv2
import numpy as np
from click.testing import CliRunner

from behaviors.base import ActionSet, Status
from behaviors.navigate import NavigateToGoal
from brain.config import BrainConfig
from brain.daemon import BrainDaemon
from brain.systemd import SystemdNotifier
from memory import names
from memory.clock import ManualClock
from memory.store import Memory
from tests.test_process_cli import MOVES, small_model
from tests.test_systemd import notify_socket, received

__all__ = ["small_model", "notify_socket"]  # fixtures shared with their own test modules


class Started:
    def __init__(self):
        self.behaviour = type("Done", (), {"status": Status.SUCCESS, "reason": "reached", "actions_taken": 1})()
        self.model_folder = "model"
        self.notice = None


class RecordingSession:
    """Stands in for RobotSession: notes how each command reached it."""

    calls: list = []

    def __init__(self, config=None, clock=None, **_options):
        self.config = config or BrainConfig()
        self.clock = clock or ManualClock()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def navigate(self, goal, model=None, planner=None, in_background=False):
        self.calls.append(("navigate", str(goal), model, planner, in_background))
        return Started()

    def teleop_key(self, key, dataset=None):
        self.calls.append(("teleop_key", key))
        return {"key": key}

    def run_mode(self, on_cycle=None, max_cycles=None):
        return []


def test_the_daemon_and_the_standalone_command_navigate_by_the_same_session_method(monkeypatch, tmp_path):
    import brain.session
    from brain.commands.service import navigate

    RecordingSession.calls = []
    daemon = BrainDaemon(BrainConfig(), session=RecordingSession())
    reply = daemon._execute({"command": "navigate", "goal": "goal.png", "planner": "random"})
    assert reply == {"mode": "testing", "goal": "goal.png", "model": "model"}
    monkeypatch.setattr(brain.session, "RobotSession", RecordingSession)
    goal = tmp_path / "goal.png"
    goal.write_bytes(b"")
    result = CliRunner().invoke(navigate, ["--standalone", "--goal", str(goal), "--planner", "random"])
    assert result.exit_code == 0, result.output
    assert RecordingSession.calls == [("navigate", "goal.png", None, "random", True),  # the daemon: off the loop
                                      ("navigate", str(goal), None, "random", False)]


def test_the_daemon_and_the_standalone_console_send_teleop_keys_the_same_way():
    from brain.commands.service import StandaloneTeleopLink

    RecordingSession.calls = []
    session = RecordingSession()
    assert BrainDaemon(BrainConfig(), session=session)._execute({"command": "teleop", "key": "left"}) == {"key": "left"}
    assert StandaloneTeleopLink(session).send("record") == {"ok": True, "result": {"key": "record"}}
    assert RecordingSession.calls == [("teleop_key", "left"), ("teleop_key", "record")]


class Ahead:
    at_goal = False

    def observe(self, image, odom_pose=None):
        return "here"

    def next_action(self):
        return "move"

    def report(self, action, outcome, distance_mm=None):
        pass


def waiting_navigation(clock, memory):
    prepared = []
    pending = Future()

    def background(work):
        prepared.append(work)
        return pending

    behaviour = NavigateToGoal(memory, clock, None, ActionSet.thesis(), max_actions=5, max_time_s=10.0,
                               timeout_s=10.0, prepare=Ahead, background=background)
    return behaviour, pending, prepared


def test_a_navigator_prepared_in_the_background_never_blocks_the_tick():
    clock = ManualClock()
    memory = Memory(clock)
    behaviour, pending, prepared = waiting_navigation(clock, memory)
    behaviour.setup()
    assert prepared == [Ahead]  # handed to the worker, not run here
    for _ in range(3):
        clock.advance(5.0)  # preparing longer than max_time_s does not count against the run
        memory.put(names.CAMERA_FRAME, np.zeros((4, 4, 3), np.uint8))
        assert behaviour.tick() is Status.RUNNING and behaviour.request is None
        assert behaviour.reason.startswith("preparing")
    pending.set_result(prepared[0]())
    assert behaviour.tick() is Status.RUNNING and behaviour.request.action == "move"


def test_a_navigator_that_fails_to_prepare_fails_the_run_in_one_line():
    clock = ManualClock()
    memory = Memory(clock)
    behaviour, pending, _prepared = waiting_navigation(clock, memory)
    behaviour.setup()
    pending.set_exception(FileNotFoundError("model/posemap.json: no such file"))
    assert behaviour.tick() is Status.FAILURE
    assert behaviour.reason == "cannot navigate: model/posemap.json: no such file"


def test_shutdown_cancels_a_preparation_not_yet_begun():
    clock = ManualClock()
    behaviour, pending, _prepared = waiting_navigation(clock, Memory(clock))
    behaviour.setup()
    behaviour.shutdown()
    assert pending.cancelled()


def test_the_daemon_pings_the_watchdog_on_its_clock(notify_socket):
    path, sock = notify_socket
    clock = ManualClock()
    notifier = SystemdNotifier({"NOTIFY_SOCKET": os.fspath(path), "WATCHDOG_USEC": "2000000"})
    daemon = BrainDaemon(BrainConfig(), session=RecordingSession(), notifier=notifier, clock=clock)
    pings = []
    for advance_s in (0.0, 0.5, 0.4, 0.2, 0.9, 0.1):
        clock.advance(advance_s)
        daemon.control_commands()
        pings.append(daemon.watchdog.pings)
    assert pings == [1, 1, 1, 2, 2, 3]  # every second of the daemon's clock (half of WATCHDOG_USEC)
    assert [received(sock) for _ in range(3)] == ["WATCHDOG=1"] * 3


def test_the_daemon_navigates_on_a_model_its_worker_loaded(small_model, tmp_path):
    from brain.session import RobotSession

    config = BrainConfig()  # the built-in simulator
    with RobotSession(config) as session:
        session.actions = ActionSet({name: (100.0, 0.0) for name in MOVES})  # the small model's compass walk
        goal = tmp_path / "goal.png"
        cv2.imwrite(str(goal), session.take_picture())
        daemon = BrainDaemon(config, session=session)
        reply = daemon._execute({"command": "navigate", "goal": str(goal), "model": str(small_model)})
        assert reply["mode"] == "testing" and "scaled down" in reply["notice"]
        behaviour = session.brain.mode_behaviours[0]
        deadline = time.monotonic() + 60.0
        session.brain.run(until=lambda: behaviour.actions_taken or behaviour.status in (Status.SUCCESS, Status.FAILURE)
                          or time.monotonic() > deadline)
    assert behaviour.navigator is not None, behaviour.reason
    assert behaviour.actions_taken == 1 or behaviour.status is Status.SUCCESS, behaviour.reason
