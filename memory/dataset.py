"""The training dataset: a folder of pictures and one CSV log, a row per action.

Format (documented in the README so any robot or camera can produce one)::

    DATASET/
      log.csv          seq,timestamp_s,picture,action,odom_x_mm,odom_y_mm,odom_theta_deg,outcome,session
      pictures/000001.png ...
      labels.csv       optional: picture,label (hand-labelled places, for evaluation)

Each row holds the picture taken *before* the action, the action's name (any
string: action names are data), the odometry pose when the picture was taken, how
the action ended (``done``, ``timeout``, ``stalled``, ``obstacle``, or anything
else a robot reports) and the writer session it was recorded in (the column is
optional: a log without it is one session, 0). The picture file is written first,
then the row, flushed and fsynced: a killed process loses at most the record in
flight, and reopening a dataset repairs a torn last line and appends to it in a
new session (``memory.dataset_writer``). Several datasets (days, automatic and
manual runs) merge by reading them together; a transition never crosses from one
dataset into another, nor from one session into the next.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import cv2
import numpy as np

from memory.dataset_format import (KNOWN_OUTCOMES, LABELS_FILE, LEGACY_LOG_COLUMNS, LOG_COLUMNS, LOG_FILE,
                                   PICTURES_DIR, DatasetError, Record, columns_of_header, fields_of, parse_row,
                                   split_lines)
from memory.dataset_writer import DatasetWriter, PendingRecord

__all__ = ["KNOWN_OUTCOMES", "LABELS_FILE", "LEGACY_LOG_COLUMNS", "LOG_COLUMNS", "LOG_FILE", "PICTURES_DIR",
           "Dataset", "DatasetError", "DatasetWriter", "PendingRecord", "Record", "load_picture", "next_row_follows",
           "read_dataset", "read_datasets", "read_labels", "write_labels"]


@dataclass
class Dataset:
    folder: Path
    records: list[Record]
    problems: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.records)


def read_dataset(
    folder: str | os.PathLike,
    on_bad: str = "stop",
    report: Callable[[str], None] | None = None,
) -> Dataset:
    """Read and check a dataset's log. Every bad row (truncated, not a number, a
    missing picture) is one line in ``problems`` (and passed to ``report``); with
    ``on_bad="stop"`` the first one raises DatasetError instead. Pictures are only
    checked for existence here: decoding happens once, in feature extraction."""
    if on_bad not in ("stop", "skip"):
        raise ValueError(f"on_bad must be 'stop' or 'skip', not {on_bad!r}")
    folder = Path(folder)
    log_path = folder / LOG_FILE
    if not log_path.is_file():
        raise DatasetError(f"{log_path}: no such log; a dataset folder holds {LOG_FILE} and its pictures")
    dataset = Dataset(folder, [])

    def problem(message: str) -> None:
        if on_bad == "stop":
            raise DatasetError(message + " (use --on-bad skip to leave such rows out)")
        dataset.problems.append(message)
        if report:
            report(message)

    try:
        data = log_path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{log_path}: cannot read the log ({exc.strerror})") from exc
    lines, torn = split_lines(data)
    columns = columns_of_header(lines[0] if lines else b"", log_path)
    for line_no, line in enumerate(lines[1:], start=2):
        if not line:
            continue
        try:
            record = parse_row(folder, line_no, fields_of(line, f"{log_path}:{line_no}"), columns)
        except DatasetError as exc:
            cut = " (the last row, cut mid-write: the next recording into this dataset drops it)"
            problem(str(exc) + (cut if torn and line_no == len(lines) else ""))
            continue
        if not record.picture_path.is_file():
            problem(f"{record.where}: picture {record.picture_path} is missing")
            continue
        dataset.records.append(record)
    return dataset


def read_datasets(
    folders: Iterable[str | os.PathLike],
    on_bad: str = "stop",
    report: Callable[[str], None] | None = None,
) -> list[Dataset]:
    return [read_dataset(folder, on_bad=on_bad, report=report) for folder in folders]


def next_row_follows(records: Sequence[Record]) -> np.ndarray:
    """(N - 1,) whether each row's next row is the picture its action led to: the
    next sequence number in the same writer session."""
    seqs = np.array([r.seq for r in records], dtype=np.int64)
    sessions = np.array([r.session for r in records], dtype=np.int64)
    return (np.diff(seqs) == 1) & (sessions[1:] == sessions[:-1])


def load_picture(record_or_path: Record | str | os.PathLike) -> np.ndarray:
    if isinstance(record_or_path, Record):
        path, where = record_or_path.picture_path, f" ({record_or_path.where})"
    else:
        path, where = Path(record_or_path), ""
    if not path.is_file():
        raise DatasetError(f"{path}: picture is missing{where}")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise DatasetError(f"{path}: picture is corrupt or not an image{where}")
    return image


def write_labels(folder: str | os.PathLike, labels: dict[str, str]) -> Path:
    path = Path(folder) / LABELS_FILE
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(("picture", "label"))
        for picture, label in labels.items():
            writer.writerow((picture, label))
    return path


def read_labels(path: str | os.PathLike) -> dict[str, str]:
    """picture (relative to the dataset folder) -> place label."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DatasetError(f"{path}: cannot read labels ({exc})") from exc
    if not rows or [h.strip() for h in rows[0]] != ["picture", "label"]:
        raise DatasetError(f"{path}:1: header must be picture,label")
    labels = {}
    for line_no, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != 2 or not row[0] or not row[1]:
            raise DatasetError(f"{path}:{line_no}: expected picture,label")
        labels[row[0]] = row[1]
    return labels
