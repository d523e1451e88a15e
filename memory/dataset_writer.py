"""Appending to a dataset: the picture file first, then its log row, flushed to the
operating system at once, so a killed process loses at most the record in flight.

The log is fsynced (forced onto the disk) at most every ``SYNC_INTERVAL_S`` of wall
time and at close: a real robot's actions take seconds, so every row is synced as it
is written, while a simulated training, hundreds of rows a second, does not wait for
the disk on each. A power cut can therefore lose the rows of the last half second
before it, never more, and never a row half-written on disk that reads as whole.

Opening a dataset that already has a log repairs what a kill can leave and makes
the log ready for this session's rows:

- a *torn last line* (no line end: the process died while writing it) is dropped,
  unless it is a whole row (every field there and readable); its picture stays on
  disk without a row, like the picture of an action that never ended, and its
  sequence number is never used again;
- a log of the older format (no ``session`` column) is rewritten, atomically, with
  every old row in session 0;
- this writer's rows carry the next session number: a restart inside one dataset
  is a boundary no transition crosses.
"""

from __future__ import annotations

import csv
import logging
import math
import os
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from memory.one_cpu import run_anywhere
from memory.store import Deferred
from memory.dataset_format import (LEGACY_LOG_COLUMNS, LOG_COLUMNS, LOG_FILE, PICTURES_DIR, WRITTEN_OUTCOMES,
                                   DatasetError, Record, columns_of_header, fields_of, parse_row, split_lines)

log = logging.getLogger("memory.dataset")

SYNC_INTERVAL_S = 0.5  # [s] of wall time: the most a power cut can take from the log


@dataclass(frozen=True)
class PendingRecord:
    """A picture already on disk whose action has not ended yet."""

    seq: int
    timestamp_s: float
    picture: str
    odom_pose: tuple[float, float, float]


@dataclass(frozen=True)
class LogState:
    """What an existing log holds: its data rows (good or bad), the highest sequence
    number and the highest session in it."""

    rows: int = 0
    last_seq: int = 0
    last_session: int = 0


class DatasetWriter:
    """Appends records to a dataset folder, creating it if needed; ``session`` is
    this writer's session number, ``repairs`` what opening the log fixed.

    ``write_behind``: pictures are made (a ``Deferred`` is resolved) and encoded on
    a writer thread while the robot acts; ``finish`` waits for the picture before
    it writes the row, so the picture is still on disk before its row. The
    simulator's pictures then render and compress on the second core."""

    def __init__(self, folder: str | os.PathLike, image_ext: str = "png", write_behind: bool = False) -> None:
        self.folder = Path(folder)
        self.image_ext = image_ext.lstrip(".")
        try:
            (self.folder / PICTURES_DIR).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise DatasetError(f"{self.folder}: cannot create the dataset folder ({exc.strerror})") from exc
        self._log_path = self.folder / LOG_FILE
        self.repairs: list[str] = []
        state = prepare_log(self._log_path, self.repairs)
        for message in self.repairs:
            log.warning("%s", message)
        self.session = state.last_session + 1
        self._rows = state.rows
        self._next_seq = max(state.last_seq, _last_picture_seq(self.folder / PICTURES_DIR)) + 1
        new_file = not self._log_path.exists() or self._log_path.stat().st_size == 0
        self._log = open(self._log_path, "a", newline="", encoding="utf-8")
        self._csv = csv.writer(self._log)
        self._pictures = (ThreadPoolExecutor(1, thread_name_prefix="dataset-pictures", initializer=run_anywhere)
                          if write_behind else None)  # no participant: not kept on the simulator's one CPU
        self._writing: dict[int, Future] = {}  # seq -> its picture being written
        self._synced_at = -math.inf  # [s] of time.monotonic
        if new_file:
            self._csv.writerow(LOG_COLUMNS)
            self._sync(force=True)

    def __len__(self) -> int:
        """Rows in the log (a picture whose row was never written is no record)."""
        return self._rows

    def begin(
        self, image_bgr: np.ndarray | Deferred, timestamp_s: float, odom_pose: Sequence[float]
    ) -> PendingRecord:
        """Write the picture (an image, or a ``Deferred`` that makes one) and return
        the record waiting for its action's end."""
        seq = self._next_seq
        self._next_seq += 1
        picture = f"{PICTURES_DIR}/{seq:06d}.{self.image_ext}"
        path = self.folder / picture
        if self._pictures is None:
            _write_picture(image_bgr, path, self.image_ext)
        else:
            self._writing[seq] = self._pictures.submit(_write_picture, image_bgr, path, self.image_ext)
        x, y, theta = (float(v) for v in odom_pose)
        return PendingRecord(seq, float(timestamp_s), picture, (x, y, theta))

    def finish(self, pending: PendingRecord, action: str, outcome: str) -> Record:
        if not action or any(c in action for c in ",\n\r"):
            raise DatasetError(f"{self._log_path}: action name {action!r} must be non-empty, without commas or newlines")
        writing = self._writing.pop(pending.seq, None)
        if writing is not None:
            writing.result()  # the picture first, then its row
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
            self.session,
        ]
        self._csv.writerow(row)
        self._sync()
        self._rows += 1
        return Record(self.folder, -1, pending.seq, pending.timestamp_s, pending.picture,
                      action, x, y, theta, outcome, self.session)

    def record(self, image_bgr, timestamp_s, odom_pose, action, outcome) -> Record:
        return self.finish(self.begin(image_bgr, timestamp_s, odom_pose), action, outcome)

    def _sync(self, force: bool = False) -> None:
        """Hand the rows to the operating system (a kill cannot lose them now) and,
        if ``SYNC_INTERVAL_S`` has passed since the last time or ``force``, to the disk."""
        self._log.flush()
        now = time.monotonic()
        if force or now - self._synced_at >= SYNC_INTERVAL_S:
            os.fsync(self._log.fileno())
            self._synced_at = now

    @property
    def closed(self) -> bool:
        return self._log.closed

    def close(self) -> None:
        """Flush the log; pictures still being written are finished first (their
        rows were never written: a picture without a row, as after a kill)."""
        if self._pictures is not None:
            self._pictures.shutdown(wait=True)
            self._writing.clear()
        if not self._log.closed:
            self._sync(force=True)
            self._log.close()

    def __enter__(self) -> "DatasetWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _write_picture(image_bgr: np.ndarray | Deferred, path: Path, image_ext: str) -> None:
    image = image_bgr.resolve() if isinstance(image_bgr, Deferred) else image_bgr
    tmp = path.with_name(path.name + ".tmp." + image_ext)
    if not cv2.imwrite(str(tmp), image):
        raise DatasetError(f"{path}: cannot write the picture (disk full or unwritable folder?)")
    os.replace(tmp, path)


def prepare_log(log_path: Path, repairs: list[str]) -> LogState:
    """Repair a torn last line and upgrade an older log in place; what it holds then.
    Every change is appended to ``repairs`` as one line naming the file and row."""
    try:
        if not log_path.exists() or log_path.stat().st_size == 0:
            return LogState()
        data = log_path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{log_path}: cannot read the log ({exc.strerror})") from exc
    lines, torn = split_lines(data)
    if torn and len(lines) == 1 and ",".join(LOG_COLUMNS).encode().startswith(lines[0]):
        _truncate(log_path, 0)  # killed while writing the header: no row yet
        repairs.append(f"{log_path}:1: the header was cut mid-write; written anew")
        return LogState()
    columns = columns_of_header(lines[0], log_path)
    if torn and len(lines) > 1:
        lines = _repair_torn_tail(log_path, data, lines, columns, repairs)
    if columns == LEGACY_LOG_COLUMNS:
        lines = _add_session_column(log_path, lines)
        repairs.append(f"{log_path}: the log had no session column; its rows are now session 0")
    return _state_of(lines[1:])


def _repair_torn_tail(log_path: Path, data: bytes, lines: list[bytes], columns: tuple[str, ...],
                      repairs: list[str]) -> list[bytes]:
    """A last line without its line end: keep it (ended) if it is a whole row, else
    cut it off, losing that one record."""
    line_no = len(lines)
    where = f"{log_path}:{line_no}"
    try:
        record = parse_row(log_path.parent, line_no, fields_of(lines[-1], where), columns)
        whole = columns == LOG_COLUMNS or record.outcome in WRITTEN_OUTCOMES
    except DatasetError:
        whole = False
    if whole:
        with open(log_path, "ab") as handle:
            handle.write(b"\n" if data.endswith(b"\r") else b"\r\n")
            handle.flush()
            os.fsync(handle.fileno())
        return lines
    start = data.rfind(b"\n") + 1
    _truncate(log_path, start)
    torn = lines[-1].decode("utf-8", errors="replace")
    repairs.append(f"{where}: dropped the last row, cut mid-write ({torn!r}); its picture stays without a row")
    return lines[:-1]


def _add_session_column(log_path: Path, lines: list[bytes]) -> list[bytes]:
    """Rewrite an older log with the session column (0 on every row), atomically."""
    upgraded = [",".join(LOG_COLUMNS).encode()] + [line + b",0" if line else line for line in lines[1:]]
    tmp = log_path.with_name(log_path.name + ".tmp")
    try:
        with open(tmp, "wb") as handle:
            handle.write(b"".join(line + b"\r\n" for line in upgraded))
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, log_path)
        _sync_folder(log_path.parent)
    except OSError as exc:
        raise DatasetError(f"{log_path}: cannot add the session column ({exc.strerror}); "
                           f"is the dataset folder writable?") from exc
    return upgraded


def _state_of(rows: list[bytes]) -> LogState:
    last_seq = last_session = count = 0
    for line in rows:
        if not line:
            continue
        count += 1
        fields = line.split(b",")
        if fields[0].isdigit():
            last_seq = max(last_seq, int(fields[0]))
        if len(fields) == len(LOG_COLUMNS) and fields[-1].isdigit():
            last_session = max(last_session, int(fields[-1]))
    return LogState(count, last_seq, last_session)


def _last_picture_seq(pictures: Path) -> int:
    """A picture written just before a crash has no row; never reuse its number."""
    return max((int(p.stem) for p in pictures.glob("*") if p.stem.isdigit()), default=0)


def _truncate(path: Path, size: int) -> None:
    try:
        with open(path, "r+b") as handle:
            handle.truncate(size)
            handle.flush()
            os.fsync(handle.fileno())
    except OSError as exc:
        raise DatasetError(f"{path}: cannot repair the log ({exc.strerror}); is it writable?") from exc


def _sync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
