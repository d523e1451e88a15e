"""The training dataset: a folder of pictures and one CSV log, a row per action.

Format (documented in the README so any robot or camera can produce one)::

    DATASET/
      log.csv          seq,timestamp_s,picture,action,odom_x_mm,odom_y_mm,odom_theta_deg,outcome
      pictures/000001.png ...
      labels.csv       optional: picture,label (hand-labelled places, for evaluation)

Each row holds the picture taken *before* the action, the action's name (any
string: action names are data), the odometry pose when the picture was taken and
how the action ended (``done``, ``timeout``, ``stalled``, ``obstacle``, or anything
else a robot reports). The picture file is written first, then the row, flushed
and fsynced: a killed process loses at most the record in flight, and reopening a
dataset appends to it. Several datasets (days, automatic and manual runs) merge by
reading them together; a transition never crosses from one dataset into another.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import cv2
import numpy as np

LOG_FILE = "log.csv"
LABELS_FILE = "labels.csv"
PICTURES_DIR = "pictures"
LOG_COLUMNS = (
    "seq",
    "timestamp_s",
    "picture",
    "action",
    "odom_x_mm",
    "odom_y_mm",
    "odom_theta_deg",
    "outcome",
)
KNOWN_OUTCOMES = ("done", "timeout", "stalled", "obstacle")


class DatasetError(Exception):
    """A dataset that cannot be read or written; the message names file and row."""


@dataclass(frozen=True)
class Record:
    dataset: Path
    row: int  # line number in log.csv (the header is line 1)
    seq: int
    timestamp_s: float
    picture: str  # relative to the dataset folder
    action: str
    odom_x_mm: float
    odom_y_mm: float
    odom_theta_deg: float
    outcome: str

    @property
    def picture_path(self) -> Path:
        return self.dataset / self.picture

    @property
    def where(self) -> str:
        return f"{self.dataset / LOG_FILE}:{self.row}"


@dataclass(frozen=True)
class PendingRecord:
    """A picture already on disk whose action has not ended yet."""

    seq: int
    timestamp_s: float
    picture: str
    odom_pose: tuple[float, float, float]


@dataclass
class Dataset:
    folder: Path
    records: list[Record]
    problems: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.records)


class DatasetWriter:
    """Appends records to a dataset folder, creating it if needed."""

    def __init__(self, folder: str | os.PathLike, image_ext: str = "png") -> None:
        self.folder = Path(folder)
        self.image_ext = image_ext.lstrip(".")
        try:
            (self.folder / PICTURES_DIR).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise DatasetError(f"{self.folder}: cannot create the dataset folder ({exc.strerror})") from exc
        self._log_path = self.folder / LOG_FILE
        self._next_seq = self._last_seq() + 1
        new_file = not self._log_path.exists() or self._log_path.stat().st_size == 0
        self._log = open(self._log_path, "a", newline="", encoding="utf-8")
        self._csv = csv.writer(self._log)
        if new_file:
            self._csv.writerow(LOG_COLUMNS)
            self._sync()

    def _last_seq(self) -> int:
        if not self._log_path.exists():
            return 0
        last = 0
        with open(self._log_path, newline="", encoding="utf-8") as handle:
            for row in csv.reader(handle):
                if row and row[0].isdigit():
                    last = max(last, int(row[0]))
        # A picture written just before a crash has no row; never reuse its number.
        for picture in (self.folder / PICTURES_DIR).glob("*"):
            if picture.stem.isdigit():
                last = max(last, int(picture.stem))
        return last

    def __len__(self) -> int:
        return self._next_seq - 1

    def begin(
        self, image_bgr: np.ndarray, timestamp_s: float, odom_pose: Sequence[float]
    ) -> PendingRecord:
        seq = self._next_seq
        self._next_seq += 1
        picture = f"{PICTURES_DIR}/{seq:06d}.{self.image_ext}"
        path = self.folder / picture
        tmp = path.with_name(path.name + ".tmp." + self.image_ext)
        if not cv2.imwrite(str(tmp), image_bgr):
            raise DatasetError(f"{path}: cannot write the picture (disk full or unwritable folder?)")
        os.replace(tmp, path)
        x, y, theta = (float(v) for v in odom_pose)
        return PendingRecord(seq, float(timestamp_s), picture, (x, y, theta))

    def finish(self, pending: PendingRecord, action: str, outcome: str) -> Record:
        if not action or any(c in action for c in ",\n\r"):
            raise DatasetError(f"{self._log_path}: action name {action!r} must be non-empty, without commas or newlines")
        x, y, theta = pending.odom_pose
        row = [
            pending.seq,
            f"{pending.timestamp_s:.3f}",
            pending.picture,
            action,
            f"{x:.1f}",
            f"{y:.1f}",
            f"{theta:.2f}",
            outcome,
        ]
        self._csv.writerow(row)
        self._sync()
        return Record(self.folder, -1, pending.seq, pending.timestamp_s, pending.picture,
                      action, x, y, theta, outcome)

    def record(self, image_bgr, timestamp_s, odom_pose, action, outcome) -> Record:
        return self.finish(self.begin(image_bgr, timestamp_s, odom_pose), action, outcome)

    def _sync(self) -> None:
        self._log.flush()
        os.fsync(self._log.fileno())

    def close(self) -> None:
        if not self._log.closed:
            self._sync()
            self._log.close()

    def __enter__(self) -> "DatasetWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _parse_row(folder: Path, line_no: int, row: list[str]) -> Record:
    where = f"{folder / LOG_FILE}:{line_no}"
    if len(row) != len(LOG_COLUMNS):
        raise DatasetError(f"{where}: expected {len(LOG_COLUMNS)} fields, got {len(row)} (truncated line?)")
    seq, ts, picture, action, x, y, theta, outcome = row
    try:
        values = int(seq), float(ts), float(x), float(y), float(theta)
    except ValueError:
        raise DatasetError(f"{where}: seq, timestamp_s and odometry must be numbers") from None
    if not all(math.isfinite(v) for v in values[1:]):
        raise DatasetError(f"{where}: timestamp and odometry must be finite numbers")
    if not picture or not action or not outcome:
        raise DatasetError(f"{where}: picture, action and outcome must not be empty")
    return Record(folder, line_no, values[0], values[1], picture, action,
                  values[2], values[3], values[4], outcome)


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
        with open(log_path, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DatasetError(f"{log_path}: cannot read the log ({exc})") from exc
    if not rows or tuple(h.strip() for h in rows[0]) != LOG_COLUMNS:
        raise DatasetError(f"{log_path}:1: header must be {','.join(LOG_COLUMNS)}")
    for line_no, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        try:
            record = _parse_row(folder, line_no, row)
        except DatasetError as exc:
            problem(str(exc))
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
