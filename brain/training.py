"""Training for an experiment: wander and record a dataset (on the simulator with
``truth.csv`` beside it: ``brain.ground_truth``)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from brain.session import RobotSession


def train(session: RobotSession, steps: int, dataset: Path, progress: Callable[[int], None] | None = None) -> int:
    """Wander ``steps`` actions, recording pictures and actions into ``dataset``
    (and, on the simulator, where each picture was really taken: truth.csv);
    ``TrainingError`` if it stopped before."""
    explore = session.start_training(steps, dataset)
    done = [0]

    def tick() -> None:
        if progress is not None and explore.done_steps != done[0]:
            progress(explore.done_steps - done[0])
            done[0] = explore.done_steps

    session.run_mode(on_cycle=tick)
    session.finish_recording()
    session.check_training(explore)
    return explore.done_steps
