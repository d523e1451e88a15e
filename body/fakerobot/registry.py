"""The registry behind ``fakepioneer://NAME``: which fake robot a port name reaches,
and the URL's query options that build one."""

from __future__ import annotations

import threading
from typing import Callable
from urllib.parse import parse_qs, urlsplit

from body.fakerobot.firmware import FakePioneer
from body.world import BodyWorld
from memory.clock import Clock

_URL_OPTIONS: dict[str, Callable[[str], object]] = {
    "seed": int,
    "name": str,
    "class": str,
    "subclass": str,
    "drop": float,
    "corrupt": float,
    "silent": lambda text: text.strip().lower() in ("1", "true", "yes", "on"),
    "babble": lambda text: text.strip().lower() in ("1", "true", "yes", "on"),
    "watchdog_s": float,
    "sonars_per_sip": int,
    "battery_v": float,
}
_OPTION_KEYWORDS = {"class": "robot_class"}

_registry: dict[str, FakePioneer] = {}
_registry_lock = threading.Lock()


def register_fake_robot(
    port_name: str, /, world: BodyWorld | None = None, clock: Clock | None = None, **options
) -> FakePioneer:
    """Switch on a fake robot reachable as ``fakepioneer://PORT_NAME``, driving in
    ``world`` on ``clock`` (share the clock with the client!). ``options`` are
    ``FakePioneer``'s keywords. A robot already registered under the name is
    switched off and replaced."""
    robot = FakePioneer(world, clock, **options)
    with _registry_lock:
        old, _registry[port_name] = _registry.get(port_name), robot
    if old is not None:
        old.shutdown()
    return robot


def unregister_fake_robot(name: str) -> None:
    """Switch the robot off and forget it; the next open of the name builds a new one."""
    with _registry_lock:
        robot = _registry.pop(name, None)
    if robot is not None:
        robot.shutdown()


def fake_robot(name: str) -> FakePioneer | None:
    with _registry_lock:
        return _registry.get(name)


def parse_fake_url(url: str) -> tuple[str, dict[str, object]]:
    """``fakepioneer://NAME?opt=value&..`` -> (NAME, FakePioneer keywords); ValueError
    naming the option for anything it does not know."""
    parts = urlsplit(url)
    if parts.scheme.lower() != "fakepioneer":
        raise ValueError(f"{url!r} is not a fakepioneer:// URL")
    name = (parts.netloc + parts.path).strip("/") or "default"
    options: dict[str, object] = {}
    for key, values in parse_qs(parts.query, keep_blank_values=True).items():
        convert = _URL_OPTIONS.get(key)
        if convert is None:
            raise ValueError(f"unknown option {key!r} (known: {', '.join(sorted(_URL_OPTIONS))})")
        try:
            options[_OPTION_KEYWORDS.get(key, key)] = convert(values[-1])
        except ValueError:
            raise ValueError(f"option {key}={values[-1]!r} is not a valid {key}") from None
    return name, options


def robot_for_url(url: str) -> FakePioneer:
    """The robot behind ``url``. A registered name is used as registered (the URL's
    options are ignored). An unregistered name gets a new robot built from the URL's
    options, in an ``EmptyWorld``, on a ``RealClock``: a client that did not plug a
    clock in runs in real time, which is always consistent; register the name with
    the client's ``VirtualClock`` to run faster than real time."""
    name, options = parse_fake_url(url)
    with _registry_lock:
        robot = _registry.get(name)
        if robot is None:
            robot = FakePioneer(**options)  # type: ignore[arg-type]
            _registry[name] = robot
    return robot
