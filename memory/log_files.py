"""The memory log's files: the current SQLite file and its pictures folder, the
rotation to ``memory.k.sqlite`` when they outgrow ``max_bytes``, and the writing of
one batch of entries into them. Used by the writer thread of ``memory.log``, alone.
"""

from __future__ import annotations

import os
import re
import shutil
import sqlite3
from contextlib import closing
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from memory.errors import MemoryStoreError
from memory.log_archive import LOG_FORMAT, MemoryLogArchive, _check_format, _connect_read, _log_error, rotated_path
from memory.log_values import ValueEncoder
from memory.store import Entry

PICTURES_DIR = "pictures"
ROW_OVERHEAD_BYTES = 48  # [bytes] SQLite's own per row, table and index together, about
WAL_SHARE = 0.02  # the -wal file is checkpointed at this share of max_bytes (at most 1000 pages)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    run INTEGER PRIMARY KEY,
    started_wall_s REAL NOT NULL,
    wall_offset_s REAL,
    clock TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS entries (
    id INTEGER PRIMARY KEY,
    run INTEGER NOT NULL,
    name TEXT NOT NULL,
    timestamp REAL NOT NULL,
    kind TEXT NOT NULL,
    type TEXT NOT NULL,
    value TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS entries_by_name ON entries (name, run, timestamp);
"""


class RotatingLogFiles:
    """The current file (open), its pictures, and the rotated files behind it.

    ``run`` is the run the rows are written for; ``started_wall_s``,
    ``wall_offset_s`` and ``clock_name`` describe it in the ``runs`` table.
    """

    def __init__(self, path: Path, max_bytes: int, keep_files: int, run: int, started_wall_s: float,
                 wall_offset_s: float | None, clock_name: str) -> None:
        self.path = path
        self.max_bytes = max_bytes  # [bytes] per file, pictures included
        self.keep_files = keep_files
        self.run = run
        self.archive = MemoryLogArchive(path)
        self._started_wall_s = started_wall_s
        self._wall_offset_s = wall_offset_s
        self._clock_name = clock_name
        self._pictures_written = 0
        self._conn, self._generation = self._open_current()
        self._picture_bytes = _folder_bytes(self._pictures_folder(self._generation))

    def write(self, entries: list[Entry]) -> None:
        """Commit ``entries`` (their pictures first) to the current file, rotating
        before any entry that would take the file past ``max_bytes``: an entry's
        pictures are encoded, and measured, before they are written. The current file
        always holds the newest entries, even with keep_files=0; only an entry alone
        bigger than ``max_bytes`` makes a file bigger."""
        rows: list[tuple] = []
        staged_bytes = 0  # [bytes] of rows not committed yet
        for entry in entries:
            pictures, row = self._encode(entry)
            cost = sum(len(data) for _, data in pictures) + _row_bytes(row)
            if self._size_bytes() + staged_bytes + cost > self.max_bytes and (rows or self._holds_entries()):
                self._insert(rows)
                rows, staged_bytes = [], 0
                self._rotate()
                pictures, row = self._encode(entry)  # its pictures now go to the new file's folder
            self._save_pictures(pictures)
            rows.append(row)
            staged_bytes += _row_bytes(row)
        self._insert(rows)

    def checkpoint(self) -> None:
        self._conn.execute("PRAGMA wal_checkpoint(PASSIVE)")

    def close(self) -> None:
        try:
            self._conn.close()
        except sqlite3.Error:
            pass

    def _pictures_folder(self, generation: int) -> Path:
        return self.path.parent / PICTURES_DIR / f"{self.path.stem}-{generation:06d}"

    def _open_current(self) -> tuple[sqlite3.Connection, int]:
        path = self.path
        if not path.exists() or path.stat().st_size == 0:
            generation = 1 + max((self._generation_of(p) for p in self.archive.files() if p != path), default=0)
            self._create_file(generation)
        try:
            conn = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False)
        except sqlite3.Error as exc:
            raise _log_error(path, exc) from exc
        try:
            generation = _check_format(conn, path)
            conn.execute("PRAGMA synchronous=NORMAL")
            # A small WAL, checkpointed and cut back often, so it stays a sliver of max_bytes.
            (page_bytes,) = conn.execute("PRAGMA page_size").fetchone()
            wal_pages = min(1000, max(8, int(self.max_bytes * WAL_SHARE) // page_bytes))
            conn.execute(f"PRAGMA wal_autocheckpoint={wal_pages}")
            conn.execute(f"PRAGMA journal_size_limit={wal_pages * page_bytes}")
            conn.execute(
                "INSERT OR REPLACE INTO runs (run, started_wall_s, wall_offset_s, clock) VALUES (?, ?, ?, ?)",
                (self.run, self._started_wall_s, self._wall_offset_s, self._clock_name),
            )
        except sqlite3.Error as exc:
            conn.close()
            raise _log_error(path, exc) from exc
        except BaseException:
            conn.close()
            raise
        return conn, generation

    def _create_file(self, generation: int) -> None:
        # Built aside and renamed into place, so a reader never meets a file
        # without its tables.
        draft = self.path.with_name(self.path.name + ".creating")
        for suffix in ("", "-wal", "-shm", "-journal"):
            Path(f"{draft}{suffix}").unlink(missing_ok=True)
        try:
            with closing(sqlite3.connect(str(draft), isolation_level=None)) as conn:
                conn.execute("PRAGMA journal_mode=WAL")
                conn.executescript("BEGIN;" + _SCHEMA + "COMMIT;")
                conn.executemany(
                    "INSERT INTO meta (key, value) VALUES (?, ?)",
                    [("format", LOG_FORMAT), ("generation", str(generation))],
                )
            os.replace(draft, self.path)
        except sqlite3.Error as exc:
            raise _log_error(draft, exc) from exc
        except OSError as exc:
            raise MemoryStoreError(f"{self.path}: cannot create the log file ({exc.strerror})") from exc

    @staticmethod
    def _generation_of(path: Path) -> int:
        conn, generation = _connect_read(path)
        conn.close()
        return generation

    def _size_bytes(self) -> int:
        """[bytes] the file takes on disk at most: the database's own size (committed
        WAL pages included), the -wal and -shm files, and its pictures."""
        (pages,) = self._conn.execute("PRAGMA page_count").fetchone()
        (page_bytes,) = self._conn.execute("PRAGMA page_size").fetchone()
        journals = sum(_file_bytes(Path(f"{self.path}{suffix}")) for suffix in ("-wal", "-shm"))
        return pages * page_bytes + journals + self._picture_bytes

    def _rotate(self) -> None:
        self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        self._conn.close()
        # The oldest kept file goes, and any left beyond keep_files by an earlier
        # setting with it.
        for index, rotated in self.archive.rotated().items():
            if index >= self.keep_files:
                self._remove_file(rotated)
        if not self.keep_files:
            self._remove_file(self.path)
        for index in range(self.keep_files - 1, 0, -1):
            source = rotated_path(self.path, index)
            if source.exists():
                _move_database(source, rotated_path(self.path, index + 1))
        if self.keep_files and self.path.exists():
            _move_database(self.path, rotated_path(self.path, 1))
        self._pictures_written = 0
        self._conn, self._generation = self._open_current()
        self._picture_bytes = 0

    def _remove_file(self, path: Path) -> None:
        try:
            generation = self._generation_of(path)
        except MemoryStoreError:
            generation = None  # unreadable: its pictures cannot be told, keep them
        for suffix in ("", "-wal", "-shm"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)
        if generation is not None:
            shutil.rmtree(self._pictures_folder(generation), ignore_errors=True)

    def _encode(self, entry: Entry) -> tuple[list[tuple[Path, bytes]], tuple]:
        """The entry's row and its pictures as PNG bytes with the paths they will have."""
        pictures: list[tuple[Path, bytes]] = []
        folder = self._pictures_folder(self._generation)

        def stage(image: np.ndarray) -> str:
            number = self._pictures_written + len(pictures) + 1
            path = folder / f"r{self.run:04d}-{number:08d}-{_safe(entry.name)}.png"
            ok, encoded = cv2.imencode(".png", image)
            if not ok:
                raise MemoryStoreError(f"{path}: OpenCV cannot encode this picture as PNG")
            pictures.append((path, encoded.tobytes()))
            return path.relative_to(self.path.parent).as_posix()

        kind, text = ValueEncoder(stage).encode(entry.value)
        return pictures, (self.run, entry.name, entry.timestamp, kind, _type_name(entry.value), text)

    def _save_pictures(self, pictures: list[tuple[Path, bytes]]) -> None:
        for path, data in pictures:
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "wb") as handle:
                handle.write(data)
            self._pictures_written += 1
            self._picture_bytes += len(data)

    def _holds_entries(self) -> bool:
        return self._picture_bytes > 0 or self._conn.execute("SELECT EXISTS (SELECT 1 FROM entries)").fetchone()[0]

    def _insert(self, rows: list[tuple]) -> None:
        if not rows:
            return
        self._conn.execute("BEGIN")
        try:
            self._conn.executemany(
                "INSERT INTO entries (run, name, timestamp, kind, type, value) VALUES (?, ?, ?, ?, ?, ?)", rows
            )
            self._conn.execute("COMMIT")
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise


def _row_bytes(row: tuple) -> int:
    """[bytes] a row will take in the file, about: its texts, the index's copy of
    its name, and SQLite's per-row and per-index-entry overhead."""
    _, name, _, kind, type_name, text = row
    return len(text.encode()) + 2 * len(name.encode()) + len(kind) + len(type_name) + ROW_OVERHEAD_BYTES


def _move_database(source: Path, target: Path) -> None:
    """Move a database and its -wal and -shm files. A reader closing its connection
    to ``source`` deletes those two at any moment (it is the last one out), so a
    companion gone between the look and the move is not an error: it is moved as
    absent, and the target's stale one goes with it."""
    os.replace(source, target)
    for suffix in ("-wal", "-shm"):
        src, dst = Path(f"{source}{suffix}"), Path(f"{target}{suffix}")
        try:
            os.replace(src, dst)
        except FileNotFoundError:
            dst.unlink(missing_ok=True)


def _folder_bytes(folder: Path) -> int:
    if not folder.is_dir():
        return 0
    return sum(item.stat().st_size for item in folder.iterdir() if item.is_file())


def _file_bytes(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "_", name)[:64]


def _type_name(value: Any) -> str:
    kind = type(value)
    return kind.__qualname__ if kind.__module__ in ("builtins", "numpy") else f"{kind.__module__}.{kind.__qualname__}"