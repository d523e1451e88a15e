"""The ``brain`` command line: one group, one module per command family.

Every command raises its package's own error class for bad input; ``main`` turns
those into a single ``error: ...`` line and exit status 2, never a traceback.
"""

from __future__ import annotations

import sys

import click
import cv2

from brain.errors import user_facing_errors


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="robot-brain")
def cli() -> None:
    """robot-brain: learn places from pictures and navigate to a goal picture."""


def _register_commands() -> None:
    from brain.commands.demo import benchmark, demo
    from brain.commands.evaluate import evaluate
    from brain.commands.features import features
    from brain.commands.mapview import map_group
    from brain.commands.memory import memory
    from brain.commands.process import process
    from brain.commands.robot import robot
    from brain.commands.service import navigate, run, status, stop, teleop, train
    from brain.commands.sim import sim

    for command in (demo, benchmark, run, status, train, navigate, stop, teleop, process, features,
                    evaluate, memory, robot, sim, map_group):
        cli.add_command(command)


_register_commands()


def main() -> None:
    # OpenCV's own threads make Canny ~3.7x slower on a busy 2-core robot laptop
    # (scripts/bench_features.py); our parallelism is one process per core instead.
    cv2.setNumThreads(1)
    try:
        cli.main(standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except user_facing_errors() as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
