"""Where the simulator says each picture of a dataset was really taken: ``truth.csv``
beside the log, for evaluation only (nothing in the brain reads it).

A dataset grows over several writer sessions (days, restarts, ``brain train
--dataset`` appending), and the simulator's clock and truth log start afresh with
each one, so a session's truth log only knows that session's pictures: writing
it keeps the rows earlier sessions wrote and adds or replaces this session's.
"""

from __future__ import annotations

import bisect
import csv
import os
from pathlib import Path

from memory.dataset import read_dataset

TRUTH_FILE = "truth.csv"
TRUTH_COLUMNS = ("picture", "true_x_mm", "true_y_mm", "true_theta_deg")


def true_pose_at(truth_log, times: list[float], t_s: float):
    """The simulator's true pose at time ``t_s`` (the last one logged before it);
    ``times`` are the log's timestamps."""
    index = max(0, bisect.bisect_right(times, t_s) - 1)
    return truth_log[index][1:]


def write_ground_truth(dataset: str | os.PathLike, truth_log, session: int | None = None) -> Path:
    """``truth.csv`` beside the log of ``dataset``: the true pose at each picture's
    timestamp from ``truth_log`` (rows of (t_s, x_mm, y_mm, theta_deg)). ``session``:
    only that writer session's pictures are looked up in this log; the rows the
    file holds for other pictures stay (None: every picture is this log's).
    Replaced atomically: a crash leaves the old file or the new one."""
    folder = Path(dataset)
    records = read_dataset(folder, on_bad="skip").records
    times = [row[0] for row in truth_log]
    kept = {} if session is None else _existing_rows(folder / TRUTH_FILE)
    rows = []
    for record in records:
        if session is None or record.session == session:
            x, y, theta = true_pose_at(truth_log, times, record.timestamp_s)
            rows.append((record.picture, f"{x:.1f}", f"{y:.1f}", f"{theta:.2f}"))
        elif record.picture in kept:
            rows.append(kept[record.picture])
    path = folder / TRUTH_FILE
    scratch = path.with_name(TRUTH_FILE + ".tmp")
    with open(scratch, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(TRUTH_COLUMNS)
        writer.writerows(rows)
    os.replace(scratch, path)
    return path


def _existing_rows(path: Path) -> dict[str, tuple[str, ...]]:
    """The rows of an existing truth.csv by picture; none if there is no readable one."""
    try:
        with open(path, newline="") as handle:
            reader = csv.reader(handle)
            if tuple(next(reader, ())) != TRUTH_COLUMNS:
                return {}
            return {row[0]: tuple(row) for row in reader if len(row) == len(TRUTH_COLUMNS)}
    except (OSError, UnicodeDecodeError, csv.Error):
        return {}
