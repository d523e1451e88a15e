"""The keyboard console for manual training (thesis 4.3.1: "the user controls
movements of the robot by keyboard ... Move, turn left, and turn right").

Keys: up / w = move one step, left / a = turn left, right / d = turn right,
space / s / down = stop, r = recording on/off, q = quit the console (the robot
stays where it is). The screen shows the pose, the eight front sonars as numbers
and bars, the last action and how it ended, the dataset size and whether pictures
are being recorded, what obstacle avoidance is doing, the brain's mode and the link.

The console only talks to a ``TeleopLink``: ``DaemonTeleopLink`` reaches a running
daemon through its control socket; a standalone link (a session in this process)
has the same two methods. Drawing is the pure ``render_lines``; ``run_script``
drives the same console from a string of keys, without curses, for tests.
"""

from __future__ import annotations

import curses
import math
from typing import Any, Mapping, Protocol, Sequence

from body.arcos.params import MODELS
from brain.control import ControlClient, ControlProtocolError

STATUS_KEYS = ("pose", "sonar", "last_action", "last_outcome", "dataset_size", "recording", "avoid", "mode", "link")
# The status does not name the robot's model; every Pioneer 2/3 front ring points the same ways.
FRONT_SONAR_ANGLES_DEG = tuple(round(heading) for _x, _y, heading in MODELS["p2dx"].front_ring)
SONAR_BAR_RANGE_MM = 5000.0  # a full bar: the sonar's useful range
HELP_LINE = "keys: up/w move  left/a turn left  right/d turn right  space/s stop  r record on/off  q quit"

KEY_COMMANDS: dict[int, str] = {
    curses.KEY_UP: "move", ord("w"): "move", ord("W"): "move",
    curses.KEY_LEFT: "left", ord("a"): "left", ord("A"): "left",
    curses.KEY_RIGHT: "right", ord("d"): "right", ord("D"): "right",
    ord(" "): "stop", ord("s"): "stop", ord("S"): "stop", curses.KEY_DOWN: "stop",
    ord("r"): "record", ord("R"): "record",
}
QUIT_KEYS = (ord("q"), ord("Q"))


class TeleopLink(Protocol):
    def send(self, key: str) -> dict:
        """Pass one of move, left, right, stop, record to the brain; its answer."""

    def status(self) -> dict:
        """The brain's state; the console reads the keys in ``STATUS_KEYS``."""


class DaemonTeleopLink:
    """A running daemon, through its control socket.

    The daemon's ``status`` result carries the ``STATUS_KEYS`` at its top level.
    """

    def __init__(self, client: ControlClient) -> None:
        self.client = client

    def send(self, key: str) -> dict:
        result = self.client.call("teleop", key=key)
        return result if isinstance(result, dict) else {"result": result}

    def status(self) -> dict:
        result = self.client.call("status")
        if not isinstance(result, dict):
            raise ControlProtocolError(f"the daemon at {self.client.path} answered status with {type(result).__name__}, not an object")
        return result


# -- drawing ----------------------------------------------------------------------------


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def _pose_text(pose: Any) -> str:
    if isinstance(pose, Mapping):
        pose = (pose.get("x_mm"), pose.get("y_mm"), pose.get("theta_deg"))
    if isinstance(pose, Sequence) and not isinstance(pose, str) and len(pose) == 3:
        x_mm, y_mm, theta_deg = (_number(v) for v in pose)
        if None not in (x_mm, y_mm, theta_deg):
            return f"x {x_mm:7.0f} mm   y {y_mm:7.0f} mm   theta {theta_deg:6.1f} deg"
    return "unknown"


def _text(value: Any, missing: str = "?") -> str:
    if value is None or value == "":
        return missing
    return " ".join(str(value).split())


def _link_text(link: Any) -> str:
    if link is True:
        return "ok"
    if link is False:
        return "down"
    return _text(link)


def _front_sonar(sonar: Any) -> list[Any] | None:
    """The eight front ranges from a list, or from memory's ``{index: range_mm}``
    (JSON turns its keys into strings)."""
    if isinstance(sonar, Mapping):
        if not sonar:
            return None
        return [sonar.get(index, sonar.get(str(index))) for index in range(len(FRONT_SONAR_ANGLES_DEG))]
    if isinstance(sonar, Sequence) and not isinstance(sonar, str) and sonar:
        return list(sonar)
    return None


def _sonar_lines(sonar: Any, width: int) -> list[str]:
    front = _front_sonar(sonar)
    if front is None:
        return ["sonar: no readings"]
    lines = [f"sonar [mm], front, left to right (bar: free space up to {SONAR_BAR_RANGE_MM / 1000:g} m)"]
    for index, (angle_deg, reading) in enumerate(zip(FRONT_SONAR_ANGLES_DEG, front)):
        range_mm = _number(reading)
        prefix = f"  s{index} {angle_deg:+3d} deg {'--' if range_mm is None else f'{range_mm:.0f}':>6} "
        bar_len = max(0, width - len(prefix) - 2)
        filled = 0 if range_mm is None else round(bar_len * min(1.0, max(0.0, range_mm) / SONAR_BAR_RANGE_MM))
        lines.append(prefix + "|" + "#" * filled + "." * (bar_len - filled) + "|" if bar_len else prefix)
    return lines


def render_lines(status: Mapping[str, Any], width: int, notice: str = "") -> list[str]:
    """The console's screen for one status, each line at most ``width`` characters."""
    recording = status.get("recording")
    dataset_size = status.get("dataset_size")
    outcome = status.get("last_outcome")
    last = _text(status.get("last_action"), "none yet")
    if status.get("last_action") not in (None, "") and outcome not in (None, ""):
        last += f" -> {_text(outcome)}"
    lines = [
        f"robot-brain teleop   mode: {_text(status.get('mode'))}   link: {_link_text(status.get('link'))}",
        f"pose: {_pose_text(status.get('pose'))}",
        f"last action: {last}",
        f"dataset: {'none open' if dataset_size is None else f'{_text(dataset_size)} pictures'}   recording: "
        + ("ON" if recording is True else "off" if recording is False else "?"),
        f"avoid: {_text(status.get('avoid'), 'idle')}",
        "",
        *_sonar_lines(status.get("sonar"), width),
        "",
        HELP_LINE,
    ]
    if notice:
        lines.append(_text(notice))
    return [line[:width] for line in lines]


# -- the console ------------------------------------------------------------------------


class TeleopConsole:
    """Keys to link commands, and the latest status and notice to show.

    A link that fails (the daemon restarting, a command refused) never ends the
    console: the failure is shown and the next key or refresh tries again.
    """

    def __init__(self, link: TeleopLink) -> None:
        self.link = link
        self.status: dict = {}
        self.notice = ""
        self.sent: list[str] = []
        self.quit = False

    def press(self, code: int) -> str | None:
        """Act on one key code; the command sent, if any."""
        if code in QUIT_KEYS:
            self.quit = True
            return None
        command = KEY_COMMANDS.get(code)
        if command is None:
            if code != curses.KEY_RESIZE:
                self.notice = f"key {_key_name(code)} does nothing; {HELP_LINE}"
            return None
        try:
            reply = self.link.send(command)
        except Exception as exc:
            self.notice = f"{command}: {exc}"
            return None
        accepted, self.notice = _reply_notice(command, reply)
        if accepted:
            self.sent.append(command)
        return command

    def refresh(self) -> dict:
        try:
            self.status = dict(self.link.status())
        except Exception as exc:
            self.status = {"link": f"no status ({exc})"}
        return self.status

    def screen(self, width: int) -> list[str]:
        return render_lines(self.status, width, self.notice)


def _reply_notice(command: str, reply: Any) -> tuple[bool, str]:
    """Whether the brain took the key, and one line about its answer: a link may
    give the bare result or a whole control reply (``ok``, ``result`` / ``error``, ``code``)."""
    if isinstance(reply, Mapping) and isinstance(reply.get("ok"), bool):
        if not reply["ok"]:
            return False, f"{command}: {_text(reply.get('error'))} ({_text(reply.get('code'))})"
        reply = reply.get("result")
    if not isinstance(reply, Mapping):
        return True, f"sent {command}"
    if reply.get("message"):
        return True, f"sent {command}: {_text(reply['message'])}"
    details = [f"{name} {_text(value)}" for name, value in reply.items() if name != "key"]
    return True, f"sent {command}" + (f": {', '.join(details)}" if details else "")


def _key_name(code: int) -> str:
    try:
        return curses.keyname(code).decode(errors="replace")
    except (ValueError, OverflowError, curses.error):
        return str(code)


def run_script(link: TeleopLink, keys: str) -> TeleopConsole:
    """Feed ``keys`` (characters, as typed) to a console without a terminal; stops at q."""
    console = TeleopConsole(link)
    console.refresh()
    for key in keys:
        console.press(ord(key))
        if console.quit:
            break
        console.refresh()
    return console


def run_console(stdscr: Any, link: TeleopLink, refresh_s: float = 0.2) -> TeleopConsole:
    """The curses loop: draw, wait up to ``refresh_s`` [s] for a key, act, refresh."""
    try:
        curses.curs_set(0)
    except curses.error:
        pass
    stdscr.keypad(True)
    stdscr.timeout(max(1, int(refresh_s * 1000)))  # getch's wait is the console's pace
    console = TeleopConsole(link)
    console.refresh()
    while not console.quit:
        _draw(stdscr, console)
        code = stdscr.getch()
        if code != -1:
            console.press(code)
        console.refresh()
    return console


def _draw(stdscr: Any, console: TeleopConsole) -> None:
    height, width = stdscr.getmaxyx()
    stdscr.erase()
    for row, line in enumerate(console.screen(max(1, width - 1))[:height]):
        try:
            stdscr.addstr(row, 0, line)
        except curses.error:
            pass  # a terminal shrunk between getmaxyx and addstr
    stdscr.refresh()


def main_console(link: TeleopLink, refresh_s: float = 0.2) -> TeleopConsole:
    """Run the console in the terminal; restores the terminal however it ends."""
    return curses.wrapper(run_console, link, refresh_s)
