"""``brain robot ...``: look at and drive the robot base from the shell.

The port is any pyserial URL: ``/dev/ttyS0`` (a Pioneer 2 at 9600 baud),
``socket://localhost:8101`` (MobileSim), ``fakepioneer://NAME`` (the built-in fake
robot, the default). This is the one place that picks a clock from the port: the fake
robot runs on a ``VirtualClock`` (a square drive takes milliseconds), everything else
on the real clock; ``--clock`` overrides.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator
from urllib.parse import urlsplit

import click

from body.client import PioneerClient
from body.controller import BodyController, MotionResult
from body.errors import BodyError
from memory.clock import Clock, RealClock, VirtualClock

DEFAULT_PORT = "fakepioneer://default"


def clock_for_port(port_url: str, choice: str) -> Clock:
    """The clock to run against ``port_url``: ``virtual`` for the fake robot unless
    told otherwise, the real clock for hardware and MobileSim."""
    is_fake = urlsplit(port_url).scheme.lower() == "fakepioneer"
    if choice == "virtual" or (choice == "auto" and is_fake):
        if not is_fake:
            raise BodyError(f"--clock virtual only works with a fakepioneer:// port, not {port_url}")
        return VirtualClock()
    return RealClock()


@contextmanager
def connected_robot(port_url: str, clock_choice: str, baud: int) -> Iterator[tuple[PioneerClient, Clock]]:
    """A connected client (and its clock), closed on the way out whatever happens."""
    clock = clock_for_port(port_url, clock_choice)
    switched_on = None
    if urlsplit(port_url).scheme.lower() == "fakepioneer":
        clock, switched_on = _plug_in_fake_robot(port_url, clock)
    try:
        with clock.participant():
            client = PioneerClient(port_url, clock, baud=baud)
            client.connect()
            try:
                yield client, clock
            finally:
                client.close()
    finally:
        if switched_on is not None:
            from body.fakerobot import unregister_fake_robot

            unregister_fake_robot(switched_on)


def _plug_in_fake_robot(port_url: str, clock: Clock) -> tuple[Clock, str | None]:
    """The fake robot must run on the client's clock: reuse a robot someone already
    switched on under that name (and its clock), or switch one on with ours; returns
    the clock and the name of the robot switched on here (None if reused)."""
    from body.fakerobot import fake_robot, parse_fake_url, register_fake_robot

    try:
        name, options = parse_fake_url(port_url)
    except ValueError as exc:
        raise BodyError(f"port {port_url}: {exc}") from None
    existing = fake_robot(name)
    if existing is not None:
        return existing.clock, None
    with clock.participant():
        register_fake_robot(name, clock=clock, **options)
    return clock, name


def _port_options(function):
    function = click.option(
        "--baud", type=int, default=9600, show_default=True, help="Serial speed (Pioneer 2: 9600)."
    )(function)
    function = click.option(
        "--clock",
        "clock_choice",
        type=click.Choice(["auto", "real", "virtual"]),
        default="auto",
        show_default=True,
        help="auto: virtual time for fakepioneer://, real time otherwise.",
    )(function)
    function = click.option(
        "--port",
        "port_url",
        default=DEFAULT_PORT,
        show_default=True,
        envvar="ROBOT_PORT",
        help="Serial port URL: /dev/ttyS0, socket://localhost:8101 (MobileSim), fakepioneer://NAME.",
    )(function)
    return function


@click.group("robot")
def robot() -> None:
    """Look at and drive the robot base (Pioneer 2 over ARCOS)."""


@robot.command("info")
@_port_options
def info(port_url: str, clock_choice: str, baud: int) -> None:
    """Connect, print who answers, its battery, pose and sonar, disconnect."""
    with connected_robot(port_url, clock_choice, baud) as (client, _clock):
        state = client.wait_for_sips(3, 2.0) or client.state
        identity = client.identity
        click.echo(f"port:     {port_url}")
        click.echo(f"robot:    {identity.name} (class {identity.robot_class}, subclass {identity.subclass})")
        if state is None:
            raise BodyError(f"robot on {port_url} answered the handshake but sends no SIPs")
        click.echo(f"battery:  {state.battery_v:.1f} V")
        click.echo(
            f"pose:     x {_num(state.x_mm, 0)} mm, y {_num(state.y_mm, 0)} mm, "
            f"theta {_num(state.theta_deg, 1)} deg"
        )
        click.echo(f"motors:   {'enabled' if state.motors_enabled else 'disabled'}")
        sonar = ", ".join(f"{n}: {r.range_mm:.0f}" for n, r in sorted(state.sonar.items()))
        click.echo(f"sonar mm: {sonar or 'none heard'}")


@robot.command("drive")
@_port_options
@click.option("--square", "side_mm", type=click.FloatRange(min=1.0), default=500.0, show_default=True,
              help="Drive a square with sides of this length [mm], turning left.")
@click.option("--timeout-s", type=click.FloatRange(min=0.1), default=10.0, show_default=True,
              help="The X-second rule: give up on one side or turn after this long.")
def drive(port_url: str, clock_choice: str, baud: int, side_mm: float, timeout_s: float) -> None:
    """Drive a square and print the odometry after each side."""
    with connected_robot(port_url, clock_choice, baud) as (client, clock):
        controller = BodyController(client, clock, move_timeout_s=timeout_s, turn_timeout_s=timeout_s)
        try:
            for side in range(1, 5):
                moved = controller.move(side_mm)
                turned = controller.turn(90.0)
                state = client.state
                click.echo(
                    f"side {side}: {_describe(moved)}, turn {_describe(turned)}; "
                    f"odometry x {_num(state.x_mm, 0)} mm, y {_num(state.y_mm, 0)} mm, "
                    f"theta {_num(state.theta_deg, 1)} deg"
                )
        finally:
            controller.stop()


def _describe(result: MotionResult) -> str:
    return (
        f"{result.outcome} ({_num(result.distance_mm, 0)} mm, {_num(result.rotation_deg, 1)} deg, "
        f"{result.duration_s:.1f} s)"
    )


def _num(value: float, digits: int) -> str:
    """``value`` rounded for people: no "-0" for a hair below zero."""
    return f"{round(value, digits) + 0.0:.{digits}f}"
