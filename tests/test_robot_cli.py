"""``brain robot info`` and ``brain robot drive`` against the fake robot."""

from __future__ import annotations

import itertools
import re

import pytest
from click.testing import CliRunner

from brain.commands.robot import clock_for_port, robot
from body.errors import BodyError, PortError
from body.fakerobot import unregister_fake_robot
from memory.clock import RealClock, VirtualClock

_names = itertools.count()


@pytest.fixture
def port_url():
    name = f"cli{next(_names)}"
    yield f"fakepioneer://{name}"
    unregister_fake_robot(name)


def test_info_prints_who_answers(port_url):
    result = CliRunner().invoke(robot, ["info", "--port", port_url + "?name=Robbie&subclass=p3dx"])
    assert result.exit_code == 0, result.output
    assert "Robbie (class Pioneer, subclass p3dx)" in result.output
    assert "battery:  12.5 V" in result.output
    assert re.search(r"pose:\s+x 0 mm, y 0 mm", result.output)
    assert "sonar mm: 0:" in result.output


def test_drive_square_comes_back_to_the_start(port_url):
    result = CliRunner().invoke(robot, ["drive", "--port", port_url, "--square", "500"])
    assert result.exit_code == 0, result.output
    sides = [line for line in result.output.splitlines() if line.startswith("side ")]
    assert len(sides) == 4
    assert all(line.count("done") == 2 for line in sides)
    assert "odometry x 500 mm, y 0 mm" in sides[0]
    last = re.search(r"odometry x (-?\d+) mm, y (-?\d+) mm", sides[-1])
    assert abs(int(last.group(1))) <= 5 and abs(int(last.group(2))) <= 5


def test_missing_port_is_a_one_line_port_error():
    result = CliRunner().invoke(robot, ["info", "--port", "/dev/ttyDOESNOTEXIST"])
    assert isinstance(result.exception, PortError)
    message = str(result.exception)
    assert "/dev/ttyDOESNOTEXIST" in message and "\n" not in message


def test_bad_fake_url_option_is_a_body_error():
    result = CliRunner().invoke(robot, ["info", "--port", "fakepioneer://x?wheels=3"])
    assert isinstance(result.exception, BodyError)
    assert "wheels" in str(result.exception)


def test_the_clock_follows_the_port_unless_told():
    assert isinstance(clock_for_port("fakepioneer://a", "auto"), VirtualClock)
    assert isinstance(clock_for_port("/dev/ttyS0", "auto"), RealClock)
    assert isinstance(clock_for_port("fakepioneer://a", "real"), RealClock)
    with pytest.raises(BodyError, match="virtual"):
        clock_for_port("socket://localhost:8101", "virtual")
