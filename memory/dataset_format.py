"""The dataset's log format: its columns, one row as a ``Record``, and how the
lines of ``log.csv`` are told apart (a torn last line, text that is not UTF-8).

Shared by the reader (``memory.dataset``) and the writer (``memory.dataset_writer``)
so both judge a line the same way. A log is read line by line, as bytes: one bad
line (a byte that is not UTF-8, a row cut in half) is that line's problem, never
the whole file's.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from memory.outcome import BODY_OUTCOMES, Outcome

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
    "session",
)
# Datasets written before sessions were recorded (and by other robots): every
# row belongs to session 0.
LEGACY_LOG_COLUMNS = LOG_COLUMNS[:-1]
KNOWN_OUTCOMES = tuple(BODY_OUTCOMES)
# What the brain's own loop writes besides KNOWN_OUTCOMES (a stop, a preemption).
WRITTEN_OUTCOMES = tuple(Outcome)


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
    session: int = 0  # one per writer session: no transition crosses from one into the next

    @property
    def picture_path(self) -> Path:
        return self.dataset / self.picture

    @property
    def where(self) -> str:
        return f"{self.dataset / LOG_FILE}:{self.row}"


def columns_of_header(line: bytes, log_path: Path) -> tuple[str, ...]:
    """The format a log's first line announces: LOG_COLUMNS or LEGACY_LOG_COLUMNS."""
    try:
        names = tuple(h.strip() for h in line.rstrip(b"\r").decode("utf-8").split(","))
    except UnicodeDecodeError:
        names = ()
    if names not in (LOG_COLUMNS, LEGACY_LOG_COLUMNS):
        raise DatasetError(f"{log_path}:1: header must be {','.join(LOG_COLUMNS)} "
                           f"(or without session, for older datasets)")
    return names


def split_lines(data: bytes) -> tuple[list[bytes], bool]:
    """The log's lines without their line ends, and whether the last one is torn
    (it has no line end: the writer was killed while writing it)."""
    lines = data.split(b"\n")
    torn = lines[-1] != b""
    if not torn:
        lines.pop()
    return [line[:-1] if line.endswith(b"\r") else line for line in lines], torn


def fields_of(line: bytes, where: str) -> list[str]:
    """One log line as CSV fields; a byte that is not UTF-8 is this line's error."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DatasetError(f"{where}: not UTF-8 text (byte 0x{line[exc.start]:02x} at character "
                           f"{exc.start + 1}); fix or delete the row") from None
    try:
        return next(csv.reader([text]))
    except (csv.Error, StopIteration) as exc:
        raise DatasetError(f"{where}: not a CSV row ({exc})") from None


def parse_row(folder: Path, line_no: int, row: list[str], columns: tuple[str, ...] = LOG_COLUMNS) -> Record:
    where = f"{folder / LOG_FILE}:{line_no}"
    if len(row) != len(columns):
        raise DatasetError(f"{where}: expected {len(columns)} fields, got {len(row)} (truncated line?)")
    seq, ts, picture, action, x, y, theta, outcome = row[:8]
    try:
        values = int(seq), float(ts), float(x), float(y), float(theta)
    except ValueError:
        raise DatasetError(f"{where}: seq, timestamp_s and odometry must be numbers") from None
    if not all(math.isfinite(v) for v in values[1:]):
        raise DatasetError(f"{where}: timestamp and odometry must be finite numbers")
    if not picture or not action or not outcome:
        raise DatasetError(f"{where}: picture, action and outcome must not be empty")
    session = 0
    if len(columns) > 8:
        if not (row[8].isascii() and row[8].isdigit()):
            raise DatasetError(f"{where}: session must be a whole number >= 0, got {row[8]!r}")
        session = int(row[8])
    return Record(folder, line_no, values[0], values[1], picture, action,
                  values[2], values[3], values[4], outcome, session)
