"""The teleop console: what it draws, what keys send, and a real terminal run in tmux."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import pytest

from brain.control import CommandRefused, ControlClient, ControlServer, DaemonNotRunning, ok_reply
from brain.teleop_console import (
    FRONT_SONAR_ANGLES_DEG,
    STATUS_KEYS,
    DaemonTeleopLink,
    render_lines,
    run_script,
)

REPO_ROOT = Path(__file__).resolve().parent.parent

STATUS = {
    "pose": [1234.4, -56.0, 90.0],
    "sonar": [300.0, 5000.0, 2500.0, None, 800.0, 1200.0, 4000.0, 6200.0],
    "last_action": "move",
    "last_outcome": "obstacle",
    "dataset_size": 132,
    "recording": True,
    "avoid": "backing off 300 mm from an obstacle ahead",
    "mode": "manual training",
    "link": "ok",
}


class ScriptedLink:
    """A brain in miniature: keys change the status the way the daemon would."""

    def __init__(self, log_path: str | None = None) -> None:
        self.state = {
            "pose": [0.0, 0.0, 0.0], "sonar": [5000.0] * 8, "last_action": None, "last_outcome": None,
            "dataset_size": 0, "recording": False, "avoid": "clear", "mode": "manual training", "link": "ok",
        }
        self.sent: list[str] = []
        self.log_path = log_path

    def send(self, key: str) -> dict:
        self.sent.append(key)
        if self.log_path:
            with open(self.log_path, "a", encoding="utf-8") as log:
                log.write(key + "\n")
        if key == "record":
            self.state["recording"] = not self.state["recording"]
            return {"message": "recording " + ("on" if self.state["recording"] else "off")}
        x_mm, y_mm, theta_deg = self.state["pose"]
        if key == "move":
            x_mm += 500.0
        elif key == "left":
            theta_deg += 90.0
        elif key == "right":
            theta_deg -= 90.0
        self.state["pose"] = [x_mm, y_mm, theta_deg]
        self.state["last_action"], self.state["last_outcome"] = key, "done"
        if self.state["recording"] and key != "stop":
            self.state["dataset_size"] += 1
        return {}

    def status(self) -> dict:
        return dict(self.state)


# -- render_lines -------------------------------------------------------------------


def test_render_shows_every_status_field():
    text = "\n".join(render_lines(STATUS, 100))
    assert "mode: manual training" in text and "link: ok" in text
    assert "x    1234 mm" in text and "y     -56 mm" in text and "theta   90.0 deg" in text
    assert "last action: move -> obstacle" in text
    assert "dataset: 132 pictures" in text and "recording: ON" in text
    assert "avoid: backing off 300 mm from an obstacle ahead" in text
    assert "q quit" in text


def test_render_shows_eight_sonars_with_numbers_and_bars():
    lines = [line for line in render_lines(STATUS, 80) if line.startswith("  s")]
    assert len(lines) == 8
    for index, (line, angle) in enumerate(zip(lines, FRONT_SONAR_ANGLES_DEG)):
        assert line.startswith(f"  s{index} {angle:+3d} deg")
        assert line.endswith("|") and len(line) == 80
    assert " 300 |" in lines[0]
    assert " -- |" in lines[3]  # no echo: no number, empty bar
    bars = [line[line.index("|") + 1 : -1] for line in lines]
    full = len(bars[0])
    assert bars[0].count("#") == round(full * 300 / 5000)
    assert bars[1].count("#") == full  # 5 m: a full bar
    assert bars[3].count("#") == 0
    assert bars[7].count("#") == full  # beyond range is still a full bar


def test_render_respects_the_width():
    for width in (20, 40, 61, 100):
        assert all(len(line) <= width for line in render_lines(STATUS, width, notice="x" * 300))


def test_render_copes_with_an_empty_or_odd_status():
    text = "\n".join(render_lines({}, 100))
    assert "mode: ?" in text and "pose: unknown" in text and "last action: none yet" in text
    assert "sonar: no readings" in text and "recording: ?" in text and "dataset: none open" in text
    odd = {"pose": "nowhere", "sonar": "loud", "recording": "yes", "link": False, "dataset_size": None}
    text = "\n".join(render_lines(odd, 100))
    assert "pose: unknown" in text and "sonar: no readings" in text and "link: down" in text


def test_render_reads_memorys_sonar_mapping():
    by_index = {0: 300.0, 1: 5000.0, 3: 800.0, 9: 100.0}  # rear sonars are not drawn
    for sonar in (by_index, {str(k): v for k, v in by_index.items()}):
        lines = [line for line in render_lines({"sonar": sonar}, 80) if line.startswith("  s")]
        assert len(lines) == 8
        assert " 300 |" in lines[0] and " 800 |" in lines[3]
        assert " -- |" in lines[2] and " -- |" in lines[7]


def test_notice_reads_either_reply_style():
    class ReplyLink(ScriptedLink):
        def __init__(self, reply):
            super().__init__()
            self.reply = reply

        def send(self, key):
            super().send(key)
            return self.reply

    wrapped = run_script(ReplyLink({"ok": True, "result": {"recording": True}}), "r")
    assert wrapped.notice == "sent record: recording True" and wrapped.sent == ["record"]
    bare = run_script(ReplyLink({"key": "move"}), "w")
    assert bare.notice == "sent move"
    refused = run_script(ReplyLink({"ok": False, "error": "not in teleop", "code": "busy"}), "w")
    assert refused.notice == "move: not in teleop (busy)" and refused.sent == []


def test_render_accepts_a_pose_mapping_and_shows_the_notice():
    lines = render_lines({"pose": {"x_mm": 1.0, "y_mm": 2.0, "theta_deg": -45.0}}, 100, notice="sent move")
    assert "theta  -45.0 deg" in lines[1]
    assert lines[-1] == "sent move"


def test_status_keys_are_the_ones_rendered():
    for key in STATUS_KEYS:
        changed = dict(STATUS)
        changed[key] = None
        assert render_lines(changed, 100) != render_lines(STATUS, 100), key


# -- scripted sessions --------------------------------------------------------------


def test_scripted_session_sends_each_key():
    link = ScriptedLink()
    console = run_script(link, "rwwadzs r")
    assert link.sent == ["record", "move", "move", "left", "right", "stop", "stop", "record"]
    assert console.sent == link.sent
    assert link.state["dataset_size"] == 4  # w w a d while recording; stops take no picture
    assert "recording: off" in "\n".join(console.screen(100))
    assert console.status["pose"] == [1000.0, 0.0, 0.0]


def test_q_quits_and_ignores_the_rest():
    link = ScriptedLink()
    console = run_script(link, "wqwww")
    assert link.sent == ["move"] and console.quit


def test_unknown_key_is_explained_not_sent():
    link = ScriptedLink()
    console = run_script(link, "x")
    assert link.sent == [] and "does nothing" in console.notice


def test_reply_message_becomes_the_notice():
    console = run_script(ScriptedLink(), "r")
    assert console.notice == "sent record: recording on"


class FailingLink:
    def send(self, key: str) -> dict:
        raise DaemonNotRunning("/run/robot-brain/brain.sock")

    def status(self) -> dict:
        raise DaemonNotRunning("/run/robot-brain/brain.sock")


def test_a_failing_link_is_shown_not_fatal():
    console = run_script(FailingLink(), "wa")
    assert console.sent == [] and not console.quit
    assert "no robot-brain daemon" in console.notice
    screen = "\n".join(console.screen(200))
    assert "link: no status (no robot-brain daemon at /run/robot-brain/brain.sock" in screen


# -- the daemon link, over a real control socket ------------------------------------


@pytest.fixture
def short_dir():
    folder = Path(tempfile.mkdtemp(prefix="rb-tc-"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def test_daemon_link_speaks_the_control_protocol(short_dir):
    link_state = ScriptedLink()
    seen = []

    def handler(request: dict):
        seen.append(request)
        if request["command"] == "status":
            status = link_state.status()
            status["sonar"] = {str(index): range_mm for index, range_mm in enumerate(status["sonar"])}
            return ok_reply(status)
        if request["command"] == "teleop":
            if request["key"] == "left" and link_state.state["mode"] != "manual training":
                raise CommandRefused("busy", "not in manual training")
            return ok_reply(link_state.send(request["key"]))
        raise AssertionError(request)

    path = short_dir / "brain.sock"
    with ControlServer(path, handler):
        console = run_script(DaemonTeleopLink(ControlClient(path)), "wr")
        link_state.state["mode"] = "navigating"
        console.press(ord("a"))
    assert [r for r in seen if r["command"] == "teleop"] == [
        {"command": "teleop", "key": "move"},
        {"command": "teleop", "key": "record"},
        {"command": "teleop", "key": "left"},
    ]
    assert console.status["recording"] is True and console.status["last_action"] == "move"
    assert "not in manual training" in console.notice and "busy" in console.notice
    assert console.sent == ["move", "record"]
    assert sum(line.startswith("  s") and "5000 |" in line for line in console.screen(100)) == 8


# -- a real terminal ----------------------------------------------------------------

TMUX_SCRIPT = """
import sys
sys.path.insert(0, {root!r})
from tests.test_teleop_console import ScriptedLink
from brain.teleop_console import main_console
console = main_console(ScriptedLink(sys.argv[1]), refresh_s=0.05)
with open(sys.argv[1], "a", encoding="utf-8") as log:
    log.write("quit\\n")
"""


class Tmux:
    """One tmux server of our own (-L), so nobody else's sessions are touched."""

    def __init__(self) -> None:
        self.socket_name = f"rb-test-{uuid.uuid4().hex[:8]}"

    def run(self, *args: str) -> str:
        done = subprocess.run(["tmux", "-L", self.socket_name, *args], capture_output=True, text=True, timeout=10)
        return done.stdout

    def pane(self) -> str:
        return self.run("capture-pane", "-p", "-t", "console")

    def wait_for(self, text: str, timeout_s: float = 10.0) -> str:
        deadline = time.monotonic() + timeout_s
        screen = ""
        while time.monotonic() < deadline:
            screen = self.pane()
            if text in screen:
                return screen
            time.sleep(0.05)
        raise AssertionError(f"{text!r} never appeared on the console:\n{screen}")

    def kill(self) -> None:
        subprocess.run(["tmux", "-L", self.socket_name, "kill-server"], capture_output=True, timeout=10)


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (apt-get install -y tmux)")
def test_console_in_a_real_terminal(tmp_path):
    script = tmp_path / "console.py"
    script.write_text(TMUX_SCRIPT.format(root=os.fspath(REPO_ROOT)), encoding="utf-8")
    log = tmp_path / "keys.log"
    tmux = Tmux()
    command = f"{sys.executable} {script} {log} 2> {tmp_path / 'stderr.txt'}"
    tmux.run("new-session", "-d", "-s", "console", "-x", "100", "-y", "30", command)
    try:
        screen = tmux.wait_for("robot-brain teleop")
        assert "mode: manual training" in screen and "recording: off" in screen
        tmux.run("send-keys", "-t", "console", "Up")
        tmux.wait_for("last action: move -> done")
        tmux.wait_for("x     500 mm")
        tmux.run("send-keys", "-t", "console", "Left")
        tmux.wait_for("theta   90.0 deg")
        tmux.run("send-keys", "-t", "console", "r")
        tmux.wait_for("recording: ON")
        tmux.run("send-keys", "-t", "console", "d")
        screen = tmux.wait_for("last action: right -> done")
        assert "dataset: 1 pictures" in screen
        assert sum(line.startswith("  s") for line in screen.splitlines()) == 8
        tmux.run("send-keys", "-t", "console", "Space")
        tmux.wait_for("last action: stop")
        tmux.run("send-keys", "-t", "console", "q")
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and "quit" not in (log.read_text() if log.exists() else ""):
            time.sleep(0.05)
        assert log.read_text().split() == ["move", "left", "record", "right", "stop", "quit"], (
            (tmp_path / "stderr.txt").read_text() if (tmp_path / "stderr.txt").exists() else ""
        )
    finally:
        tmux.kill()
