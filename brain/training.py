"""Training for an experiment: wander and record a dataset, and (on the simulator)
write beside it where each picture was really taken (``truth.csv``), for
evaluation only."""

from __future__ import annotations

import bisect
import csv
from pathlib import Path
from typing import Callable

from brain.session import RobotSession
from memory.dataset import read_dataset


def true_pose_at(truth_log, times: list[float], t_s: float):
    """The simulator's true pose at time ``t_s`` (the last one logged before it);
    ``times`` are the log's timestamps."""
    index = max(0, bisect.bisect_right(times, t_s) - 1)
    return truth_log[index][1:]


def write_ground_truth(dataset: Path, truth_log) -> Path:
    """``truth.csv`` beside the log: where each picture was really taken. For
    evaluation only: nothing in the brain reads it."""
    rows = read_dataset(dataset).records
    times = [row[0] for row in truth_log]
    path = Path(dataset) / "truth.csv"
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(("picture", "true_x_mm", "true_y_mm", "true_theta_deg"))
        for record in rows:
            x, y, theta = true_pose_at(truth_log, times, record.timestamp_s)
            writer.writerow((record.picture, f"{x:.1f}", f"{y:.1f}", f"{theta:.2f}"))
    return path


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
    session.set_recording(False)
    if session.arena is not None and session.arena.body.truth_log is not None:
        write_ground_truth(dataset, session.arena.body.truth_log)
    session.check_training(explore)
    return explore.done_steps
