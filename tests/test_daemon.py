"""The daemon end to end on the built-in simulator, in real time: it answers on its
control socket, trains when told, and on SIGTERM stops the fake robot's motors,
flushes what it recorded and exits 0."""

import os
import signal
import threading
import time

import pytest
import yaml

from body.arcos import commands
from body.fakerobot import fake_robot
from brain.config import load_config
from brain.control import ControlClient, DaemonNotRunning
from brain.daemon import BrainDaemon
from memory.dataset import read_dataset


def daemon_config(tmp_path, robot_name):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump({
        "robot": {"port": f"fakepioneer://{robot_name}"},
        "camera": {"fps": 5.0},
        "training": {"dataset": str(tmp_path / "dataset")},
        "daemon": {"socket": str(tmp_path / "run" / "brain.sock"),
                   "memory_log": str(tmp_path / "memory" / "memory.sqlite")},
    }))
    return load_config(path)


def wait_until(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.timeout(120)
def test_sigterm_stops_the_motors_and_exits_zero(tmp_path):
    config = daemon_config(tmp_path, "daemon-sigterm")
    seen = {}

    def operator():
        client = ControlClient(config.daemon.socket)

        def answering():
            try:
                client.request({"command": "status"})
                return True
            except DaemonNotRunning:
                return False

        assert wait_until(answering, 60)
        bad = client.request({"command": "train", "mode": "sideways"})
        seen["bad"] = bad
        seen["train"] = client.request({"command": "train", "mode": "auto", "steps": 50})
        robot = fake_robot("daemon-sigterm")
        seen["moved"] = wait_until(lambda: robot.moving, 30)
        seen["robot"] = robot
        seen["killed_at"] = robot.clock.now()
        os.kill(os.getpid(), signal.SIGTERM)

    thread = threading.Thread(target=operator)
    thread.start()
    exit_status = BrainDaemon(config).run()
    thread.join(10)
    assert exit_status == 0
    assert seen["bad"]["ok"] is False and seen["bad"]["code"] == "bad_request"
    assert seen["train"]["ok"] is True and seen["moved"]
    robot = seen["robot"]
    stops = [c for c in robot.commands_named(commands.STOP) if c.time_s >= seen["killed_at"]]
    assert stops, "no STOP reached the robot after SIGTERM"
    assert not robot.moving
    assert not os.path.exists(config.daemon.socket)
    assert os.path.exists(config.daemon.memory_log)
    read_dataset(tmp_path / "dataset")  # whatever was recorded is readable


class RecordingSession:
    """Stands in for the robot session: records whether the daemon touched the robot."""

    def __init__(self) -> None:
        self.opened = False
        self.closed = False

    def open(self):
        self.opened = True
        return self

    def close(self) -> None:
        self.closed = True


def test_a_second_daemon_refuses_before_it_touches_the_robot(tmp_path):
    from brain.control import ControlServer, SocketInUse

    config = daemon_config(tmp_path, "daemon-second")
    first = ControlServer(config.daemon.socket, lambda request: {"ok": True, "result": "first"}).start()
    try:
        second = RecordingSession()
        with pytest.raises(SocketInUse, match="already listening"):
            BrainDaemon(config, session=second).run()
        assert not second.opened, "the second daemon opened the robot's port before refusing"
        reply = ControlClient(config.daemon.socket).request({"command": "status"})
        assert reply == {"ok": True, "result": "first"}
    finally:
        first.close()


def test_a_robot_that_does_not_connect_leaves_no_socket_behind(tmp_path):
    class Unreachable(RecordingSession):
        def open(self):
            from body.errors import PortError

            raise PortError("serial port /dev/ttyS9 does not exist")

    config = daemon_config(tmp_path, "daemon-unreachable")
    with pytest.raises(Exception, match="ttyS9"):
        BrainDaemon(config, session=Unreachable()).run()
    assert not os.path.exists(config.daemon.socket)


@pytest.mark.parametrize("command", [["status"], ["stop"], ["train", "--steps", "3"]])
def test_standalone_commands_leave_a_daemons_robot_alone(tmp_path, command):
    from click.testing import CliRunner

    from brain.cli import cli
    from brain.control import ControlServer, SocketInUse

    path = tmp_path / "robot.yaml"
    socket_path = tmp_path / "run" / "brain.sock"
    path.write_text(yaml.safe_dump({"robot": {"port": "/dev/ttyDOESNOTEXIST"},
                                    "daemon": {"socket": str(socket_path)}}))
    with ControlServer(socket_path, lambda request: {"ok": True, "result": None}):
        result = CliRunner().invoke(cli, [*command, "--standalone", "--config", str(path)])
    assert isinstance(result.exception, SocketInUse), result.output
    message = str(result.exception)
    assert str(socket_path) in message and "/dev/ttyDOESNOTEXIST" in message and "--standalone" in message
