"""``brain run`` (the daemon) and the commands that steer it: ``status``, ``train``,
``navigate``, ``stop``, ``teleop``. Each talks to a running daemon over the control
socket, or, with ``--standalone``, builds its own session in this process."""

from __future__ import annotations

import json
import logging
import sys
import threading
from pathlib import Path

import click

from brain.config import BrainConfig, load_config
from brain.worlds import with_world
from memory.clock import RealClock

config_option = click.option("--config", "config_path", type=click.Path(dir_okay=False), default=None,
                             help="YAML config (default: the built-in simulator; see brain/robot-brain.example.yaml).")
standalone_option = click.option("--standalone", is_flag=True,
                                 help="Run in this process instead of asking a running daemon.")
socket_option = click.option("--socket", "socket_path", default=None, help="Control socket (default: the config's).")


def _ask_daemon(config: BrainConfig, socket_path: str | None, request: dict) -> dict:
    from brain.control import ControlClient

    reply = ControlClient(socket_path or config.daemon.socket).request(request)
    if not reply.get("ok"):
        raise click.ClickException(f"the daemon refused {request['command']}: {reply.get('error')} ({reply.get('code')})")
    return reply["result"]


def _refuse_if_a_daemon_drives(config: BrainConfig, socket_path: str | None) -> None:
    """A standalone session on a real robot's port would CLOSE a running daemon's
    session (every handshake begins with CLOSE): refuse while one answers. The
    simulator's robot lives in each process, so it is never shared."""
    if config.uses_simulator:
        return
    from brain.control import SocketInUse, daemon_listening

    path = socket_path or config.daemon.socket
    if daemon_listening(path):
        raise SocketInUse(
            f"a robot-brain daemon answers on {path} and drives the robot on {config.robot.port}: "
            "leave out --standalone to ask it, or stop the daemon first (systemctl stop robot-brain)"
        )


def _echo_status(status: dict) -> None:
    pose = status.get("pose")
    click.echo(f"mode: {status.get('mode')}   link: {status.get('link')}   camera: {status.get('camera')}")
    if pose:
        click.echo(f"pose: x {pose[0]:.0f} mm, y {pose[1]:.0f} mm, theta {pose[2]:.1f} deg")
    for name, info in (status.get("behaviours") or {}).items():
        click.echo(f"behaviour {name}: {info['status']} {info.get('reason') or ''}".rstrip())
    click.echo(f"last action: {status.get('last_action')} -> {status.get('last_outcome')}   "
               f"dataset: {status.get('dataset_size')} records, recording {status.get('recording')}   "
               f"avoid: {status.get('avoid')}")


@click.command()
@click.option("--config", "config_path", type=click.Path(dir_okay=False), default=None,
              help="YAML config (default: the built-in simulator).")
@click.option("--log-level", type=click.Choice(["debug", "info", "warning"]), default="info", show_default=True)
def run(config_path, log_level):
    """The robot-brain daemon (systemd-ready; SIGTERM stops it cleanly)."""
    from brain.daemon import BrainDaemon

    logging.basicConfig(level=log_level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s")
    raise SystemExit(BrainDaemon(with_world(load_config(config_path))).run())


@click.command()
@config_option
@socket_option
@standalone_option
@click.option("--json", "as_json", is_flag=True, help="Print the status as JSON.")
def status(config_path, socket_path, standalone, as_json):
    """What the brain is doing: mode, pose, sonar, last action, dataset."""
    config = load_config(config_path)
    if standalone:
        from brain.session import RobotSession

        _refuse_if_a_daemon_drives(config, socket_path)
        with RobotSession(with_world(config)) as session:
            result = session.status()
    else:
        result = _ask_daemon(config, socket_path, {"command": "status"})
    if as_json:
        click.echo(json.dumps(result, indent=2, default=str))
    else:
        _echo_status(result)


def _run_standalone(session, label: str, length: int | None, progress_of) -> None:
    with click.progressbar(length=length, label=label, show_pos=True, file=sys.stderr) as bar:
        shown = [0]

        def tick() -> None:
            now = progress_of()
            if now != shown[0]:
                bar.update(now - shown[0])
                shown[0] = now

        session.run_mode(on_cycle=tick)


@click.command()
@config_option
@socket_option
@standalone_option
@click.option("--auto/--manual", default=True, help="The robot explores by itself (auto: training.explore, --explore) or is driven from the teleop console.")
@click.option("--steps", type=click.IntRange(min=1), default=100, show_default=True, help="Actions to record (auto).")
@click.option("--dataset", type=click.Path(file_okay=False), default=None,
              help="Dataset folder to append to (default: the config's training.dataset).")
@click.option("--world", default=None, metavar="NAME|FILE",
              help="Standalone, simulator: a shipped world (brain sim worlds) or a world YAML file (default: the config's).")
@click.option("--explore", "strategy", type=click.Choice(["frontier", "random"]), default=None,
              help="Standalone: frontier (towards poses not yet photographed) or random (the thesis's "
                   "wander); default: the config's training.explore (frontier).")
def train(config_path, socket_path, standalone, auto, steps, dataset, world, strategy):
    """Record a training dataset: a picture before every action."""
    config = load_config(config_path)
    if world and not standalone:
        raise click.UsageError("--world needs --standalone; a running daemon drives in the world of its config")
    if strategy and not standalone:
        raise click.UsageError("--explore needs --standalone; a daemon explores by its config's training.explore")
    if standalone:
        config = with_world(config, world)
    if not standalone:
        request = {"command": "train", "mode": "auto" if auto else "manual", "steps": steps}
        if dataset:
            request["dataset"] = str(Path(dataset).resolve())
        result = _ask_daemon(config, socket_path, request)
        click.echo(f"training started: {json.dumps(result)}")
        return
    from brain.session import RobotSession
    from brain.training_report import summary_lines, training_summary

    _refuse_if_a_daemon_drives(config, socket_path)
    if not auto:
        _standalone_teleop(config, record=True, dataset=dataset)
        return
    with RobotSession(config) as session:
        explore = session.start_training(steps, dataset, strategy=strategy)
        _run_standalone(session, "training", steps, lambda: explore.done_steps)
        click.echo(f"recorded {explore.done_steps} actions into {session.recorder.folder} "
                   f"({len(session.recorder)} records in all)")
        for line in summary_lines(training_summary(session, explore)):
            click.echo(line)
        session.check_training(explore)


@click.command()
@config_option
@socket_option
@standalone_option
@click.option("--goal", type=click.Path(dir_okay=False), default=None, help="Goal picture (a dataset picture or a new one).")
@click.option("--goal-now", is_flag=True, help="Standalone: take the goal picture with the camera now, then navigate.")
@click.option("--model", type=click.Path(file_okay=False), default=None, help="Model folder (default: the config's).")
@click.option("--planner", type=click.Choice(["value-iteration", "prioritized-sweeping", "policy-iteration", "random"]),
              default=None, help="Default: the config's navigation.planner.")
def navigate(config_path, socket_path, standalone, goal, goal_now, model, planner):
    """Navigate to the place a goal picture shows."""
    config = load_config(config_path)
    if not goal and not goal_now:
        raise click.UsageError("give --goal PICTURE (or --goal-now with --standalone)")
    if not standalone:
        if goal_now:
            raise click.UsageError("--goal-now needs --standalone; with a daemon, save a picture and pass --goal")
        request = {"command": "navigate", "goal": str(Path(goal).resolve())}
        if model:
            request["model"] = str(Path(model).resolve())
        if planner:
            request["planner"] = planner
        click.echo(f"navigation started: {json.dumps(_ask_daemon(config, socket_path, request))}")
        return
    from brain.session import RobotSession

    _refuse_if_a_daemon_drives(config, socket_path)
    config = with_world(config)
    with RobotSession(config) as session:
        started = session.navigate(None if goal_now else goal, model, planner)
        if started.notice:
            click.echo(started.notice, err=True)
        behaviour = started.behaviour
        _run_standalone(session, "navigating (actions)", config.navigation.max_actions,
                        lambda: behaviour.actions_taken)
        click.echo(f"{behaviour.status.value}: {behaviour.reason}")
        if behaviour.status.value != "success":
            raise SystemExit(1)


@click.command()
@config_option
@socket_option
@standalone_option
def stop(config_path, socket_path, standalone):
    """Stop the current mode and the motors."""
    config = load_config(config_path)
    if standalone:
        from body.client import PioneerClient
        from body.controller import BodyController

        _refuse_if_a_daemon_drives(config, socket_path)
        clock = RealClock()
        with PioneerClient(config.robot.port, clock, config.robot.params, config.robot.baud) as client:
            BodyController(client, clock).stop()
        click.echo(f"sent STOP to {config.robot.port}")
        return
    _ask_daemon(config, socket_path, {"command": "stop"})
    click.echo("stopped")


class StandaloneTeleopLink:
    """The teleop console's link to a session in this process: the keys take the
    daemon's path (``RobotSession.teleop_key``)."""

    def __init__(self, session, dataset: str | None = None) -> None:
        self.session = session
        self.dataset = dataset

    def send(self, key: str) -> dict:
        return {"ok": True, "result": self.session.teleop_key(key, self.dataset)}

    def status(self) -> dict:
        return self.session.status()


def _standalone_teleop(config: BrainConfig, record: bool, dataset: str | None) -> None:
    from brain.session import RobotSession
    from brain.teleop_console import main_console

    session = RobotSession(config, clock=RealClock()).open()
    try:
        teleop = session.start_teleop(record=record, dataset=dataset)
        loop = threading.Thread(target=session.run_mode, name="brain-loop", daemon=True)
        loop.start()
        main_console(StandaloneTeleopLink(session, dataset))
        teleop.command("quit")
        loop.join(timeout=5.0)
    finally:
        session.close()


@click.command()
@config_option
@socket_option
@standalone_option
@click.option("--record", is_flag=True, help="Standalone: start with recording on (toggle with r).")
@click.option("--dataset", type=click.Path(file_okay=False), default=None)
def teleop(config_path, socket_path, standalone, record, dataset):
    """Keyboard console: arrows/WASD move and turn by the action steps, space stops,
    r toggles recording, q quits."""
    config = load_config(config_path)
    if standalone:
        _refuse_if_a_daemon_drives(config, socket_path)
        _standalone_teleop(with_world(config), record, dataset)
        return
    from brain.control import ControlClient
    from brain.teleop_console import DaemonTeleopLink, main_console

    client = ControlClient(socket_path or config.daemon.socket)
    client.request({"command": "status"})  # fail now, with the one-line reason, if no daemon
    main_console(DaemonTeleopLink(client))
