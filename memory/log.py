"""The memory's on-disk log: every entry ever put, in SQLite, queryable afterwards.

Thesis 4.2: "all the data stored during robot operation will be saved". ``Memory``
appends each entry here; a writer thread turns it into one row and commits in
batches, so a put never waits for the disk.

Layout, next to the log file (default ``robot-brain-data/memory/memory.sqlite``)::

    memory.sqlite            the current file (WAL mode, so readers never block it)
    memory.1.sqlite ...      rotated files, 1 = newest; at most ``keep_files`` kept
    pictures/memory-000007/  the PNG files of the file whose generation is 7

Each file holds three tables:

* ``entries(id, run, name, timestamp, kind, type, value)``: ``timestamp`` [s] on the
  clock of the run, ``type`` the Python type of the value, ``value`` JSON text whose
  meaning ``kind`` gives: ``json`` (numbers, strings, lists, dicts, dataclasses as
  objects of their fields), ``array`` (``{"dtype", "shape", "data"}``), ``picture``
  (the PNG file's path relative to the log's folder) or ``repr`` (the ``repr`` of a
  value JSON cannot hold). Pictures nested inside a value become
  ``{"$picture": path}``.
* ``runs(run, started_wall_s, wall_offset_s, clock)``: one row per process that
  wrote; ``wall_offset_s`` [s] turns a timestamp into Unix time when the clock was
  the real one (None for simulated time, whose seconds are not wall time).
* ``meta(key, value)``: the format name and the file's generation (which pictures
  folder is its own).

When the next entry would take the current file (its -wal and -shm and its
pictures included) past ``max_bytes``, the writer closes it first,
shifts ``memory.k.sqlite`` to ``memory.k+1.sqlite`` (deleting the oldest and its
pictures beyond ``keep_files``) and starts a new file. A log has one writer at a time.

This module is the writer thread and its queue; the files and their rotation are
``memory.log_files``, the value encoding ``memory.log_values`` and the read side
``memory.log_archive`` (re-exported here).
"""

from __future__ import annotations

import os
import queue
import sqlite3
import threading
import time
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np

from memory.clock import Clock, RealClock
from memory.errors import MemoryStoreError
from memory.log_archive import (DEFAULT_LOG_PATH, LOG_FORMAT, LogRow, LogRun, MemoryLogArchive, NameSummary,
                                rotated_path)
from memory.log_files import PICTURES_DIR, RotatingLogFiles
from memory.log_values import MIN_PICTURE_ELEMENTS, ValueEncoder, decode_value, is_picture
from memory.store import Entry

__all__ = ["DEFAULT_KEEP_FILES", "DEFAULT_LOG_PATH", "DEFAULT_MAX_BYTES", "LOG_FORMAT", "MIN_PICTURE_ELEMENTS",
           "LogRow", "LogRun", "MemoryLog", "MemoryLogArchive", "NameSummary", "PICTURES_DIR", "RotatingLogFiles",
           "ValueEncoder", "decode_value", "is_picture", "rotated_path", "wall_offset_s"]

DEFAULT_MAX_BYTES = 256 * 1024 * 1024  # [bytes] per file, pictures included
DEFAULT_KEEP_FILES = 4  # rotated files kept besides the current one
DEFAULT_MAX_QUEUED_BYTES = 64 * 1024 * 1024  # [bytes] waiting for the writer before append() blocks
ENTRY_OVERHEAD_BYTES = 256  # [bytes] counted per queued entry besides its arrays
BATCH_ENTRIES = 256  # rows per transaction at most


def wall_offset_s(clock: Clock | None) -> float | None:
    """Seconds [s] to add to the clock's time to get Unix time, or None when the
    clock's seconds are not wall-clock seconds (simulated or manual time)."""
    if isinstance(clock, RealClock):
        return time.time() - clock.now()
    return None


# --------------------------------------------------------------------------- writer


class _Sync:
    """A marker in the writer's queue: everything before it is committed when
    ``done`` is set; ``closing`` also ends the writer."""

    def __init__(self, closing: bool = False) -> None:
        self.closing = closing
        self.done = threading.Event()


class MemoryLog:
    """Append-only SQLite log of memory entries, written by a thread of its own.

    ``append`` only queues; it blocks only while ``max_queued_bytes`` of entries
    (their top-level arrays counted in full) wait, so a slow or stalled disk slows
    the producers down instead of eating the RAM. The writer is a plain thread blocked
    on ``queue.get``, not a participant of the clock: it never waits on the clock,
    so it cannot hold a ``VirtualClock`` back, and simulated time does not depend
    on when a row reaches the disk. ``flush`` waits in real time for the disk; a
    participant calling it just keeps simulated time still meanwhile.

    ``clock`` is only used to record whether timestamps are wall-clock seconds.
    ``min_interval_s`` thins chosen names, e.g. ``{"camera.frame": 1.0}``: an
    entry stamped less than that [s] after the last one logged of its name is not
    logged (Memory still holds it). Without it every entry is saved, and at camera
    rate the pictures soon fill ``max_bytes`` and rotate everything else away.
    A failed write (disk full, file removed) makes every later ``append``,
    ``flush`` and ``close`` raise ``MemoryStoreError`` naming the file.
    """

    def __init__(
        self,
        path: str | os.PathLike = DEFAULT_LOG_PATH,
        max_bytes: int = DEFAULT_MAX_BYTES,
        keep_files: int = DEFAULT_KEEP_FILES,
        clock: Clock | None = None,
        max_queued_bytes: int = DEFAULT_MAX_QUEUED_BYTES,
        min_interval_s: Mapping[str, float] | None = None,
    ) -> None:
        if max_bytes <= 0:
            raise ValueError(f"max_bytes must be > 0, got {max_bytes}")
        if keep_files < 0:
            raise ValueError(f"keep_files must be >= 0, got {keep_files}")
        self.path = Path(path)
        self.max_bytes = int(max_bytes)  # [bytes]
        self.keep_files = int(keep_files)
        self.archive = MemoryLogArchive(self.path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise MemoryStoreError(f"{self.path}: cannot create the log's folder ({exc.strerror})") from exc
        self.run = 1 + max((run.run for run in self.archive.runs()), default=0) if self.archive.files() else 1
        clock_name = type(clock).__name__ if clock is not None else "unknown"
        self._files = RotatingLogFiles(self.path, self.max_bytes, self.keep_files, self.run, time.time(),
                                       wall_offset_s(clock), clock_name)
        self.max_queued_bytes = int(max_queued_bytes)  # [bytes]
        self.min_interval_s = dict(min_interval_s or {})  # [s] per name
        self._last_logged_s: dict[str, float] = {}  # [s] per thinned name
        self._queue: queue.Queue = queue.Queue()
        self._room = threading.Condition()
        self._queued_bytes = 0  # [bytes] appended, not yet written
        self._state_lock = threading.Lock()
        self._closed = False
        self._failure: MemoryStoreError | None = None
        self._thread = threading.Thread(target=self._write_loop, name=f"memory log {self.path.name}", daemon=True)
        self._thread.start()

    # ---- caller side

    def append(self, entry: Entry) -> None:
        if entry.name in self.min_interval_s and not self._due(entry):
            return
        if isinstance(entry.value, np.ndarray):
            # The writer encodes later; a caller reusing its buffer must not
            # change what gets saved.
            entry = Entry(entry.name, entry.timestamp, entry.value.copy())
        cost = _queued_cost(entry)
        with self._room:
            while self._queued_bytes and self._queued_bytes + cost > self.max_queued_bytes and self._failure is None:
                self._room.wait()
            self._queued_bytes += cost
        try:
            with self._state_lock:
                self._raise_if_unusable()
                self._queue.put(entry)
        except BaseException:
            self._release_room(cost)
            raise

    def _due(self, entry: Entry) -> bool:
        with self._state_lock:
            last = self._last_logged_s.get(entry.name)
            if last is not None and entry.timestamp - last < self.min_interval_s[entry.name]:
                return False
            self._last_logged_s[entry.name] = entry.timestamp
            return True

    def _release_room(self, cost: int) -> None:
        with self._room:
            self._queued_bytes -= cost
            self._room.notify_all()

    def flush(self) -> None:
        """Return once everything appended so far is committed and on disk."""
        with self._state_lock:
            if self._closed:
                self._raise_if_failed()
                return
            self._raise_if_failed()
            sync = _Sync()
            self._queue.put(sync)
        sync.done.wait()
        self._raise_if_failed()

    def close(self) -> None:
        """Commit everything appended, close the file and end the writer."""
        with self._state_lock:
            if self._closed:
                self._raise_if_failed()
                return
            self._closed = True
            sync = _Sync(closing=True)
            self._queue.put(sync)
        sync.done.wait()
        self._thread.join()
        self._raise_if_failed()

    def query(self, name: str | None = None, since: float | None = None, until: float | None = None,
              limit: int | None = None, run: int | None = None, newest: bool = False) -> Iterator[LogRow]:
        """``MemoryLogArchive.query`` after a ``flush``: sees everything appended."""
        self.flush()
        return self.archive.query(name, since, until, limit, run, newest)

    def __enter__(self) -> MemoryLog:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _raise_if_failed(self) -> None:
        if self._failure is not None:
            raise self._failure

    def _raise_if_unusable(self) -> None:
        self._raise_if_failed()
        if self._closed:
            raise MemoryStoreError(f"{self.path}: the memory log is closed; open a new MemoryLog to go on logging")

    # ---- writer thread

    def _write_loop(self) -> None:
        while True:
            batch = [self._queue.get()]
            while len(batch) < BATCH_ENTRIES:
                try:
                    batch.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            if self._write_batch(batch):
                return

    def _write_batch(self, batch: list) -> bool:
        syncs = [item for item in batch if isinstance(item, _Sync)]
        closing_now = any(sync.closing for sync in syncs)
        try:
            if self._failure is None:
                entries = [item for item in batch if isinstance(item, Entry)]
                if entries:
                    self._files.write(entries)
                if syncs:
                    self._files.checkpoint()
        except (sqlite3.Error, OSError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc).splitlines()[0]
            self._failure = MemoryStoreError(
                f"{self.path}: cannot write the memory log ({reason}); free disk space or give another log path"
            )
        except MemoryStoreError as exc:
            self._failure = exc
        except Exception as exc:  # a bug here must not leave flush() waiting forever
            self._failure = MemoryStoreError(f"{self.path}: the log writer failed ({exc!r})")
        finally:
            self._release_room(sum(_queued_cost(item) for item in batch if isinstance(item, Entry)))
            if closing_now:
                self._files.close()
            for sync in syncs:
                sync.done.set()
        return closing_now


def _queued_cost(entry: Entry) -> int:
    size = entry.value.nbytes if isinstance(entry.value, np.ndarray) else 0
    return ENTRY_OVERHEAD_BYTES + size
